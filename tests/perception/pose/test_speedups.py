"""The optimised input building and soft-argmax give the straightforward implementations' results."""

import dataclasses

import numpy as np
import torch
import torch.nn.functional as F

from perception.pose.backprojection import (
    CameraTensors,
    backproject_heatmaps,
    project_points,
    render_heatmaps,
)
from perception.pose.config import NetConfig
from perception.pose.nets import build_net, soft_argmax
from perception.skeleton import NUM_JOINTS


def _reference_backprojection(pose2d, centres, cams, cube_m, R, sigma_m, crop_px):
    """The first (unoptimised) back-projection: every voxel, every view, one grid_sample, masked mean."""
    pose2d = torch.as_tensor(pose2d, dtype=torch.float32)
    centres = torch.as_tensor(centres, dtype=torch.float32)
    B, V = pose2d.shape[:2]
    axis = torch.linspace(-cube_m / 2, cube_m / 2, R)
    grid = torch.stack(torch.meshgrid(axis, axis, axis, indexing="ij"), dim=-1).reshape(1, -1, 3)
    uv, depth = project_points(cams, grid + centres[:, None, :])
    inside = (depth > 1e-3) & (uv >= 0).all(-1) & (uv < cams.size[None, :, None, :]).all(-1)
    corners = torch.tensor([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)],
                           dtype=torch.float32) * (cube_m / 2)
    cuv, _ = project_points(cams, corners[None] + centres[:, None, :])
    lo, hi = cuv.min(dim=2).values, cuv.max(dim=2).values
    mid, half = 0.5 * (lo + hi), 0.5 * (hi - lo).max(dim=-1).values.clamp(min=1.0)
    window = torch.cat([mid - half[..., None], mid + half[..., None]], dim=-1)
    _, cdepth = project_points(cams, centres[:, None, :])
    sigma_px = sigma_m * cams.K[:, 0, 0][None, :] / cdepth[..., 0].clamp(min=0.1)
    t = torch.linspace(0.0, 1.0, crop_px)
    w4 = window.reshape(B * V, 4)
    xs = w4[:, 0:1] + t[None] * (w4[:, 2:3] - w4[:, 0:1])
    ys = w4[:, 1:2] + t[None] * (w4[:, 3:4] - w4[:, 1:2])
    p = pose2d.reshape(B * V, NUM_JOINTS, 3)
    s2 = (2.0 * sigma_px.reshape(-1) ** 2)[:, None, None]
    gx = torch.exp(-((xs[:, None, :] - p[:, :, 0:1]) ** 2) / s2)
    gy = torch.exp(-((ys[:, None, :] - p[:, :, 1:2]) ** 2) / s2)
    heat = gy[..., :, None] * gx[..., None, :] * p[:, :, 2, None, None]
    w = window.reshape(B, V, 1, 4)
    g = torch.stack([2 * (uv[..., 0] - w[..., 0]) / (w[..., 2] - w[..., 0]) - 1,
                     2 * (uv[..., 1] - w[..., 1]) / (w[..., 3] - w[..., 1]) - 1], dim=-1)
    sampled = F.grid_sample(heat, g.reshape(B * V, 1, -1, 2), mode="bilinear", padding_mode="zeros",
                            align_corners=True).reshape(B, V, NUM_JOINTS, -1)
    ins = inside.to(torch.float32)[:, :, None, :]
    vol = (sampled * ins).sum(dim=1) / ins.sum(dim=1).clamp(min=1.0)
    return vol.clamp(0.0, 1.0).reshape(B, NUM_JOINTS, R, R, R)


def _players(rig, rng, B=4):
    centres = np.column_stack([rng.uniform(-6, 6, B), rng.uniform(-3, 3, B), rng.uniform(0.8, 1.1, B)])
    pose2d = np.zeros((B, len(rig.cameras), NUM_JOINTS, 3), np.float32)
    for b in range(B):
        joints = centres[b] + rng.normal(0, 0.3, (NUM_JOINTS, 3))
        for v, cam in enumerate(rig.cameras):
            pose2d[b, v, :, :2] = cam.project(joints)
            pose2d[b, v, :, 2] = rng.uniform(0.2, 1.0, NUM_JOINTS)
    pose2d[1, 2] = 0.0  # a view that does not see player 1
    pose2d[2, :, 4, 2] = 0.0  # a joint nobody detected
    return centres, pose2d


def test_backprojection_matches_the_straightforward_version(rig):
    centres, pose2d = _players(rig, np.random.default_rng(3))
    cams = CameraTensors(rig.cameras)
    for R in (8, 24):
        ref = _reference_backprojection(pose2d, centres, cams, 2.0, R, 0.06, 48)
        for _ in range(2):  # the second call uses the cached rotated grid
            vol = backproject_heatmaps(pose2d, centres, cams, 2.0, R, 0.06, 48)
            np.testing.assert_allclose(vol.numpy(), ref.numpy(), atol=2e-5)
        assert float(ref.max()) > 0.2  # the comparison is not between two empty volumes


def test_projection_with_tangential_distortion_and_skew_matches_the_camera_model(rig):
    cam = dataclasses.replace(rig.cameras[0], dist=np.array([-0.1, 0.05, 0.002, -0.003, 0.01]),
                              K=rig.cameras[0].K + np.array([[0, 0.5, 0], [0, 0, 0], [0, 0, 0]]))
    cams = CameraTensors([cam, rig.cameras[1]])
    assert cams.tangential and cams.skew
    pts = np.random.default_rng(1).uniform([-10, -6, 0], [10, 6, 2.5], (200, 3))
    uv, _ = project_points(cams, torch.tensor(pts[None], dtype=torch.float32))
    np.testing.assert_allclose(uv[0, 0].numpy(), cam.project(pts), atol=2e-2)
    np.testing.assert_allclose(uv[0, 1].numpy(), rig.cameras[1].project(pts), atol=2e-2)


def test_heatmaps_have_no_denormal_values():
    pose2d = torch.tensor([[[10.0, 10.0, 0.9]] * NUM_JOINTS])
    heat = render_heatmaps(pose2d, torch.tensor([[0.0, 0.0, 47.0, 47.0]]), torch.tensor([2.0]), 48)
    nz = heat[heat > 0]
    assert float(nz.min()) >= 1e-30 and abs(float(heat.max()) - 0.9) < 0.05


def _reference_soft_argmax(logits, cube_m, beta):
    B, J, R = logits.shape[:3]
    logp = torch.log_softmax(logits.reshape(B, J, -1) * beta, dim=-1)
    p = logp.exp().reshape(B, J, R, R, R)
    axis = torch.linspace(-cube_m / 2, cube_m / 2, R, dtype=logits.dtype)
    xyz = torch.stack([(p.sum(dim=(3, 4)) * axis).sum(-1), (p.sum(dim=(2, 4)) * axis).sum(-1),
                       (p.sum(dim=(2, 3)) * axis).sum(-1)], dim=-1)
    return xyz, -(logp.exp() * logp).sum(-1)


def test_soft_argmax_matches_the_log_softmax_version_with_gradients():
    torch.manual_seed(0)
    base = torch.randn(3, 15, 8, 8, 8) * 0.05
    a = base.clone().requires_grad_(True)
    b = base.clone().requires_grad_(True)
    ja, ea = soft_argmax(a, 2.0, 100.0)
    jb, eb = _reference_soft_argmax(b, 2.0, 100.0)
    np.testing.assert_allclose(ja.detach().numpy(), jb.detach().numpy(), atol=1e-5)
    np.testing.assert_allclose(ea.detach().numpy(), eb.detach().numpy(), atol=1e-4)
    (ja.sum() + 0.1 * ea.sum()).backward()
    (jb.sum() + 0.1 * eb.sum()).backward()
    np.testing.assert_allclose(a.grad.numpy(), b.grad.numpy(), atol=1e-3)


def test_plane_net_projects_each_modality_like_the_concatenation():
    torch.manual_seed(1)
    net = build_net(NetConfig(variant="fast", resolution=8, channels=(8, 8, 8, 8))).eval()
    for p in net.parameters():  # non-zero last layers: the planes matter
        torch.nn.init.normal_(p, std=0.1)
    occ, heat = (torch.rand(2, 1, 8, 8, 8) > 0.8).float(), torch.rand(2, 15, 8, 8, 8)
    with torch.no_grad():
        out = net(occ, heat)
        x = torch.cat([occ, heat], 1)
        ref = (net.planes[0](x.amax(4))[..., None] + net.planes[1](x.amax(3))[..., None, :]
               + net.planes[2](x.amax(2))[..., None, :, :] + net.skip_gain * heat)
    np.testing.assert_allclose(out.numpy(), ref.numpy(), atol=1e-5)


def test_compiled_backprojection_matches_the_torch_path_with_and_without_view_selection(rig):
    from perception.pose import kernels

    if not kernels.HAVE_NUMBA:
        import pytest

        pytest.skip("numba is not installed")
    centres, pose2d = _players(rig, np.random.default_rng(5))
    cams = CameraTensors(rig.cameras)
    for max_views in (None, 2):
        ref = backproject_heatmaps(pose2d, centres, cams, 2.0, 24, 0.1, 48, max_views, compiled=False)
        vol = backproject_heatmaps(pose2d, centres, cams, 2.0, 24, 0.1, 48, max_views, compiled=True)
        np.testing.assert_allclose(vol.numpy(), ref.numpy(), atol=2e-5)
        assert float(ref.max()) > 0.2
    full = backproject_heatmaps(pose2d, centres, cams, 2.0, 24, 0.1, 48, None)
    assert not np.allclose(full.numpy(), ref.numpy())  # two of four views give another volume


def test_view_selection_keeps_the_views_with_most_evidence_per_metre(rig):
    from perception.pose.backprojection import select_views

    centres, pose2d = _players(rig, np.random.default_rng(2), B=3)
    cams = CameraTensors(rig.cameras)
    t = torch.as_tensor(pose2d)
    offset = torch.einsum("vij,bj->bvi", cams.R, torch.as_tensor(centres, dtype=torch.float32)) + cams.T[None]
    assert bool(select_views(t, offset, cams, None).all()) and bool(select_views(t, offset, cams, 4).all())
    keep = select_views(t, offset, cams, 2)
    assert keep.sum(1).tolist() == [2, 2, 2]
    score = (t[..., 2].sum(-1) * cams.K[:, 0, 0] / offset[..., 2]).numpy()
    for b in range(3):
        assert set(np.flatnonzero(keep[b].numpy())) == set(np.argsort(-score[b], kind="stable")[:2])
    assert not bool(keep[1, 2])  # the view that does not see player 1 goes first


def test_a_negative_max_views_is_refused_in_one_line(rig):
    import pytest

    from perception.errors import ConfigError
    from perception.pose.config import PoseConfig
    from perception.pose.estimator import PoseEstimator

    with pytest.raises(ConfigError, match="pose.max_views"):
        PoseEstimator(PoseConfig(max_views=-1), rig)


def test_a_bad_cube_columns_is_refused_in_one_line(rig):
    import pytest

    from perception.errors import ConfigError
    from perception.pose.config import PoseConfig
    from perception.pose.estimator import PoseEstimator

    for bad in (-1, 2.5, True):
        with pytest.raises(ConfigError, match="pose.cube_columns"):
            PoseEstimator(PoseConfig(cube_columns=bad), rig)
    PoseEstimator(PoseConfig(cube_columns=20), rig)  # accepted


def test_cube_columns_by_default_follow_the_court(rig):
    import dataclasses

    from perception.pose.config import FOOTBALL_CUBE_COLUMNS, PoseConfig
    from perception.pose.estimator import PoseEstimator

    assert rig.court != "football"
    assert PoseEstimator(PoseConfig(), rig).columns == 0  # the whole cube on a basketball court
    pitch = dataclasses.replace(rig, court="football")
    assert PoseEstimator(PoseConfig(), pitch).columns == FOOTBALL_CUBE_COLUMNS
    assert PoseEstimator(PoseConfig(cube_columns=0), pitch).columns == 0  # a value set is kept
    assert PoseEstimator(PoseConfig(cube_columns=16), rig).columns == 16
