"""The tracker on hand-made scenes: crossings, exits and re-entries, newcomers."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from perception.errors import ConfigError, PipelineError
from perception.tools.tracking.scripted_scene import (
    first_last_ids,
    run_scripted,
    scripted_detections,
    teammate_features,
)
from perception.tracking.config import TrackingConfig, ablation_config
from perception.tracking.tracker import Tracker
from perception.types import Detections

RATE = 10.0
DIM = 16


def _identities(n, seed=0):
    return teammate_features(n, DIM, seed)


def _detections(frame, positions, ident, rng, views=3, noise=0.03):
    return scripted_detections(frame, positions, ident, rng, views, noise, RATE)


def _run(cfg, frames, ident, seed=0):
    return run_scripted(cfg, frames, ident, "basketball", seed, RATE)


def _bounce_frames():
    """Two players run at each other at the same speed, meet and turn back the way they came."""
    frames = []
    for f in range(40):
        s = 3.0 * (f / RATE)  # 3 m/s
        x = -abs(4.0 - s)  # player 0: from x = -4 to the meeting point x = 0 and back
        frames.append({0: (x, 0.0), 1: (-x, 0.15)})
    return frames


_first_last = first_last_ids


def test_crossing_equal_speed_keeps_ids_by_appearance():
    ident = _identities(2)
    frames = _bounce_frames()
    out, _ = _run(ablation_config("full"), frames, ident)
    a0, a1 = _first_last(out, 0)
    b0, b1 = _first_last(out, 1)
    assert a0 == a1 and b0 == b1 and a0 != b0
    # geometry alone cannot tell a bounce from a pass: the constant-velocity prediction swaps them
    geo, _ = _run(ablation_config("3d"), frames, ident)
    assert _first_last(geo, 0)[1] != _first_last(geo, 0)[0]


def test_crossing_straight_through_keeps_ids():
    ident = _identities(2, seed=3)
    frames = [{0: (-4.0 + 0.3 * f, 0.0), 1: (4.0 - 0.3 * f, 0.2)} for f in range(30)]
    out, _ = _run(ablation_config("full"), frames, ident)
    assert len({m[0] for m in out if 0 in m}) == 1 and len({m[1] for m in out if 1 in m}) == 1


def _exit_frames(newcomer: bool):
    """Player 0 runs out across the +x baseline, is away 5 s, and comes back across it; player 1 moves
    about in the middle; with ``newcomer`` player 2 (same kit) enters across the -y side while 0 is away."""
    frames = []
    for f in range(130):
        t = f / RATE
        pos = {1: (-3.0 + np.sin(t), 1.0 + np.cos(0.7 * t))}
        if t < 3.0:
            pos[0] = (9.0 + 2.0 * t, 2.0)  # reaches x = 15 (1 m beyond the baseline) at 3 s
        elif t >= 8.0:
            pos[0] = (15.0 - 2.0 * (t - 8.0), -1.5)  # back 5 s later, across the same baseline elsewhere
        if newcomer and t >= 4.5:
            pos[2] = (2.0, -8.5 + 2.0 * (t - 4.5))
        frames.append({p: xy for p, xy in pos.items() if abs(xy[0]) < 14.6})  # detections stop 0.6 m out
    return frames


def test_exit_and_return_across_the_baseline_keeps_the_id():
    ident = _identities(3, seed=5)
    out, tracker = _run(ablation_config("full"), _exit_frames(False), ident)
    before, after = _first_last(out, 0)
    assert before == after
    assert any(e.track_id == before and e.across_edge == 1 for e in tracker.events)
    assert len({m[1] for m in out if 1 in m}) == 1


def test_newcomer_elsewhere_does_not_take_the_id():
    ident = _identities(3, seed=5)
    frames = _exit_frames(True)
    out, _ = _run(ablation_config("full"), frames, ident)
    a0, a1 = _first_last(out, 0)
    c0, c1 = _first_last(out, 2)
    assert a0 == a1
    assert c0 == c1 and c0 != a0


def _corner_frames():
    """Player 0 leaves across the +x baseline near the (+x, -y) corner and, 5 s later, comes back across
    the -y sideline near that corner (as the simulator's players do); player 1 moves about in the middle."""
    frames = []
    for f in range(130):
        t = f / RATE
        pos = {1: (-3.0 + np.sin(t), 1.0 + np.cos(0.7 * t))}
        if t < 2.0:
            pos[0] = (11.0 + 2.0 * t, -5.5)  # out over x = 14 at 1.5 s
        elif t >= 7.0:
            pos[0] = (11.5 - 0.5 * (t - 7.0), -8.3 + 2.0 * (t - 7.0))  # in over y = -7.5 at 7.4 s
        frames.append({p: xy for p, xy in pos.items() if abs(xy[0]) < 14.6 and abs(xy[1]) < 8.1})
    return frames


def test_return_across_the_other_edge_near_the_corner_keeps_the_id():
    ident = _identities(2, seed=5)
    out, tracker = _run(ablation_config("full"), _corner_frames(), ident)
    before, after = _first_last(out, 0)
    assert before == after
    assert any(e.track_id == before and e.across_edge == 1 for e in tracker.events)
    # the strict same-edge rule (exit_radius_m: 0) gives the returning player a new id
    strict = ablation_config("full", TrackingConfig(exit_radius_m=0.0))
    out, _ = _run(strict, _corner_frames(), ident)
    before, after = _first_last(out, 0)
    assert before != after


def test_lost_inside_and_regained_is_interpolated():
    ident = _identities(2, seed=2)
    frames = []
    for f in range(50):
        pos = {0: (-5.0 + 0.15 * f, 0.0), 1: (3.0, 3.0 - 0.1 * f)}
        if 20 <= f < 30:
            del pos[0]  # hidden for a second
        frames.append(pos)
    rng = np.random.default_rng(0)
    tracker = Tracker(ablation_config("full"), None, "basketball")
    fills = {}
    ids = []
    for f, pos in enumerate(frames):
        det, ps = _detections(f, pos, ident, rng)
        tr = tracker.step(det)
        fills.update(tr.gap_fills)
        ids += [t.track_id for t in tr.tracks if t.detection_index >= 0 and ps[t.detection_index] == 0]
    assert len(set(ids)) == 1
    rows = fills[ids[0]]
    assert list(rows[:, 0].astype(int)) == list(range(20, 30))
    assert rows[5, 1] == pytest.approx(-5.0 + 0.15 * 25, abs=0.2)


@pytest.mark.parametrize("ablation", ["3d", "full"])
def test_a_short_miss_is_filled_when_the_track_is_matched_again(ablation):
    ident = _identities(2, seed=3)
    frames = [{1: (6.0, -3.0)} | ({} if f in (12, 13) else {0: (-5.0 + 0.2 * f, 1.0)}) for f in range(25)]
    tracker = Tracker(ablation_config(ablation), None, "basketball")  # player 0 missed in frames 12 and 13
    rng = np.random.default_rng(0)
    fills, ids = {}, set()
    for f, pos in enumerate(frames):
        det, ps = _detections(f, pos, ident, rng)
        tr = tracker.step(det)
        if f > 1:  # frame 1 confirms both tracks, which report their tentative frame 0
            fills.update(tr.gap_fills)
        ids |= {t.track_id for t in tr.tracks if t.detection_index >= 0 and ps[t.detection_index] == 0}
    assert len(ids) == 1  # the ordinary association took him back: no regain needed
    rows = fills.pop(ids.pop())
    assert list(rows[:, 0].astype(int)) == [12, 13]
    assert rows[:, 1] == pytest.approx([-5.0 + 0.2 * 12, -5.0 + 0.2 * 13], abs=0.15)
    assert fills == {}  # nothing for the player seen in every frame


@pytest.mark.parametrize("ablation", ["3d", "full"])
def test_a_new_track_reports_its_tentative_frames_once_confirmed(ablation):
    ident = _identities(2, seed=4)
    frames = [{0: (-5.0 + 0.2 * f, 1.0)} | ({1: (6.0, -3.0)} if f == 4 else {}) for f in range(12)]  # 1: one frame
    cfg = ablation_config(ablation)
    assert cfg.birth_hits == 2
    tracker = Tracker(cfg, None, "basketball")
    rng = np.random.default_rng(0)
    fills = {}
    for f, pos in enumerate(frames):
        fills |= tracker.step(_detections(f, pos, ident, rng)[0]).gap_fills
    # player 0's first frame, before his track was confirmed; nothing for the one-frame ghost
    (tid, rows), = fills.items()
    assert list(rows[:, 0].astype(int)) == [0] and rows[0, 1] == pytest.approx(-5.0, abs=0.15)


@pytest.mark.parametrize("stay", [1, 6])
def test_a_young_track_next_to_a_tracked_player_waits_before_taking_a_lost_id(stay):
    ident = _identities(2, seed=5)
    frames = []
    for f in range(40 + stay):
        pos = {0: (-2.0 + 0.05 * f, 0.5)}
        if f < 10:
            pos[1] = (1.0, -1.0)  # player 1, then unseen inside the court from frame 10 on ...
        elif f >= 40:
            pos[1] = (-2.0 + 0.05 * f + 0.35, 0.5)  # ... until a box that looks like him shows up next to player 0
        frames.append(pos)
    for hits in (1, 2):
        cfg = dataclasses.replace(ablation_config("full"), duplicate_hits=hits)
        out, tracker = _run(cfg, frames, ident, seed=1)
        back = [m.get(1) for m in out[40:]]
        first = out[5][1]
        if hits == 1:  # no wait: the first frame of the box already takes player 1's id
            assert back[0] == first
        else:  # a split box lasts a frame: a one-frame box never takes it; one that stays gets it a frame later
            assert back[0] is None and all(e.frame_id >= 41 for e in tracker.events)
            assert (back[-1] == first) == (stay > 1)


@pytest.mark.parametrize("lost_s", [0.0, 1.5])
def test_a_player_hidden_beside_another_takes_his_id_back_on_his_first_own_box_with_duplicate_lost_s(lost_s):
    """Player 1 walks 0.4 m beside player 0, is hidden (one box for both) for 0.5 s, then shows for one frame
    where he was lost: with ``duplicate_lost_s`` that frame's young track takes his id back at once; without
    it the split-box wait keeps it off (it dies with its one hit)."""
    ident = _identities(2, seed=5)
    frames = []
    for f in range(28):
        pos = {0: (-2.0 + 0.05 * f, 0.5)}
        if f < 20 or f == 25:
            pos[1] = (-2.0 + 0.05 * f, 0.9)
        frames.append(pos)
    cfg = dataclasses.replace(ablation_config("full"), duplicate_lost_s=lost_s)
    out, tracker = _run(cfg, frames, ident, seed=1)
    first = out[5][1]
    assert out[19][1] == first and 1 not in out[22]
    if lost_s > 0:
        assert out[25].get(1) == first and any(e.frame_id == 25 and e.track_id == first for e in tracker.events)
    else:
        assert out[25].get(1) != first and not any(e.frame_id == 25 for e in tracker.events)


def test_bad_input_and_config():
    with pytest.raises(ConfigError, match="tracking.affinity"):
        Tracker(dataclasses.replace(TrackingConfig(), affinity="4d"), None, "basketball")
    tracker = Tracker(TrackingConfig(), None, "basketball")
    with pytest.raises(PipelineError, match="finite"):
        tracker.step(Detections(0, 0, np.full((1, 7), np.nan), np.ones(1)))
    tracker.step(Detections(1, 100, np.zeros((0, 7)), np.zeros(0)))
    with pytest.raises(PipelineError, match="not after"):
        tracker.step(Detections(2, 50, np.zeros((0, 7)), np.zeros(0)))


@pytest.mark.parametrize("hold", [0.5, 0.0])
def test_crowded_detections_add_nothing_to_the_memory_bank(hold):
    """Two players 0.3 m apart (their crops show both) and one alone: with ``bank_hold_m`` the pair's banks
    keep only their birth frame's 3 view features while the lone player's fills; without it all fill."""
    ident = _identities(3)
    frames = [{0: (0.0 + 0.1 * f, 0.0), 1: (0.0 + 0.1 * f, 0.3), 2: (5.0, 2.0)} for f in range(6)]
    cfg = dataclasses.replace(TrackingConfig(), bank_hold_m=hold)
    out, tracker = _run(cfg, frames, ident)
    assert len(out[-1]) == 3
    counts = {p: next(t for t in tracker._tracks if t.track_id == tid).bank.count(5) for p, tid in out[-1].items()}
    assert counts[2] == 16  # bank_size: 6 frames x 3 views, the newest 16
    if hold > 0:
        assert counts[0] == 3 and counts[1] == 3
    else:
        assert counts[0] == 16 and counts[1] == 16


@pytest.mark.parametrize("weight", [0.0, 0.5, 1.0])
def test_the_reported_centre_moves_toward_the_matched_box_by_the_report_weight(weight):
    """A matched track reports filter state + weight * (matched box centre - filter state); a missed frame the
    filter state (the filter itself, and so the association, is the same for every weight)."""
    ident = _identities(2, seed=5)
    frames = [{1: (6.0, -3.0)} | ({} if f == 15 else {0: (-5.0 + 0.3 * f, 1.0)}) for f in range(20)]
    cfg = dataclasses.replace(TrackingConfig(), report_detection_weight=weight)
    tracker = Tracker(cfg, None, "basketball")
    rng = np.random.default_rng(1)
    moved = []
    for f, pos in enumerate(frames):
        det, ps = _detections(f, pos, ident, rng)
        tr = tracker.step(det)
        state = {t.track_id: t.x[:3].copy() for t in tracker._tracks}
        for out in tr.tracks:
            x = state[out.track_id]
            if out.detection_index < 0:  # player 0 missed in frame 15: the filter's prediction
                assert f == 15
                assert out.box[:3] == pytest.approx(x)
                continue
            want = x + weight * (np.asarray(det.boxes)[out.detection_index, :3] - x)
            assert out.box[:3] == pytest.approx(want, abs=1e-9)
            moved.append(float(np.abs(out.box[:3] - x).max()))
    assert (max(moved) == 0.0) == (weight == 0.0)


def test_a_report_weight_outside_0_1_is_refused():
    with pytest.raises(ConfigError, match="report_detection_weight"):
        TrackingConfig(report_detection_weight=1.5).validate()
