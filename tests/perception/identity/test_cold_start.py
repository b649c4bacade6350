"""Cold-start tracker swaps judged by each identity's later look (perception.identity.cold_start)."""

import numpy as np
import pandas as pd
import pytest

from perception.errors import ConfigError
from perception.identity.cold_start import ColdStartConfig, cold_swaps, undo_cold_swaps

RATE = 10.0


def _game(swap: bool, meet=40, n=300, seed=0):
    """Players a and b meet at frame ``meet`` (0.3 m apart), c stays away; tracks 1, 2, 3 under identities
    1, 2, 3 throughout. With ``swap`` tracks 1 and 2 follow b and a before the meeting (a tracker swap
    there that the layer never saw), a and b after it."""
    rng = np.random.default_rng(seed)
    k = np.arange(n)
    path = {"a": np.stack([-4.0 + 4.0 * np.minimum(k, meet) / meet + 0.02 * np.maximum(k - meet, 0),
                           np.full(n, 0.15)], axis=1),
            "b": np.stack([4.0 - 4.0 * np.minimum(k, meet) / meet, np.full(n, -0.15)], axis=1),
            "c": np.stack([np.full(n, 10.0), np.full(n, 5.0)], axis=1)}
    look = {p: rng.normal(size=16) for p in path}
    rows, feats = [], {}
    for f in k:
        early = swap and f < meet
        for tr, person in ((1, "b" if early else "a"), (2, "a" if early else "b"), (3, "c")):
            rows.append((f / RATE, tr, *path[person][f], tr))
            feats[(int(f), tr)] = look[person] + 0.3 * rng.normal(size=16)
    return pd.DataFrame(rows, columns=["t", "player_id", "x", "y", "track_id"]), feats, path


def test_a_tracker_swap_before_the_galleries_warm_is_undone_by_the_later_look():
    df, feats, path = _game(swap=True)
    ids, found = cold_swaps(df, feats, RATE)
    assert [(a, b) for _f, a, b in found] == [(1, 2)] and abs(found[0][0] - 40) <= 1
    fixed = undo_cold_swaps(df, feats, RATE)
    for ident, person in ((1, "a"), (2, "b")):
        mine = fixed[fixed.player_id == ident].sort_values("t")[["x", "y"]].to_numpy()
        off = np.linalg.norm(mine - path[person], axis=1)
        assert len(mine) == 300 and (off > 1e-9).sum() <= 2  # on its own player but at the meeting's frames
    assert (ids[df.track_id.to_numpy() == 3] == 3).all()


def test_no_swap_no_change_and_a_late_contact_is_not_judged():
    df, feats, _ = _game(swap=False)
    assert cold_swaps(df, feats, RATE)[1] == []
    pd.testing.assert_frame_equal(undo_cold_swaps(df, feats, RATE), df.sort_values(["player_id", "t"],
                                                                                   ignore_index=True))
    late, feats2, _ = _game(swap=True, meet=200)  # after cold_s: the live layer's business
    assert cold_swaps(late, feats2, RATE)[1] == []
    assert cold_swaps(df, {}, RATE)[1] == [] and undo_cold_swaps(df.iloc[:0], feats, RATE).empty


def test_bad_cold_start_settings_name_the_key():
    with pytest.raises(ConfigError, match="cold_start.margin"):
        ColdStartConfig(margin=0)
    with pytest.raises(ConfigError, match="cold_start.min_features"):
        ColdStartConfig(min_features=0)
