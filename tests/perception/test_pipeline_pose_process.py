"""The two-process loop (pose in a child process, ``PipelineOptions.pose_process``) gives the in-process
loop's outputs, in order, and skips a frame the pose stage refuses without stopping."""

import dataclasses

import numpy as np

from perception.pipeline import Pipeline, PipelineOptions
from perception.sim import SimConfig, Simulator


def _frames(n=6):
    sim = Simulator(SimConfig(rig="basketball-4", players=4, seconds=n / 10 + 0.05, seed=3, image_scale=0.25,
                              render_images=True, pose2d=True))
    frames = [f for f, _gt in sim.frames()][:n]
    return sim, frames


def test_pose_process_gives_the_in_process_outputs_in_order_and_skips_a_refused_frame():
    sim, frames = _frames()
    cam = next(iter(frames[3].pose2d))
    frames[3] = dataclasses.replace(frames[3], pose2d={**frames[3].pose2d, "no-such-camera": frames[3].pose2d[cam]})
    ref = list(Pipeline(sim.rig, sim.court, options=PipelineOptions(pose="fast")).run(frames))
    pipe = Pipeline(sim.rig, sim.court, options=PipelineOptions(pose="fast", pose_process=True))
    got = list(pipe.run(frames))
    assert [o.frame_id for o in got] == [o.frame_id for o in ref] == [f.frame_id for i, f in enumerate(frames) if i != 3]
    assert pipe.errors == {"PipelineError": 1} and pipe.pose_worker is None  # the child is gone after the run
    for a, b in zip(got, ref, strict=True):
        assert [t.track_id for t in a.tracks.tracks] == [t.track_id for t in b.tracks.tracks]
        assert sorted(a.poses.poses) == sorted(b.poses.poses) and a.poses.poses
        for tid, pose in a.poses.poses.items():
            np.testing.assert_allclose(pose.joints, b.poses.poses[tid].joints, atol=1e-6)
            assert pose.state == b.poses.poses[tid].state
        assert "pose" in a.timings_ms and a.timings_ms["total"] > 0
