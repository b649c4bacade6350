"""2D poses of a camera the rig lacks: one line naming the camera and the rig, and the next frame goes on."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from perception.errors import PipelineError
from perception.pose import make_pose_estimator
from perception.pose.config import PoseConfig
from perception.types import PoseState
from tests.perception.pose.test_estimator import _scene


def test_2d_of_a_camera_the_rig_lacks_is_one_line_and_the_next_frame_is_estimated(rig, skeletons, project_all):
    frame, tracks = _scene(rig, skeletons, project_all)
    first = rig.cameras[0].camera_id
    bad = dataclasses.replace(frame, pose2d={**frame.pose2d, "cam9": frame.pose2d[first]},
                              pose2d_ids={**frame.pose2d_ids, "cam9": np.full(3, -1)})
    est = make_pose_estimator(PoseConfig(estimator="triangulation"), rig)
    with pytest.raises(PipelineError, match=f"cam9 that rig '{rig.name}' does not have") as exc:
        est.step(bad, tracks)
    assert "\n" not in str(exc.value)
    poses = est.step(frame, tracks)  # the stage is not broken by the bad frame
    assert all(poses.poses[t].state == PoseState.ESTIMATED for t in (10, 11, 12))
