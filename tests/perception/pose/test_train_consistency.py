"""``train pose --consistency``: the samples' 2D go through the pose stage's consistency check once."""

from __future__ import annotations

import numpy as np
import pytest

from perception.pose.config import PoseConfig
from perception.pose.samples import SampleSet
from perception.skeleton import JOINT_NAMES
from perception.tools.pose.train import _checked

WRIST = JOINT_NAMES.index("l_wrist")


def _samples(rig, skeletons, project_all) -> SampleSet:
    n = len(skeletons)
    pose2d = project_all(rig, skeletons).astype(np.float32)
    h = np.ptp(pose2d[1, 2, :, 1])
    pose2d[1, 2, WRIST, :2] += [0.4 * h, -0.3 * h]  # one confident wrist half a body away in view 2
    centres = skeletons.mean(axis=1)
    boxes = np.concatenate([centres[:, :2], np.full((n, 1), 0.9), np.tile([0.6, 0.5, 1.8, 0.0], (n, 1))], axis=1)
    return SampleSet(rig, np.zeros((n, 4, 3), np.float32), np.zeros(n, np.int64), centres, pose2d, skeletons,
                     boxes, np.arange(n), np.zeros(n, np.int64))


def test_consistency_lowers_the_gross_error_and_only_it(rig, skeletons, project_all):
    s = _samples(rig, skeletons, project_all)
    out = _checked(s, True, PoseConfig())
    assert out.pose2d.dtype == np.float32 and out.pose2d.shape == s.pose2d.shape
    assert out.pose2d[1, 2, WRIST, 2] == pytest.approx(0.1 * s.pose2d[1, 2, WRIST, 2], rel=1e-5)
    keep = np.ones(s.pose2d.shape[:3], bool)
    keep[1, 2, WRIST] = False
    assert np.allclose(out.pose2d[..., 2][keep], s.pose2d[..., 2][keep])
    assert np.array_equal(out.joints, s.joints) and np.array_equal(out.boxes, s.boxes)


def test_off_leaves_the_samples_as_they_are(rig, skeletons, project_all):
    s = _samples(rig, skeletons, project_all)
    assert _checked(s, False, PoseConfig()) is s
