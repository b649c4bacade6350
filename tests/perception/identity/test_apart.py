"""Identity changes between tracks that never met, undone in the recorded samples (perception.identity.apart)."""

import numpy as np
import pandas as pd
import pytest

from perception.errors import ConfigError
from perception.identity.apart import ApartConfig, apart_changes, undo_apart_changes

RATE = 10.0


def _game(cycle=(300, 350), n=600, near=False, blip=None):
    """Tracks 1, 2, 3 under identities 1, 2, 3, running in parallel 30 m apart (with ``near``: tracks 1 and 2
    side by side 1 m apart). From frame ``cycle[0]`` the layer rotates the identities (track 1 -> 3, track 2 ->
    1, track 3 -> 2) until ``cycle[1]``, then gives track 1 identity 2 and track 3 its own back to the end: a
    three-way change through a third track, as on Hawk-Eye 20. ``blip``: a frame where track 1 shows identity
    9 (a one-frame flicker inside the cycle)."""
    y = {1: 0.0, 2: 1.0 if near else 30.0, 3: 60.0}
    rows = []
    for f in range(n):
        who = {1: 1, 2: 2, 3: 3}
        if cycle[0] <= f < cycle[1]:
            who = {1: 3, 2: 1, 3: 2}
        elif f >= cycle[1]:
            who = {1: 2, 2: 1, 3: 3}
        if blip is not None and f == blip:
            who[1] = 9
        for tr, ident in who.items():
            rows.append((f / RATE, ident, 0.05 * f, y[tr], tr))
    return pd.DataFrame(rows, columns=["t", "player_id", "x", "y", "track_id"])


def test_a_three_way_change_between_tracks_far_apart_is_undone():
    df = _game()
    ids, undone = apart_changes(df, RATE)
    assert {(ch.frame, ch.track) for ch in undone} >= {(300, 1), (300, 2), (300, 3)}
    out, n = undo_apart_changes(df, RATE)
    assert n == int((df.player_id != df.track_id).sum())  # every sample off its track's identity went back
    for tr in (1, 2, 3):
        assert (out[out.track_id == tr]["player_id"] == tr).all()
    assert len(out) == len(df)


def test_a_flicker_inside_the_change_is_given_back_too():
    out, _ = undo_apart_changes(_game(blip=320), RATE)
    assert (out[out.track_id == 1]["player_id"] == 1).all()


def test_tracks_that_met_keep_the_layers_changes():
    df = _game(near=True)  # tracks 1 and 2 within 1 m: an exchange between them may be a tracker swap
    ids, undone = apart_changes(df, RATE)
    assert all({ch.track, ch.holder} != {1, 2} for ch in undone)
    out, _ = undo_apart_changes(df, RATE)
    assert (out[(out.track_id == 2) & (out.t >= 35.0)]["player_id"] == 1).all()  # the 1 <-> 2 exchange kept
    assert (out[out.track_id == 3]["player_id"] == 3).all()  # track 3, 59 m from both, keeps its own


def test_a_wider_apart_distance_reaches_tracks_that_came_nearer():
    df = _game()
    _, undone = apart_changes(df, RATE, ApartConfig(apart_m=40.0))  # tracks 1 and 2 were 30 m apart: met
    assert all({ch.track, ch.holder} != {1, 2} for ch in undone)


def test_nothing_to_undo_without_changes():
    df = _game(cycle=(700, 800))
    out, n = undo_apart_changes(df, RATE)
    assert n == 0 and np.array_equal(
        out.sort_values(["player_id", "t"]).to_numpy(), df.sort_values(["player_id", "t"]).to_numpy()
    )
    empty, n = undo_apart_changes(df.iloc[:0], RATE)
    assert n == 0 and empty.empty


def _handover(n=400, lost=200, found=215):
    """Track 1 follows its player under identity 1 until it is lost at frame ``lost``; track 2 starts on the same
    player in the next frame, 30 m from track 3 (identity 3, always seen), under a wrong identity 7 until the layer
    gives it identity 1 at ``found``. Tracks 1 and 2 are never seen together (a new track on the lost one's
    player, as on procedural 89)."""
    rows = []
    for f in range(n):
        x = 0.05 * f
        rows.append((f / RATE, 3, x, 30.0, 3))
        if f < lost:
            rows.append((f / RATE, 1, x, 0.0, 1))
        else:
            rows.append((f / RATE, 7 if f < found else 1, x, 0.0, 2))
    return pd.DataFrame(rows, columns=["t", "player_id", "x", "y", "track_id"])


def test_a_new_track_on_a_lost_tracks_player_keeps_its_identity():
    df = _handover()
    old = ApartConfig(together_s=0.0)  # never seen together reads as never met: a right change undone
    _, undone = apart_changes(df, RATE, old)
    assert [(ch.frame, ch.track, ch.old, ch.new, ch.holder) for ch in undone] == [(215, 2, 7, 1, 1)]
    out, n = undo_apart_changes(df, RATE)  # together_s = 1 s
    assert n == 0 and (out[(out.track_id == 2) & (out.t >= 21.5)]["player_id"] == 1).all()
    far = _game()  # tracks seen together for the whole window, 30 m apart: still undone
    assert apart_changes(far, RATE)[1] == apart_changes(far, RATE, old)[1] != []


@pytest.mark.parametrize("name", ["apart_m", "window_s", "gap_s", "held_s", "settle_s"])
def test_bad_settings_name_the_key(name):
    with pytest.raises(ConfigError, match=f"apart.{name}"):
        ApartConfig(**{name: 0.0})
    with pytest.raises(ConfigError, match="apart.together_s"):
        ApartConfig(together_s=-1.0)
