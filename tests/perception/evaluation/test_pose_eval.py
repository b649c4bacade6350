import numpy as np
from scipy.spatial.transform import Rotation

from perception.evaluation.pose import mpjpe, pa_mpjpe, pcp, pose_metrics, similarity_procrustes


def _skeleton(rng):
    return rng.normal(0, 0.3, (15, 3)) + np.array([1.0, 2.0, 1.0])


def test_mpjpe_of_a_constant_offset():
    gt = np.zeros((2, 15, 3))
    pred = gt + np.array([0.03, 0.04, 0.0])
    np.testing.assert_allclose(mpjpe(pred, gt), 0.05)


def test_pa_mpjpe_removes_rotation_translation_and_scale():
    rng = np.random.default_rng(0)
    gt = np.stack([_skeleton(rng) for _ in range(3)])
    R = Rotation.from_euler("xyz", [0.3, -0.2, 1.0]).as_matrix()
    pred = 1.3 * gt @ R.T + np.array([0.5, -1.0, 0.2])
    assert mpjpe(pred, gt).min() > 0.1
    np.testing.assert_allclose(pa_mpjpe(pred, gt), 0.0, atol=1e-9)
    np.testing.assert_allclose(similarity_procrustes(pred[0], gt[0]), gt[0], atol=1e-9)


def test_pa_mpjpe_keeps_shape_errors_and_never_uses_a_reflection():
    rng = np.random.default_rng(1)
    gt = _skeleton(rng)[None]
    mirrored = gt.copy()
    mirrored[..., 0] = 2 * gt[..., 0].mean() - gt[..., 0]  # a mirror image is not a similarity transform
    assert pa_mpjpe(mirrored, gt)[0] > 0.05


def test_pcp_counts_bones_within_half_their_length():
    rng = np.random.default_rng(2)
    gt = np.stack([_skeleton(rng) for _ in range(4)])
    assert pcp(gt, gt) == 1.0
    far = gt + 10.0
    assert pcp(far, gt) == 0.0
    m = pose_metrics(gt + 0.001, gt)
    assert abs(m["mpjpe_mm"] - np.sqrt(3)) < 1e-6 and m["samples"] == 4 and m["pcp"] == 1.0


def test_plausibility_metrics_count_confident_skeletons_off_the_true_bones():
    from perception.evaluation.pose import plausibility_metrics
    from perception.pose.config import PoseConfig
    from perception.pose.estimator import PoseEstimator
    from perception.sim.body_motion import bone_lengths, retarget
    from perception.sim.pose_generator import pose_directions, sample_angles
    from perception.types import Rig

    rng = np.random.default_rng(0)
    L = bone_lengths(1.9)
    gt = np.stack([retarget(pose_directions(sample_angles("defense", rng)), 0.0, L, np.zeros(2), 0.0)
                   for _ in range(4)])
    boxes = np.array([[0.0, 0.0, 0.95, 0.8, 0.8, 1.9, 0.0]] * 4)
    pred = gt.copy()
    pred[1, 1] = pred[1, 0] + np.array([0.0, 0.0, 0.6])  # a stretched head: flagged, confidence lowered
    pred[2, 7] = pred[2, 6] + 0.3 * (pred[2, 7] - pred[2, 6])  # a thigh 70 % short
    conf = np.full((4, 15), 0.9)
    est = PoseEstimator(PoseConfig(), Rig("r", "basketball", (), ()), None)
    m = plausibility_metrics(est, pred, pred, conf, gt, boxes)
    assert m["off_profile"] == 2 and m["confident_off_profile"] == 0 and m["implausible_rate"] == 0.5
