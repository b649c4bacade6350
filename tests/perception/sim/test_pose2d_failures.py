"""The failure modes of the simulated 2D detector ("failures" noise model)."""

from __future__ import annotations

import dataclasses

import numpy as np

from perception.sim.pose2d import NOISE_MODELS, SimulatedPose2DDetector
from perception.sim.rig import preset_rig


def _people(cam, dx=0.25):
    """Two standing people one behind the other as seen from ``cam``, and one near the image edge."""
    base = np.zeros((15, 3))
    base[:, 2] = np.linspace(1.7, 0.1, 15)
    base[3:6, 1], base[9:12, 1] = 0.2, -0.2
    near, far = cam.center + 0.35 * (np.array([0.0, 0.0, 0.0]) - cam.center), np.zeros(3)
    a = base + np.array([near[0], near[1], 0.0])
    b = base + np.array([far[0] + dx, far[1], 0.0])
    return np.stack([a, b])


def _detect(model, cam, joints, seed=0):
    det = SimulatedPose2DDetector(model, seed)
    return det.detect(cam, np.array([1, 2]), joints, np.ones(len(joints)), frame_index=0, view_index=0)


def test_the_occluders_pose_is_taken():
    cam = preset_rig("basketball-4").cameras[0]
    joints = _people(cam)
    model = dataclasses.replace(NOISE_MODELS["none"], take_occluder=100.0)
    poses, ids = _detect(model, cam, joints)
    assert ids.tolist() == [1, 2]
    near, own = cam.project(joints[0]), cam.project(joints[1])
    assert np.abs(poses[1, :, :2] - near).mean() < 0.3 * np.abs(poses[1, :, :2] - own).mean()  # the near pose



def test_two_people_are_merged_into_one_detection():
    cam = preset_rig("basketball-4").cameras[0]
    joints = _people(cam)
    model = dataclasses.replace(NOISE_MODELS["none"], merge=100.0)
    poses, ids = _detect(model, cam, joints)
    assert ids.tolist() == [2]  # the nearer one's own detection is gone
    np.testing.assert_allclose(poses[0, 5, :2], cam.project(joints[0])[5], atol=1e-3)  # its wrist
    np.testing.assert_allclose(poses[0, 8, :2], cam.project(joints[1])[8], atol=1e-3)  # the far one's ankle


def test_limbs_drop_whole():
    cam = preset_rig("basketball-4").cameras[0]
    model = dataclasses.replace(NOISE_MODELS["none"], limb_drop=1.0)
    poses, _ = _detect(model, cam, _people(cam, dx=3.0))
    for p in poses:
        gone = p[:, 2] == 0
        assert gone.sum() == 3 and any(gone[list(limb)].all() for limb in ((3, 4, 5), (9, 10, 11), (6, 7, 8), (12, 13, 14)))


def test_a_crop_cut_at_the_edge_puts_joints_on_the_border():
    cam = preset_rig("basketball-4").cameras[0]
    joints = _people(cam, dx=3.0)[:1].copy()
    joints[0, 3:6, 1] += 0.4  # a left arm held out: a body that straddles the left image edge
    right = np.asarray(cam.R)[0]  # the camera's x axis in the court frame
    right[2] = 0.0
    for _ in range(400):  # slide the person left until the image's left edge cuts it
        u = cam.project(joints[0])[:, 0]
        if u.min() < -3 and u.max() > 3:
            break
        joints[0] -= 0.02 * right / np.linalg.norm(right)
    cut = dataclasses.replace(NOISE_MODELS["none"], edge_cut_px=0.3)
    poses, _ = SimulatedPose2DDetector(cut, 0).detect(cam, np.array([1]), joints, np.ones(1))
    plain, _ = SimulatedPose2DDetector(NOISE_MODELS["none"], 0).detect(cam, np.array([1]), joints, np.ones(1))
    outside = cam.project(joints[0])[:, 0] < 0
    assert outside.any() and (plain[0, outside, 2] == 0).all()  # without the model: cut joints are missing
    assert (poses[0, outside, 2] > 0).all() and (poses[0, outside, 0] == 0).all()  # with it: on the border


def test_the_shelf_model_is_unchanged_by_the_failure_fields():
    cam = preset_rig("basketball-4").cameras[0]
    joints = _people(cam)
    a, _ = _detect("shelf", cam, joints, seed=3)
    b, _ = _detect(dataclasses.replace(NOISE_MODELS["shelf"]), cam, joints, seed=3)
    np.testing.assert_array_equal(a, b)
