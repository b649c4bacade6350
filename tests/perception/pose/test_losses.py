import numpy as np
import torch

from perception.pose.backprojection import CameraTensors
from perception.pose.losses import forward_direction, l1_loss, prior_loss, reprojection_loss
from perception.skeleton import J


def test_prior_is_zero_on_ground_truth_skeletons(skeletons):
    loss = prior_loss(torch.tensor(skeletons, dtype=torch.float32), per_sample=True)
    assert float(loss.max()) < 0.01  # mm: float rounding only


def test_prior_is_positive_on_broken_skeletons(skeletons):
    gt = torch.tensor(skeletons[:1], dtype=torch.float64)
    f = forward_direction(gt)[0]
    long_arm = gt.clone()
    long_arm[0, J["l_wrist"]] += torch.tensor([0.0, 0.0, -0.9])  # forearm ~1.1 m: too long, asymmetric
    backward_nose = gt.clone()
    backward_nose[0, J["nose"]] = gt[0, J["neck"]] - 0.15 * f
    backward_knee = gt.clone()
    backward_knee[0, J["r_knee"]] -= 0.25 * f
    collapsed = gt.clone()
    collapsed[0, J["l_elbow"]] = gt[0, J["l_shoulder"]]  # zero-length bone
    for broken in (long_arm, backward_nose, backward_knee, collapsed):
        assert float(prior_loss(broken)) > 10.0  # mm


def test_reprojection_loss_is_zero_for_exact_labels_and_grows_with_error(rig, skeletons, project_all):
    cams = CameraTensors(rig.cameras)
    pose2d = torch.tensor(project_all(rig, skeletons))
    gt = torch.tensor(skeletons, dtype=torch.float32)
    assert float(reprojection_loss(gt, pose2d, cams)) < 0.1
    assert float(reprojection_loss(gt + 0.05, pose2d, cams)) > 2.0  # ~5 px at 1200 px focal, 15-20 m


def test_l1_loss_is_in_mm_and_weighted():
    a = torch.zeros(2, 15, 3)
    b = torch.zeros(2, 15, 3)
    b[1] += 0.01
    assert abs(float(l1_loss(a, b)) - 5.0) < 1e-4
    assert abs(float(l1_loss(a, b, torch.tensor([0.0, 1.0]))) - 10.0) < 1e-4
    np.testing.assert_allclose(float(l1_loss(a, b, torch.tensor([1.0, 0.0]))), 0.0)


def test_robust_l2d_ignores_a_gross_outlier(rig, skeletons, project_all):
    cams = CameraTensors(rig.cameras)
    gt = torch.tensor(skeletons, dtype=torch.float32)
    pose2d = torch.tensor(project_all(rig, skeletons))
    bad = pose2d.clone()
    bad[:, 0, J["l_wrist"], :2] += 60.0  # one gross 2D error per player (60 px at 0.25 scale)
    plain = float(reprojection_loss(gt, bad, cams))
    assert plain > 1.0
    # truncated: the outlier joint gets weight 0 against the (here exact) reference
    assert float(reprojection_loss(gt, bad, cams, "truncated", 0.1, reference=gt)) < 0.1
    # huber: below the plain form, above zero
    hub = float(reprojection_loss(gt, bad, cams, "huber", 0.1))
    assert 0.0 < hub < plain
    # a whole view far off is dropped by view_delta
    off = pose2d.clone()
    off[:, 1, :, :2] += 80.0
    assert float(reprojection_loss(gt, off, cams, view_delta=0.2, reference=gt)) < 0.1
    assert float(reprojection_loss(gt, off, cams)) > 10.0
    # gradients flow through the robust forms
    x = (gt + 0.02).requires_grad_(True)
    reprojection_loss(x, bad, cams, "truncated", 0.1).backward()
    assert torch.isfinite(x.grad).all() and float(x.grad.abs().sum()) > 0
