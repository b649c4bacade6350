"""Tracker swaps at any contact judged by each identity's whole-game look (perception.identity.contact_judge)."""

import numpy as np
import pandas as pd
import pytest

from perception.errors import ConfigError
from perception.identity.contact_judge import ContactJudgeConfig, judge_contacts, undo_contact_swaps

RATE = 10.0


def _game(swap_at: int | None, n=600, seed=0, meet=300):
    """Players a and b meet at frame ``meet`` (0.3 m apart), c stays away; tracks 1, 2, 3 under identities
    1, 2, 3 throughout. With ``swap_at`` = "before" tracks 1 and 2 follow b and a before the meeting, with
    "after" after it (a tracker swap there that the layer never saw)."""
    rng = np.random.default_rng(seed)
    k = np.arange(n)
    to = np.minimum(k, meet) / meet
    path = {"a": np.stack([-4.0 + 4.0 * to + 0.02 * np.maximum(k - meet, 0), np.full(n, 0.15)], axis=1),
            "b": np.stack([4.0 - 4.0 * to - 0.02 * np.maximum(k - meet, 0), np.full(n, -0.15)], axis=1),
            "c": np.stack([np.full(n, 10.0), np.full(n, 5.0)], axis=1)}
    look = {p: rng.normal(size=16) for p in path}
    rows, feats = [], {}
    for f in k:
        crossed = (swap_at == "before" and f < meet) or (swap_at == "after" and f > meet)
        for tr, person in ((1, "b" if crossed else "a"), (2, "a" if crossed else "b"), (3, "c")):
            rows.append((f / RATE, tr, *path[person][f], tr))
            feats[(int(f), tr)] = look[person] + 0.3 * rng.normal(size=16)
    return pd.DataFrame(rows, columns=["t", "player_id", "x", "y", "track_id"]), feats, path


@pytest.mark.parametrize("meet, swap_at", [(150, "before"), (450, "after")])
def test_a_mid_game_tracker_swap_is_undone_on_its_shorter_side(meet, swap_at):
    df, feats, path = _game(swap_at, meet=meet)
    ids, found = judge_contacts(df, feats, RATE)
    assert [(s.track_a, s.track_b, s.side) for s in found] == [(1, 2, swap_at)] and abs(found[0].frame - meet) <= 1
    fixed, _ = undo_contact_swaps(df, feats, RATE)
    for ident, person in ((1, "a"), (2, "b")):
        mine = fixed[fixed.player_id == ident].sort_values("t")[["x", "y"]].to_numpy()
        off = np.linalg.norm(mine - path[person], axis=1)
        assert len(mine) == 600 and (off > 1e-9).sum() <= 2  # on its own player but at the meeting's frames
    assert (ids[df.track_id.to_numpy() == 3] == 3).all()


def test_no_swap_no_change_and_no_features_no_judgement():
    df, feats, _ = _game(None)
    assert judge_contacts(df, feats, RATE)[1] == []
    fixed, found = undo_contact_swaps(df, feats, RATE)
    assert found == []
    pd.testing.assert_frame_equal(fixed, df.sort_values(["player_id", "t"], ignore_index=True))
    swapped, _, _ = _game("before", meet=150)
    assert judge_contacts(swapped, {}, RATE)[1] == [] and undo_contact_swaps(df.iloc[:0], feats, RATE)[0].empty


def test_a_swap_the_margin_does_not_reach_is_kept():
    df, feats, _ = _game("before", meet=150)
    assert judge_contacts(df, feats, RATE, ContactJudgeConfig(margin=5.0))[1] == []


def test_bad_contact_judge_settings_name_the_key():
    with pytest.raises(ConfigError, match="contact_judge.margin"):
        ContactJudgeConfig(margin=0)
    with pytest.raises(ConfigError, match="contact_judge.exclude_s"):
        ContactJudgeConfig(exclude_s=-1)
    with pytest.raises(ConfigError, match="contact_judge.min_features"):
        ContactJudgeConfig(min_features=0)


def test_a_swap_the_tracker_took_back_at_the_next_contact_is_undone_only_in_between():
    """a and b meet at frames 150 and 200; the tracker swapped them at the first meeting and back at the
    second: only the samples in between change identity."""
    rng = np.random.default_rng(1)
    n = 600
    ax = np.interp(np.arange(n), [0, 150, 175, 200, 599], [-4.0, 0.0, 3.0, 0.0, -4.0])
    path = {"a": np.stack([ax, np.full(n, 0.15)], axis=1), "b": np.stack([-ax, np.full(n, -0.15)], axis=1)}
    look = {p: rng.normal(size=16) for p in path}
    rows, feats = [], {}
    for f in range(n):
        crossed = 150 < f < 200
        for tr, person in ((1, "b" if crossed else "a"), (2, "a" if crossed else "b")):
            rows.append((f / RATE, tr, *path[person][f], tr))
            feats[(f, tr)] = look[person] + 0.3 * rng.normal(size=16)
    df = pd.DataFrame(rows, columns=["t", "player_id", "x", "y", "track_id"])
    fixed, found = undo_contact_swaps(df, feats, RATE)
    assert [(s.side, abs(s.frame - 150) <= 1) for s in found] == [("after", True)]
    for ident, person in ((1, "a"), (2, "b")):
        mine = fixed[fixed.player_id == ident].sort_values("t")[["x", "y"]].to_numpy()
        assert len(mine) == n and (np.linalg.norm(mine - path[person], axis=1) > 1e-9).sum() <= 4
