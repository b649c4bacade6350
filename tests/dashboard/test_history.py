"""PositionHistory: appending, resets, analytics input, trails and samples."""

from __future__ import annotations

import numpy as np
import pytest

from dashboard.history import PositionHistory
from perception.errors import ProtocolError


def _walk(h: PositionHistory, n: int = 30, t0: int = 1_000_000) -> None:
    for k in range(n):
        h.append(t0 + k * 100_000, k, [1, 2], [[0.1 * k, 0.0], [20.0, 1.0]])  # player 2 is off the court


def test_append_marks_on_field_and_feeds_track_frames_in_seconds():
    h = PositionHistory((28.0, 15.0))
    _walk(h)
    assert len(h) == 30 and h.player_ids() == [1, 2]
    tf = h.track_frames()
    assert tf[0].t == 0.0 and tf[-1].t == pytest.approx(2.9)
    assert tf[0].on_field.tolist() == [True, False]
    assert [f.period for f in h.track_frames(period_s=1.0)][::10] == [1, 2, 3]
    assert len(h.track_frames(upto=10, start=4)) == 6


def test_repeated_time_is_refused_and_time_going_back_starts_a_new_history():
    h = PositionHistory()
    _walk(h, 5)
    gen = h.generation
    assert not h.append(1_400_000, 99, [1], [[0, 0]]) and h.dropped == 1
    assert h.append(500_000, 100, [3], [[0, 0]])
    assert len(h) == 1 and h.generation == gen + 1 and h.player_ids() == [3]


def test_bad_input_raises_protocol_error_naming_the_field():
    h = PositionHistory()
    with pytest.raises(ProtocolError, match="position"):
        h.append(1, 1, [1], [[np.nan, 0.0]])
    with pytest.raises(ProtocolError, match="2 ids but 1 positions"):
        h.append(1, 1, [1, 2], [[0.0, 0.0]])


def test_trails_samples_and_max_frames():
    h = PositionHistory(max_frames=20)
    _walk(h, 30)
    assert len(h) == 20 and h.trimmed == 10
    tr = h.trails(1.0)
    assert tr[1].shape == (11, 2) and tr[1][-1, 0] == pytest.approx(2.9)
    s = h.samples(since_s=1.5)
    assert len(s["t"]) == 2 * 5 and s["t"].min() == pytest.approx(1.5)
