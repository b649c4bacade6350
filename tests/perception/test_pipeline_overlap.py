"""The overlapped loop (pose of frame k in a worker thread while frame k + 1 is detected and tracked,
``PipelineOptions.overlap``) gives the one-thread loop's outputs exactly, in order, with each frame's own stage
timings, skips a frame the pose stage refuses, and runs its pose thread at the caller's numba thread count;
the heatmaps the detection side back-projects for part of the players (``PoseEstimator.prepare_heat``) are
the ones the pose stage would make, however many players it takes."""

import dataclasses
import subprocess
import sys

import numpy as np
import pytest

from perception.pipeline import Pipeline, PipelineOptions
from perception.sim import SimConfig, Simulator


def _frames(n=6):
    sim = Simulator(SimConfig(rig="basketball-4", players=4, seconds=n / 10 + 0.05, seed=3, image_scale=0.25,
                              render_images=True, pose2d=True))
    return sim, [f for f, _gt in sim.frames()][:n]


def test_overlap_gives_the_one_thread_outputs_in_order_and_skips_a_refused_frame():
    import numba

    sim, frames = _frames()
    cam = next(iter(frames[3].pose2d))
    frames[3] = dataclasses.replace(frames[3], pose2d={**frames[3].pose2d, "no-such-camera": frames[3].pose2d[cam]})
    ref = list(Pipeline(sim.rig, sim.court, options=PipelineOptions(pose="fast")).run(frames))
    pipe = Pipeline(sim.rig, sim.court, options=PipelineOptions(pose="fast", overlap=True, overlap_switch_ms=0.5))
    seen_threads, seen_switch = [], []
    step = pipe.pose.step

    def recorded(*a, **k):
        seen_threads.append(numba.get_num_threads())
        seen_switch.append(sys.getswitchinterval())
        return step(*a, **k)

    pipe.pose.step = recorded
    before, switch = numba.get_num_threads(), sys.getswitchinterval()
    numba.set_num_threads(1)
    try:
        got = list(pipe.run(frames))
    finally:
        numba.set_num_threads(before)
    assert seen_threads == [1] * (len(frames) - 1)  # the caller's count (the refused frame stops in prepare)
    # the run's short switch interval (the pose thread gets the GIL back sooner), restored after it
    assert seen_switch == [pytest.approx(0.0005)] * len(seen_threads)
    assert sys.getswitchinterval() == switch
    assert [o.frame_id for o in got] == [o.frame_id for o in ref] == [f.frame_id for i, f in enumerate(frames) if i != 3]
    assert pipe.errors == {"PipelineError": 1}
    for a, b in zip(got, ref, strict=True):
        assert [t.track_id for t in a.tracks.tracks] == [t.track_id for t in b.tracks.tracks]
        assert sorted(a.poses.poses) == sorted(b.poses.poses) and a.poses.poses
        for tid, pose in a.poses.poses.items():  # the compiled back-projection is reproducible to ~1 float32 ulp
            np.testing.assert_allclose(pose.joints, b.poses.poses[tid].joints, rtol=0, atol=1e-5)
            np.testing.assert_allclose(pose.confidence, b.poses.poses[tid].confidence, rtol=0, atol=1e-5)
            assert pose.state == b.poses.poses[tid].state
        side = ("pose_prep", "pose_heat")  # the detection side's share of the pose inputs
        assert [k for k in a.timings_ms if k not in side] == list(b.timings_ms)  # stage order, then the total
        assert a.timings_ms["total"] == sum(v for k, v in a.timings_ms.items() if k != "total")


def test_threads_set_torch_and_the_compiled_kernels_once():
    code = ("import os; from perception.device import set_threads; set_threads(1); import numba, torch; "
            "print(numba.config.NUMBA_NUM_THREADS, numba.get_num_threads(), torch.get_num_threads())")
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, check=True)
    assert res.stdout.split() == ["1", "1", "1"]
    code = ("import numba; from perception.device import set_threads; set_threads(1); "  # numba already loaded
            "print(numba.get_num_threads())")
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, check=True)
    assert res.stdout.split() == ["1"]


def _prepared():
    """The fast pose stage and its detection-side inputs of the fourth simulated frame."""
    sim, frames = _frames(4)
    pipe = Pipeline(sim.rig, sim.court, options=PipelineOptions(pose="fast", stats=False))
    est = pipe.pose
    out, frame = pipe._front(frames[3])
    return est, est.prepare(frame, out.tracks, out.detections, cloud=pipe.detector.last_cloud)


def test_heatmaps_made_in_part_on_the_detection_side_give_the_same_poses():
    est, prep = _prepared()
    n = len(prep.active)
    assert n >= 3
    ref = est.estimate_routed(prep.points, prep.centres, prep.pose2d, prep.boxes)
    for k in (1, n - 1, n, n + 5):
        part = est.prepare_heat(prep, k)
        assert part.heat is not None and part.heat.done == min(k, n) and len(part.heat.volume) == n
        got = est.estimate_routed(prep.points, prep.centres, prep.pose2d, prep.boxes, part.heat)
        _same(got, ref)
    est.config = dataclasses.replace(est.config, batch_size=2)  # a part that ends inside a later batch
    ref2 = est.estimate_routed(prep.points, prep.centres, prep.pose2d, prep.boxes)
    got2 = est.estimate_routed(prep.points, prep.centres, prep.pose2d, prep.boxes, est.prepare_heat(prep, 3).heat)
    _same(got2, ref2)
    assert est.prepare_heat(prep, 0) is prep


def test_the_detection_side_checks_its_players_2d_once(monkeypatch):
    import perception.pose.estimator as estimator

    est, prep = _prepared()
    n = len(prep.active)
    ref = est.estimate_routed(prep.points, prep.centres, prep.pose2d, prep.boxes)
    checked_players = []
    real = estimator.make_consistent

    def counted(pose2d, *a, **k):
        checked_players.append(len(pose2d))
        return real(pose2d, *a, **k)

    monkeypatch.setattr(estimator, "make_consistent", counted)
    for k in (1, n - 1, n):
        checked_players.clear()
        part = est.prepare_heat(prep, k)
        assert len(part.checked) == k and part.routes is not None
        states = part.routes[1].copy()
        got = est.estimate_routed(prep.points, prep.centres, prep.pose2d, prep.boxes, part.heat, part.routes,
                                  part.checked)
        _same(got, ref)
        assert sum(checked_players) == n  # each main-route player once, on one side or the other
        np.testing.assert_array_equal(part.routes[1], states)  # the carried states are not written to


def _same(got, ref):
    """Joints, confidences and states equal (the compiled back-projection's floats can move by ~1e-6 between
    two calls on the same inputs, so joints and confidences to 1e-5)."""
    for a, b in zip(got[:2], ref[:2], strict=True):
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-5)
    np.testing.assert_array_equal(got[2], ref[2])


def test_heat_share_moves_toward_equal_sides_and_stays_in_range():
    from perception.pipeline_balance import HeatShare

    share = HeatShare(start=0.25)
    p, n = 0.002, 20  # 2 ms a player
    for _ in range(200):
        k = share.players(n)
        front, back = 0.040 + k * p, 0.060 + (n - k) * p
        share.update(n, k, k * p, front, back)
    assert abs(share.players(n) - 15) <= 1  # 40 + 2 k = 60 + 2 (20 - k) ms at k = 15
    lopsided = HeatShare(start=0.5)
    for _ in range(200):
        k = lopsided.players(n)
        lopsided.update(n, k, k * p, 0.200 + k * p, 0.010 + (n - k) * p)  # the detection side is the longer
    assert lopsided.players(n) == 0 and lopsided.fraction == 0.0
    assert HeatShare().players(0) == 0
