"""The gaps of an identity's samples against the truth (perception.tools.analytics.e2e_gaps)."""

import numpy as np
import pandas as pd

from perception.tools.analytics.e2e_gaps import gap_figures
from perception.types import GroundTruth

RATE = 10.0


def _truth(n=300):
    """One person (id 7) running a circle of radius 3 m at 1.5 m/s."""
    k = np.arange(n)
    a = 0.5 * k / RATE
    xy = np.stack([3 * np.cos(a), 3 * np.sin(a)], axis=1)
    gts = [GroundTruth(frame_id=i, t_capture_us=int(i * 1e5), player_ids=np.array([7]),
                       boxes=np.array([[*xy[i], 0.9, 0.5, 0.5, 1.8, 0.0]]), joints=np.zeros((1, 15, 3)),
                       on_court=np.ones(1, bool)) for i in range(n)]
    return xy, gts


def test_bridged_and_dropped_gaps_are_measured_against_the_truth():
    xy, gts = _truth()
    keep = np.ones(len(xy), bool)
    keep[50:70] = False  # 2.1 s between samples 49 and 70: bridged at gap_s = 5
    keep[150:220] = False  # 7.1 s: longer than gap_s, dropped
    f = np.flatnonzero(keep)
    samples = pd.DataFrame({"t": f / RATE, "player_id": 3, "x": xy[f, 0], "y": xy[f, 1], "track_id": 1})
    fig = gap_figures(samples, gts, RATE, 5.0, {3: 7})[3]
    assert fig["bridged_s"] == 2.1 and fig["dropped_s"] == 7.1
    assert abs(fig["bridged_truth_m"] - 2.1 * 1.5) < 0.05  # the arc the person ran
    assert fig["bridged_line_m"] < fig["bridged_truth_m"] - 0.1  # the chord is shorter than the arc
    assert abs(fig["bridged_line_m"] - 2 * 3 * np.sin(0.5 * 2.1 / 2)) < 0.01
    assert abs(fig["dropped_truth_m"] - 7.1 * 1.5) < 0.05
    whole = gap_figures(samples.iloc[:0], gts, RATE, 5.0, {})
    assert whole == {}


def test_a_gap_the_truth_had_off_the_court_or_unseen_is_counted_as_such():
    xy, gts = _truth()
    for i in range(100, 130):  # 3 s off the court, of which 1 s out of every sensor
        gts[i].on_court[:] = False
    for i in range(len(gts)):
        seen = not 110 <= i < 120
        gts[i].point_labels = {"n0": np.array([7, -1] if seen else [-1], np.int32)}
        gts[i].visibility = {"c0": np.array([0.8 if seen else 0.0])}
    keep = np.ones(len(xy), bool)
    keep[95:135] = False
    keep[200:210] = False  # a gap on the court, seen: neither
    f = np.flatnonzero(keep)
    samples = pd.DataFrame({"t": f / RATE, "player_id": 3, "x": xy[f, 0], "y": xy[f, 1], "track_id": 1})
    fig = gap_figures(samples, gts, RATE, 5.0, {3: 7})[3]
    assert fig["off_court_s"] == 3.0 and fig["unseen_s"] == 1.0 and fig["hidden_s"] == 3.0
    none = gap_figures(samples, gts, RATE, 5.0, {3: 99})[3]  # a person the truth never had
    assert none["off_court_s"] == 0.0 and none["unseen_s"] == 0.0
