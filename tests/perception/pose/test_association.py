import numpy as np

from perception.pose.association import associate_pose2d, keypoint_boxes, projected_boxes


def _boxes(skeletons):
    out = []
    for jt in skeletons:
        lo, hi = jt.min(0) - 0.15, jt.max(0) + 0.15
        lo[2] = 0.0
        c, s = 0.5 * (lo + hi), hi - lo
        out.append([c[0], c[1], c[2], s[0], s[1], s[2], 0.0])
    return np.array(out)


def test_2d_poses_go_to_the_track_whose_projected_box_they_fill(rig, skeletons, project_all):
    exact = project_all(rig, skeletons)  # (P, V, 15, 3)
    perm = np.array([2, 0, 1])
    pose2d = {cam.camera_id: exact[perm, v] for v, cam in enumerate(rig.cameras)}  # detector order differs
    got = associate_pose2d(_boxes(skeletons), rig.cameras, pose2d, min_affinity=0.3)
    np.testing.assert_allclose(got, exact, atol=1e-4)


def test_a_view_without_detections_gives_zeros(rig, skeletons, project_all):
    exact = project_all(rig, skeletons)
    pose2d = {rig.cameras[0].camera_id: exact[:, 0]}
    got = associate_pose2d(_boxes(skeletons), rig.cameras, pose2d)
    assert np.abs(got[:, 1:]).sum() == 0 and np.abs(got[:, 0] - exact[:, 0]).max() < 1e-4


def test_box_helpers(rig):
    rect, ok = projected_boxes(rig.cameras[0], np.array([[0.0, 0.0, 0.9, 0.6, 0.6, 1.8, 0.0]]))
    assert ok[0] and rect[0, 2] > rect[0, 0] and rect[0, 3] > rect[0, 1]
    kb, kok = keypoint_boxes(np.zeros((1, 15, 3)))
    assert not kok[0]
