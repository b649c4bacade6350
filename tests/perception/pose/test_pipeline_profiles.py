"""The pipeline measures each track's body profile from its poses and hands it out once a second."""

import numpy as np

from perception.geometry.courts import get_court
from perception.pipeline import Pipeline, PipelineOptions
from perception.sim.rig import preset_rig
from perception.types import Pose, Poses


def test_profiles_once_a_second_and_forgotten_when_unseen(skeletons):
    rig = preset_rig("basketball-4")
    pipe = Pipeline(rig, get_court("basketball"), options=PipelineOptions(pose="triangulation", profile_forget_s=5))
    out = []
    for k in range(25):  # 10 Hz: estimates come at t = 0, 1 and 2 s; the first has too few samples
        t = 1_000_000 + k * 100_000
        poses = Poses(k, t, {tid: Pose(tid, skeletons[i], np.full(15, 0.9)) for i, tid in enumerate((4, 9))})
        out.append(pipe.profiles.step(poses, t))
    filled = [k for k, p in enumerate(out) if p]
    assert filled == [10, 20]
    est = out[20][9]
    sk = skeletons[1]
    assert abs(est.height_m - (sk[:, 2].max() - sk[:, 2].min() + 0.25)) < 0.01 and est.frames == 21
    assert sorted(out[20]) == [4, 9]
    # track 4 unseen for more than profile_forget_s: gone at the next refresh
    for k in range(25, 90):
        t = 1_000_000 + k * 100_000
        p = pipe.profiles.step(Poses(k, t, {9: Pose(9, skeletons[1], np.full(15, 0.9))}), t)
        if p:
            last = p
    assert sorted(last) == [9]
