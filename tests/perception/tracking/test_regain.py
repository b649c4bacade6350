import numpy as np
import pytest

from perception.geometry.courts import basketball_court
from perception.tracking.regain import LostInfo, edge_distance, interpolate_gap, regain_scores
from perception.tracking.simulated_scene import player_box

COURT = basketball_court()
KW = dict(alpha=0.5, geometry=True, radius_m=1.0, growth_mps=2.0, radius_max_m=10.0, entry_margin_m=2.0)


def test_edge_distance_signs():
    d = edge_distance(COURT, np.array([[13.0, 0.0], [15.0, 0.0]]), 1)
    assert d == pytest.approx([1.0, -1.0])


def test_edge_constraint():
    left = LostInfo(player_box(np.array([14.5, 1.0])), 5.0, 1, np.zeros((0, 2)))
    dets = np.stack([player_box(np.array([13.5, -3.0])), player_box(np.array([0.0, -7.0]))])
    s = regain_scores(dets, np.full((2, 1), 0.9), [left], np.zeros((0, 2)), COURT, **KW)
    assert s[0, 0] == pytest.approx(0.9)  # same edge: the appearance score
    assert s[1, 0] == -1.0  # the -y side: not allowed


def test_local_radius_grows_and_count_consistency():
    lost = LostInfo(player_box(np.array([0.0, 0.0])), 0.5, -1, np.zeros((0, 2)))
    far = np.stack([player_box(np.array([3.0, 0.0]))])
    assert regain_scores(far, np.full((1, 1), 0.9), [lost], np.zeros((0, 2)), COURT, **KW)[0, 0] == -1.0
    lost.lost_s = 2.0  # radius 1 + 2 * 2 = 5 m
    s = regain_scores(far, np.full((1, 1), 0.9), [lost], np.zeros((0, 2)), COURT, **KW)[0, 0]
    assert 0 < s < 0.9
    # another player now stands in the circle who was not there at the loss: inconsistent count
    crowded = regain_scores(far, np.full((1, 1), 0.9), [lost], np.array([[1.0, 1.0]]), COURT, **KW)
    assert crowded[0, 0] == -1.0
    lost.neighbours = np.array([[1.2, 0.8]])  # ... unless somebody was there before too
    assert regain_scores(far, np.full((1, 1), 0.9), [lost], np.array([[1.0, 1.0]]), COURT, **KW)[0, 0] > 0


def test_interpolation():
    rows = interpolate_gap(player_box(np.array([0.0, 0.0])), 10, player_box(np.array([4.0, 2.0])), 14)
    assert rows[:, 0].tolist() == [11, 12, 13]
    assert rows[1, 1:3] == pytest.approx([2.0, 1.0])
