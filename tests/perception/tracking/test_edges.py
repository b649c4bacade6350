"""The tracker on a football pitch whose rig does not see the edges (the soccer-8 case): a player is not
detected in the 2.5 m strip inside the touchline, so the track is lost metres before the edge and the
re-entry is first seen metres inside it."""

from __future__ import annotations

import dataclasses

import numpy as np

from perception.tools.tracking.scripted_scene import first_last_ids, run_scripted, teammate_features
from perception.tracking.config import TrackingConfig, ablation_config

RATE = 10.0
DIM = 16
SEEN_Y = 31.5  # |y| beyond this (2.5 m inside the touchlines at +-34 m) is never detected


def _identities(n, seed=0):
    return teammate_features(n, DIM, seed)


def _run(cfg, frames, ident, seed=0, seen_y=SEEN_Y):
    """Track the frames on the pitch; players beyond ``|y| = seen_y`` are not detected."""
    seen = [{p: xy for p, xy in pos.items() if abs(xy[1]) < seen_y} for pos in frames]
    return run_scripted(cfg, seen, ident, "football", seed, RATE)


_first_last = first_last_ids


def _weak_copy(ident: np.ndarray, src: int, dst: int, cosine: float, seed: int = 1) -> None:
    """Make ``ident[dst]`` a vector of ``ident[src]``'s length at ``cosine`` to it (the same person looking
    different: turned, in a shadow)."""
    other = np.random.default_rng(seed).normal(size=ident.shape[1])
    other -= (other @ ident[src]) / (ident[src] @ ident[src]) * ident[src]  # orthogonal to him before
    n = np.linalg.norm(ident[src])
    ident[dst] = (cosine * ident[src] / n + np.sqrt(1 - cosine**2) * other / np.linalg.norm(other)) * n


def _touchline_frames(newcomers: bool):
    """Player 0 runs out across the +y touchline at x = 10 (last seen 2.5 m inside it, moving out at 3 m/s),
    is away about 5 s and comes back across it at x = 14 (first seen 2.5 m inside); player 1 moves about
    mid-pitch. With ``newcomers``, while 0 is away, player 2 enters across the other touchline and player 3
    (same kit) across the same touchline 30 m along it."""
    frames = []
    for f in range(150):
        t = f / RATE
        pos = {1: (-3.0 + np.sin(t), 1.0 + np.cos(0.7 * t))}
        if t < 4.7:
            pos[0] = (10.0, 22.0 + 3.0 * t)  # out over y = 34 at 4 s
        elif t >= 9.0:
            pos[0] = (14.0, 36.0 - 3.0 * (t - 9.0))  # back in over y = 34 at 9.7 s
        if newcomers and t >= 5.0:
            pos[2] = (-30.0, -36.0 + 3.0 * (t - 5.0))
            pos[3] = (-20.0, 36.0 - 3.0 * (t - 5.0))
        frames.append(pos)
    return frames


def test_lost_inside_the_touchline_and_back_inside_it_keeps_the_id():
    ident = _identities(2, seed=5)
    out, tracker = _run(ablation_config("full"), _touchline_frames(False), ident)
    before, after = _first_last(out, 0)
    assert before == after
    assert any(e.track_id == before and e.across_edge == 3 for e in tracker.events)
    assert len({m[1] for m in out if 1 in m}) == 1
    # without the edge rules (the basketball behaviour) the re-entry, first seen 2.5 m inside, is a new player
    never = ablation_config("full", TrackingConfig(edge_rules="never"))
    out, _ = _run(never, _touchline_frames(False), ident)
    before, after = _first_last(out, 0)
    assert before != after


def test_a_different_player_entering_elsewhere_does_not_take_the_id():
    ident = _identities(4, seed=5)
    out, _ = _run(ablation_config("full"), _touchline_frames(True), ident)
    a0, a1 = _first_last(out, 0)
    assert a0 == a1  # the player who left gets his id back
    for p in (2, 3):  # ... and neither newcomer (the same touchline 30 m along, or the other one) took it
        c0, c1 = _first_last(out, p)
        assert c0 == c1 and c0 != a0


def _hidden_sprint_frames():
    """Player 0 sprints along the pitch at 6 m/s and is hidden for 0.8 s mid-pitch (4.8 m on); player 1
    stands 8 m away."""
    frames = []
    for f in range(50):
        pos = {0: (-20.0 + 0.6 * f, 5.0), 1: (-5.0, -3.0)}
        if 20 <= f < 28:
            del pos[0]
        frames.append(pos)
    return frames


def test_a_sprinter_hidden_mid_pitch_is_regained_around_his_prediction():
    ident = _identities(2, seed=2)
    out, tracker = _run(ablation_config("full"), _hidden_sprint_frames(), ident)
    before, after = _first_last(out, 0)
    assert before == after
    assert any(e.track_id == before and e.across_edge == -1 for e in tracker.events)
    # around where it was last seen (the local radius, r = 1 + 2.5 * 0.8 = 3 m) it is out of reach
    last_box = ablation_config("full", dataclasses.replace(TrackingConfig(), regain_at_prediction=False))
    out, _ = _run(last_box, _hidden_sprint_frames(), ident)
    before, after = _first_last(out, 0)
    assert before != after


def _halfway_frames():
    """Near the half-way line the soccer-8 rig misses a 5 m strip: player 0 jogs out across the -y touchline
    at 2.5 m/s (last seen 4.6 m inside it, so 1.8 s from the line), is away 4 s and comes back 20 m along
    it at 3 m/s (first seen 4.6 m inside); player 1 moves about mid-pitch."""
    frames = []
    for f in range(140):
        t = f / RATE
        pos = {1: (-20.0 + np.sin(t), 1.0 + np.cos(0.7 * t))}
        if t < 4.0:
            pos[0] = (-3.0, -20.0 - 2.5 * t)  # out over y = -34 at 5.6 s
        elif 5.0 <= t < 6.0:
            pos[0] = (-3.0, -34.5)
        elif t >= 9.5:
            pos[0] = (17.0, -35.0 + 3.0 * (t - 9.5))  # 20 m along the line
        frames.append(pos)
    return frames


def test_a_track_lost_5_m_inside_while_jogging_out_has_left_across_that_edge():
    ident = _identities(2, seed=7)
    out, tracker = _run(ablation_config("full"), _halfway_frames(), ident, seen_y=29.4)
    before, after = _first_last(out, 0)
    assert before == after
    assert any(e.track_id == before and e.across_edge == 2 for e in tracker.events)
    # without the exit horizon the track stays "lost inside" 2.5 m further on, and the re-entry seen 5 m
    # inside and 20 m along, 5.5 s later, is beyond the local radius (at most 15 m)
    short = ablation_config("full", TrackingConfig(exit_horizon_s=0.0))
    out, _ = _run(short, _halfway_frames(), ident, seen_y=29.4)
    before, after = _first_last(out, 0)
    assert before != after


def _goal_line_step_frames():
    """A goalkeeper (player 0) walks out over the +x goal line at 0.8 m/s, is away 0.6 s and walks straight
    back in; after it he is player 4, whose appearance is only weakly like his own before (a turned body,
    the goal's shadow); player 1 stands mid-pitch."""
    frames = []
    for f in range(60):
        pos = {1: (0.0, 5.0)}
        if f < 30:
            pos[0] = (50.0 + 0.08 * f, 0.5)
        elif f >= 36:
            pos[4] = (52.2 - 0.08 * (f - 36), 0.6)
        frames.append(pos)
    return frames


def test_a_goalkeeper_stepping_over_his_line_and_straight_back_keeps_the_id():
    ident = _identities(5, seed=3)
    _weak_copy(ident, 0, 4, 0.3)  # cosine 0.3 to his appearance before
    out, _ = _run(ablation_config("full"), _goal_line_step_frames(), ident)
    assert _first_last(out, 0)[1] == _first_last(out, 4)[0] == _first_last(out, 4)[1]
    # scored on appearance alone as a left track (0.3 < edge_regain_threshold), he would be a new player
    cfg = ablation_config("full", TrackingConfig(recent_exit_s=0.0))
    out, _ = _run(cfg, _goal_line_step_frames(), ident)
    assert _first_last(out, 0)[1] != _first_last(out, 4)[0]


def _touchline_return_as(player: int):
    """Player 0 runs out across the +y touchline (as in ``_touchline_frames``) and comes back 5 s later as
    ``player`` (another appearance vector for the same person); player 1 moves about mid-pitch."""
    frames = []
    for f, pos in enumerate(_touchline_frames(False)):
        if f / RATE >= 9.0:
            pos[player] = pos.pop(0)
        frames.append(pos)
    return frames


def test_with_everyone_on_the_team_sheet_tracked_a_weak_reentry_keeps_the_id():
    ident = _identities(5, seed=5)
    _weak_copy(ident, 0, 4, 0.7)  # cosine 0.7 to his appearance before: a regain score of about 0.35 < 0.40
    frames = _touchline_return_as(4)
    kept = []
    for roster in (0, 2, 3):  # not known; the two people of the scene; one more on the sheet, not yet seen
        out, _ = _run(ablation_config("full", TrackingConfig(roster_size=roster)), frames, ident)
        kept.append(_first_last(out, 0)[0] == _first_last(out, 4)[0] == _first_last(out, 4)[1])
    # only when every person on the sheet already has an id must the re-entry be one of them
    assert kept == [False, True, False]


def _late_seen_runner_frames():
    """Player 0 leaves across the +y touchline at x = 10 as in ``_touchline_frames`` (last seen 2.5 m inside
    it), is away 5 s and sprints back in at x = 14 at 6 m/s, not detected until 9 m inside the touchline (a
    wider blind strip there); player 1 moves about mid-pitch."""
    frames = [{p: xy for p, xy in pos.items() if abs(xy[1]) < SEEN_Y} for pos in _touchline_frames(False)[:100]]
    for f in range(100, 160):
        t = f / RATE
        pos = {1: (-3.0 + np.sin(t), 1.0 + np.cos(0.7 * t))}
        y = 36.0 - 6.0 * (t - 10.0)
        if y < 25.0:
            pos[0] = (14.0, y)
        frames.append(pos)
    return frames


def test_a_sprinter_first_seen_9_m_inside_entered_across_the_touchline():
    ident = _identities(2, seed=5)
    frames = _late_seen_runner_frames()
    out, _ = _run(ablation_config("full"), frames, ident, seen_y=99.0)
    before, after = _first_last(out, 0)
    assert before == after
    # with only the distance test (entry_far_m = 6 m) he would be somebody new
    out, _ = _run(ablation_config("full", TrackingConfig(entry_back_s=0.0)), frames, ident, seen_y=99.0)
    before, after = _first_last(out, 0)
    assert before != after
