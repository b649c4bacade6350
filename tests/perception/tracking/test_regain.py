import numpy as np
import pytest

from perception.geometry.courts import basketball_court
from perception.tools.tracking.simulated_scene import player_box
from perception.tracking.regain import LostInfo, edge_distance, interpolate_gap, regain_scores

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


def test_exit_radius_lets_a_left_track_back_across_another_edge_nearby():
    # left across the +x baseline near the (+x, -y) corner; the detection enters across the -y side
    left = LostInfo(player_box(np.array([14.5, -6.0])), 2.0, 1, np.zeros((0, 2)))
    near = np.stack([player_box(np.array([11.0, -7.2]))])  # 3.7 m from the exit point
    far = np.stack([player_box(np.array([6.5, -7.2]))])  # 8.1 m from it
    app = np.full((1, 1), 0.8)
    assert regain_scores(near, app, [left], np.zeros((0, 2)), COURT, **KW)[0, 0] == -1.0  # same edge only
    kw = dict(KW, exit_radius_m=4.0)
    assert regain_scores(near, app, [left], np.zeros((0, 2)), COURT, **kw)[0, 0] == pytest.approx(0.8)
    assert regain_scores(far, app, [left], np.zeros((0, 2)), COURT, **kw)[0, 0] == -1.0
    # the radius grows by exit_growth_mps per second out: 4 + 1 * 5 = 9 m after 5 s
    left.lost_s = 5.0
    assert regain_scores(far, app, [left], np.zeros((0, 2)), COURT, exit_growth_mps=1.0, **kw)[0, 0] > 0
    # ... capped at radius_max_m
    left.lost_s = 30.0
    capped = dict(kw, radius_max_m=6.0)
    assert regain_scores(far, app, [left], np.zeros((0, 2)), COURT, exit_growth_mps=1.0, **capped)[0, 0] == -1.0
    # a detection deep inside the court never enters across an edge
    inside = np.stack([player_box(np.array([11.0, -3.0]))])
    assert regain_scores(inside, app, [left], np.zeros((0, 2)), COURT, exit_growth_mps=1.0, **kw)[0, 0] == -1.0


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


def test_count_radius_counts_players_in_a_smaller_circle():
    lost = LostInfo(player_box(np.array([0.0, 0.0])), 2.0, -1, np.zeros((0, 2)))  # r(t) = 5 m
    det = np.stack([player_box(np.array([3.0, 0.0]))])
    walked_in = np.array([[0.0, 4.0]])  # 4 m away now, nobody was within 5 m at the loss
    app = np.full((1, 1), 0.9)
    assert regain_scores(det, app, [lost], walked_in, COURT, **KW)[0, 0] == -1.0  # counted in r(t)
    assert regain_scores(det, app, [lost], walked_in, COURT, count_radius_m=2.5, **KW)[0, 0] > 0
    near = np.array([[0.5, 1.0]])  # inside 2.5 m: still an inconsistent count
    assert regain_scores(det, app, [lost], near, COURT, count_radius_m=2.5, **KW)[0, 0] == -1.0
