"""The regain module's edge rules (a rig that does not see the pitch edges), rule by rule."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from perception.errors import ConfigError
from perception.geometry.courts import basketball_court, football_pitch
from perception.tools.tracking.simulated_scene import player_box
from perception.tracking.config import TrackingConfig
from perception.tracking.regain import (
    LostInfo,
    edge_rules_active,
    exit_time,
    regain_costs,
    regain_scores,
    regain_thresholds,
)

PITCH = football_pitch()  # 105 x 68 m: half length 52.5, half width 34
KW = dict(alpha=0.5, geometry=True, radius_m=1.0, growth_mps=2.5, radius_max_m=15.0, entry_margin_m=2.0)
NONE = np.zeros((0, 2))


def _score(det_xy, velocity, left: LostInfo, **kw) -> float:
    dets = player_box(np.asarray(det_xy, dtype=np.float64))[None]
    vel = None if velocity is None else np.asarray(velocity, dtype=np.float64)[None]
    return float(regain_scores(dets, np.full((1, 1), 0.8), [left], NONE, PITCH, det_velocity=vel,
                               **{**KW, **kw})[0, 0])


def test_far_entry_needs_inward_motion_and_the_far_band():
    # left across the +y touchline (edge 3) at x = 10; a young track 3 m inside it, 4 m along the line
    left = LostInfo(player_box(np.array([10.0, 34.3])), 5.0, 3, NONE)
    far = dict(entry_far_m=4.0, entry_inward_mps=0.5)
    assert _score((14.0, 31.0), (0.0, -3.0), left) == -1.0  # the 2 m entry margin alone: too far inside
    assert _score((14.0, 31.0), (0.0, -3.0), left, **far) == pytest.approx(0.8)  # moving in from the line
    assert _score((14.0, 31.0), (0.0, 1.0), left, **far) == -1.0  # moving out: not an entry
    assert _score((14.0, 31.0), (2.0, -0.3), left, **far) == -1.0  # along the line: not an entry either
    assert _score((14.0, 31.0), None, left, **far) == -1.0  # no velocity known: only the entry margin
    assert _score((14.0, 29.5), (0.0, -3.0), left, **far) == -1.0  # 4.5 m inside: beyond entry_far_m
    # moving in from the other touchline (edge 2) is no entry across edge 3
    assert _score((14.0, -31.0), (0.0, 3.0), left, **far) == -1.0


def test_far_entry_across_another_edge_near_the_exit_point():
    # left across the -x goal line (edge 0) near the (-x, -y) corner; comes back 3 m inside the -y touchline
    left = LostInfo(player_box(np.array([-52.8, -28.0])), 3.0, 0, NONE)
    kw = dict(entry_far_m=4.0, exit_radius_m=6.0, exit_growth_mps=1.0)
    assert _score((-49.5, -31.0), (0.0, 2.5), left, **kw) == pytest.approx(0.8)  # 4.5 m from the exit point
    assert _score((-49.5, -31.0), (0.0, 2.5), left, **dict(kw, entry_far_m=0.0)) == -1.0
    assert _score((-30.0, -31.0), (0.0, 2.5), left, **kw) == -1.0  # 23 m away: outside the exit radius


def test_thresholds_per_kind_of_lost_track():
    lost = [LostInfo(np.zeros(7), 1.0, 3, NONE), LostInfo(np.zeros(7), 1.0, -1, NONE)]
    assert list(regain_thresholds(lost, 0.4, 0.45)) == pytest.approx([0.45, 0.4])
    assert list(regain_thresholds(lost, 0.55, None)) == pytest.approx([0.55, 0.55])


def test_costs_rank_left_tracks_of_equal_score_by_the_exit_point():
    # two players left across the same touchline; one young track of about the same appearance to both
    lost = [LostInfo(player_box(np.array([-46.7, 35.9])), 4.0, 3, NONE),
            LostInfo(player_box(np.array([-50.7, 31.4])), 4.0, 3, NONE)]
    det = player_box(np.array([-50.2, 32.2]))[None]
    s = np.array([[0.50, 0.49]])
    thr = np.array([0.45, 0.45])
    plain = regain_costs(s, thr, det, lost)
    assert np.argmin(plain[0]) == 0  # appearance alone: the wrong one, by 0.01
    ranked = regain_costs(s, thr, det, lost, edge_rank_per_m=0.005)
    assert np.argmin(ranked[0]) == 1  # 0.9 m from its exit point against 5.1 m
    # the distance never lets a pair below its threshold through, and in-field pairs are not ranked by it
    assert regain_costs(np.array([[0.40, -1.0]]), thr, det, lost, edge_rank_per_m=0.005)[0, 0] == 1e6
    inside = [dataclasses.replace(lost[0], exit_edge=-1)]
    assert regain_costs(s[:, :1], thr[:1], det, inside, edge_rank_per_m=0.005)[0, 0] == pytest.approx(0.5)


def test_edge_rules_are_for_the_pitch_by_default():
    assert edge_rules_active("auto", PITCH)
    assert not edge_rules_active("auto", basketball_court())
    assert edge_rules_active("always", basketball_court())
    assert not edge_rules_active("never", PITCH)


def test_edge_rule_config_is_checked():
    with pytest.raises(ConfigError, match="tracking.edge_rules"):
        dataclasses.replace(TrackingConfig(), edge_rules="on").validate()
    with pytest.raises(ConfigError, match="tracking.entry_far_m"):
        dataclasses.replace(TrackingConfig(), entry_far_m=-1.0).validate()


def test_exit_time_is_the_first_edge_the_velocity_crosses():
    # 4.5 m inside the -y touchline, jogging out at 2.5 m/s: 1.8 s to the line
    edge, eta = exit_time(PITCH, np.array([-3.0, -29.5]), np.array([0.0, -2.5]))
    assert edge == 2 and eta == pytest.approx(1.8)
    # near a corner the nearer crossing wins: 1 m from the goal line at 2 m/s beats 3 m from the touchline
    edge, eta = exit_time(PITCH, np.array([51.5, 31.0]), np.array([2.0, 2.0]))
    assert edge == 1 and eta == pytest.approx(0.5)
    # running along the touchline: the goal line 52.5 m on, not the touchline 4 m away (0.2 m/s < 0.5 m/s)
    assert exit_time(PITCH, np.array([0.0, 30.0]), np.array([3.0, 0.2])) == (1, pytest.approx(17.5))
    assert exit_time(PITCH, np.array([0.0, 30.0]), np.array([0.0, 0.2])) == (-1, float("inf"))
