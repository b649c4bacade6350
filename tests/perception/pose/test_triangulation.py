import numpy as np

from perception.pose.config import TriangulationConfig
from perception.pose.triangulation import dlt, triangulate_pose


def test_noiseless_projections_are_recovered_below_1mm(rig, skeletons, project_all):
    pose2d = project_all(rig, skeletons)
    for p in range(len(skeletons)):
        res = triangulate_pose(pose2d[p], rig.cameras)
        err = np.linalg.norm(res.joints - skeletons[p], axis=1)
        assert np.all(err < 1e-3), err.max()
        assert np.all(res.confidence > 0.5)


def test_ransac_rejects_a_wrong_view(rig, skeletons, project_all):
    pose2d = project_all(rig, skeletons[:1])[0]
    pose2d[2, :, :2] += 40.0  # one view is off by 40 px on every joint (a mismatched person)
    res = triangulate_pose(pose2d, rig.cameras, TriangulationConfig(inlier_px=0.05))
    err = np.linalg.norm(res.joints - skeletons[0], axis=1)
    assert np.all(err < 1e-3), err.max()
    assert not res.inliers[:, 2].any() and res.inliers[:, [0, 1, 3]].all()


def test_joints_seen_by_fewer_than_two_views_are_unknown(rig, skeletons, project_all):
    pose2d = project_all(rig, skeletons[:1])[0]
    pose2d[1:, 5, 2] = 0.0  # the left wrist only in view 0
    res = triangulate_pose(pose2d, rig.cameras)
    assert np.isnan(res.joints[5]).all() and res.confidence[5] == 0.0
    assert np.isfinite(res.joints[np.arange(15) != 5]).all()


def test_dlt_weights_drop_views():
    P = np.stack([np.c_[np.eye(3), [0.0, 0.0, 5.0]], np.c_[np.eye(3), [1.0, 0.0, 5.0]]])
    X = np.array([0.3, -0.2, 1.0])
    xy = np.stack([(X + P[v, :, 3])[:2] / (X + P[v, :, 3])[2] for v in range(2)])
    got = dlt(xy[None], np.ones((1, 2)), P[None])
    np.testing.assert_allclose(got[0], X, atol=1e-9)
