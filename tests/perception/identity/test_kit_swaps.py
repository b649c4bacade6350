"""Id swaps between the teams undone by each identity's kit team (perception.identity.kit_swaps)."""

import numpy as np
import pandas as pd
import pytest

from perception.errors import ConfigError
from perception.identity.kit_swaps import KitSwapConfig, kit_swaps, undo_kit_swaps

RATE = 10.0


def _game(swap_at=300, meet=True, lag=20, n=600, back_at=None):
    """Players A (team 0, y = 0) and B (team 1, 20 m away unless ``meet``: then 0.5 m at ``swap_at``, 1 m further
    every 5 s before and after) run side by side; the tracker swaps their identities 1 and 2 right after ``swap_at`` (and
    back at ``back_at``); each sample's kit team is its player's, seen ``lag`` frames late after each swap (the
    kit vote lags). Returns samples, kit, truth."""
    rows, kit, truth = [], [], []
    for f in range(n):
        yb = 0.5 + abs(f - swap_at) * 0.02 if meet else 20.0
        swapped = swap_at < f and (back_at is None or f < back_at)
        for player, y in ((1, 0.0), (2, yb)):
            ident = 3 - player if swapped else player
            rows.append((f / RATE, ident, 0.05 * f, y, ident))
            late = swap_at < f <= swap_at + lag or (back_at is not None and back_at <= f < back_at + lag)
            team = player - 1
            kit.append(1 - team if late else team)
            truth.append(player)
    return (
        pd.DataFrame(rows, columns=["t", "player_id", "x", "y", "track_id"]),
        np.array(kit),
        np.array(truth),
    )


def test_a_swap_between_the_teams_where_they_met_is_undone_from_the_contact():
    df, kit, truth = _game()
    ids, found = kit_swaps(df, kit, RATE)
    assert len(found) == 1 and found[0].first == 301 and found[0].last == 599
    assert (ids == truth).all()
    out, _ = undo_kit_swaps(df, kit, RATE)
    assert len(out) == len(df) and set(out.player_id) == {1, 2}


def test_two_identities_that_never_met_keep_their_samples():
    df, kit, _truth = _game(meet=False)
    ids, found = kit_swaps(df, kit, RATE)
    assert found == [] and (ids == df.player_id.to_numpy()).all()


def test_a_swap_there_and_back_shorter_than_the_hold_is_left_alone():
    df, kit, truth = _game(swap_at=300, back_at=350)  # 5 s swapped < hold_s 8 s
    ids, found = kit_swaps(df, kit, RATE)
    assert found == []
    ids, found = kit_swaps(df, kit, RATE, KitSwapConfig(hold_s=3.0))  # a shorter hold undoes it
    frame = np.round(df.t.to_numpy() * RATE)
    assert len(found) == 1 and (ids == truth)[(frame > 300) & (frame < 350)].all()


def test_one_identity_flipping_alone_is_no_swap():
    df, kit, _truth = _game()
    kit = np.where(df.player_id.to_numpy() == 2, 1, kit)  # identity 2's kit never changes
    ids, found = kit_swaps(df, kit, RATE)
    assert found == []


def test_bad_settings_and_lengths_are_refused():
    with pytest.raises(ConfigError, match="kit_swaps.hold_s"):
        KitSwapConfig(hold_s=0)
    with pytest.raises(ConfigError, match="kit_swaps.pair_s"):
        KitSwapConfig(pair_s=-1)
    df, kit, _ = _game(n=50)
    with pytest.raises(ValueError, match="kit"):
        kit_swaps(df, kit[:-1], RATE)


def test_samples_of_a_run_without_camera_crops_have_no_kit_team():
    from types import SimpleNamespace

    from perception.tools.analytics.e2e_kits import sample_kits

    df, _kit, _ = _game(n=30)
    kit = sample_kits(df, [], SimpleNamespace(crops=[[] for _ in range(30)]), RATE, None)
    assert kit.shape == (len(df),) and (kit == -1).all()
    assert kit_swaps(df, kit, RATE)[1] == []
