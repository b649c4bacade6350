"""An identity the layer put on another player's track for a moment and took back (perception.identity.swap_back)."""

import numpy as np
import pandas as pd
import pytest

from perception.errors import ConfigError
from perception.identity.swap_back import SwapBackConfig, swap_backs, undo_swap_backs

RATE = 10.0


def _game(flicker=(60, 70, 80), stint=(100, 111), n=200, b_elsewhere=False):
    """Identity 1 on track 1 (player a at y = 0), identity 2 on track 2 (player b, 1 m away at y = 1). Track 1
    misses the frames of ``flicker`` and ``stint``; in them the layer gives identity 1 to track 2 and identity 2
    none (with ``b_elsewhere``: identity 2 on a track 9 meanwhile)."""
    gone = set(flicker) | set(range(*stint))
    rows = []
    for f in range(n):
        x = 0.1 * f
        if f in gone:
            rows.append((f / RATE, 1, x, 1.0, 2))
            if b_elsewhere:
                rows.append((f / RATE, 2, x + 5.0, 1.0, 9))
            continue
        rows.append((f / RATE, 1, x, 0.0, 1))
        rows.append((f / RATE, 2, x, 1.0, 2))
    return pd.DataFrame(rows, columns=["t", "player_id", "x", "y", "track_id"])


def test_flickers_and_a_short_stint_go_back_to_the_tracks_identity():
    df = _game()
    back = swap_backs(df, RATE)
    assert (back > 0).sum() == 3 + 11 and set(back[back > 0]) == {2}
    out, n = undo_swap_backs(df, RATE)
    assert n == 14
    assert (out[out.track_id == 2]["player_id"] == 2).all()  # track 2 is b's throughout
    assert (out[out.player_id == 1]["track_id"] == 1).all()  # identity 1 never jumps to b
    assert len(out) == len(df)


def test_a_long_stint_is_left_to_the_other_corrections():
    df = _game(flicker=(), stint=(100, 130))  # 3 s > max_s
    assert not swap_backs(df, RATE).any()
    assert swap_backs(df, RATE, SwapBackConfig(max_s=3.5)).sum() > 0


def test_nothing_is_given_back_when_the_tracks_identity_was_elsewhere():
    df = _game(b_elsewhere=True)
    assert not swap_backs(df, RATE).any()
    out, n = undo_swap_backs(df, RATE)
    assert n == 0 and out is df


def test_an_identity_that_moves_on_to_a_new_track_is_kept():
    df = _game(flicker=(), stint=(100, 111))
    df.loc[(df.player_id == 1) & (df.t > 11.05), "track_id"] = 7  # after the stint identity 1 is on track 7
    assert not swap_backs(df, RATE).any()


def test_config_is_checked():
    with pytest.raises(ConfigError, match="swap_back.max_s"):
        SwapBackConfig(max_s=0)
    with pytest.raises(ConfigError, match="swap_back.gap_s"):
        SwapBackConfig(gap_s=-1)
    assert not swap_backs(pd.DataFrame(columns=["t", "player_id", "x", "y", "track_id"]), RATE).any()
    assert np.array_equal(swap_backs(_game(flicker=(), stint=(0, 0)), RATE), np.zeros(400, np.int64))
