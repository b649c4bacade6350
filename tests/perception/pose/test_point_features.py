"""The fast net's depth point features: what each plane sees, the warm start from an occupancy net, the
compiled path and the checkpoint round trip."""

import dataclasses

import numpy as np
import pytest
import torch

from perception.errors import ConfigError
from perception.pose.config import NetConfig
from perception.pose.model import PoseModel
from perception.pose.nets import build_net, depth_planes, max_over, point_channels, with_point_features


def _cfg(**kw) -> NetConfig:
    base = dict(variant="fast", mode="points", resolution=8, channels=(4, 4, 8, 8), beta=30.0)
    base.update(kw)
    return NetConfig(**base)


def test_depth_planes_give_the_nearest_and_farthest_occupied_voxel_and_the_fraction():
    R = 8
    occ = torch.zeros(1, 1, R, R, R)
    occ[0, 0, 2, 3, 1] = occ[0, 0, 2, 3, 5] = 1.0  # one (x, y) column with z = 1 and z = 5 occupied
    sil = [max_over(occ, 4), max_over(occ, 3), max_over(occ, 2)]
    xy, xz, yz = depth_planes(occ, sil)
    assert xy.shape == (1, 4, R, R) and xz.shape == (1, 4, R, R) and yz.shape == (1, 4, R, R)
    s, near, far, frac = xy[0, :, 2, 3].tolist()
    assert s == 1.0
    assert near == pytest.approx((R - 1) / R)  # first index 1 -> (R - 1) / R (the flipped ramp)
    assert far == pytest.approx(6 / R)  # last index 5 -> (5 + 1) / R
    assert frac == pytest.approx(2 / R)
    assert float(xy[0, :, 0, 0].abs().sum()) == 0.0  # an empty ray gives zeros
    # along y the column (x=2, z=1) has one voxel at y=3: near and far name the same voxel
    _, near_y, far_y, _ = xz[0, :, 2, 1].tolist()
    assert far_y == pytest.approx(4 / R) and near_y == pytest.approx((R - 3) / R)


def test_depth_features_see_what_a_silhouette_does_not():
    """Two point sets with equal silhouettes on all three planes differ in their depth maps."""
    R = 8
    a, b = torch.zeros(1, 1, R, R, R), torch.zeros(1, 1, R, R, R)
    for x, y, z in [(0, 0, 0), (1, 1, 0), (0, 1, 1), (1, 0, 1)]:
        a[0, 0, 3 + x, 3 + y, 3 + z] = 1.0
        b[0, 0, 3 + x, 3 + y, 4 - z] = 1.0  # the same cells, each at the other depth
    sil_a = [max_over(a, 4), max_over(a, 3), max_over(a, 2)]
    sil_b = [max_over(b, 4), max_over(b, 3), max_over(b, 2)]
    assert all(torch.equal(p, q) for p, q in zip(sil_a, sil_b, strict=True))
    da, db = depth_planes(a, sil_a), depth_planes(b, sil_b)
    assert any(not torch.equal(p, q) for p, q in zip(da, db, strict=True))


def test_point_channels_and_config_checks():
    assert point_channels(_cfg()) == 1
    assert point_channels(_cfg(point_features="depth")) == 4
    assert point_channels(_cfg(mode="heatmaps", point_features="depth")) == 0
    with pytest.raises(ConfigError, match="point_features"):
        _cfg(point_features="intensity").validate()
    with pytest.raises(ConfigError, match="fast variant"):
        NetConfig(variant="full", mode="points", point_features="depth").validate()


@pytest.mark.parametrize("mode", ["points", "both"])
def test_warm_start_from_an_occupancy_net_computes_what_it_did_then_learns(mode):
    torch.manual_seed(0)
    old = build_net(_cfg(mode=mode))
    for p in old.parameters():  # the skip-initialised last layers are zero: make the nets do something
        p.data.normal_(0.0, 0.3)
    old.eval()
    new = with_point_features(old, dataclasses.replace(old.cfg, point_features="depth"))
    new.eval()
    occ = (torch.rand(3, 1, 8, 8, 8) > 0.8).float()
    heat = torch.rand(3, 15 if mode == "both" else 0, 8, 8, 8)
    with torch.no_grad():
        torch.testing.assert_close(new(occ, heat), old(occ, heat))
    new.train()
    new(occ, heat).abs().sum().backward()
    first = new.planes[0].e0[0].weight
    assert first.shape[1] == 4 + heat.shape[1]
    assert float(first.grad[:, 1:4].abs().sum()) > 0  # the new channels learn


def test_warm_start_refuses_a_net_of_another_width():
    old = build_net(_cfg())
    with pytest.raises(ValueError, match="with_point_features"):
        with_point_features(old, _cfg(channels=(4, 8, 8, 8), point_features="depth"))


def test_depth_model_fused_path_matches_torch_and_survives_a_checkpoint(tmp_path):
    from perception.pose import fused

    torch.manual_seed(1)
    model = PoseModel(_cfg(point_features="depth"))
    for p in model.net.parameters():
        p.data.normal_(0.0, 0.2)
    model.net.eval()
    occ = (torch.rand(2, 1, 8, 8, 8) > 0.8).float()
    heat = torch.zeros(2, 0, 8, 8, 8)
    c = torch.zeros(2, 3)
    with torch.inference_mode():
        ref, ref_h = model.forward(occ, heat, c)
        out = model.forward_fused(occ, heat, c)
    if fused.HAVE_NUMBA:
        np.testing.assert_allclose(out[0].numpy(), ref.numpy(), atol=1e-4)
        np.testing.assert_allclose(out[1].numpy(), ref_h.numpy(), atol=1e-3)
    model.save(tmp_path / "d.pt")
    back = PoseModel.load(tmp_path / "d.pt")
    assert back.cfg.point_features == "depth"
    with torch.inference_mode():
        torch.testing.assert_close(back.forward(occ, heat, c)[0], ref)


def test_train_init_with_point_features_converts_an_occupancy_checkpoint(tmp_path):
    import argparse

    from perception.tools.pose.train import _init_model

    torch.manual_seed(2)
    old = PoseModel(_cfg())
    old.save(tmp_path / "occ.pt")
    model = _init_model(argparse.Namespace(init=str(tmp_path / "occ.pt"), point_features="depth"))
    assert model.cfg.point_features == "depth" and model.net.training
    same = _init_model(argparse.Namespace(init=str(tmp_path / "occ.pt"), point_features=None))
    assert same.cfg.point_features == "occupancy"
    full = PoseModel(NetConfig(variant="full", mode="points", resolution=8, channels=(4, 4, 8, 8), fusion_channels=4))
    full.save(tmp_path / "full.pt")
    with pytest.raises(ConfigError, match="point_features"):
        _init_model(argparse.Namespace(init=str(tmp_path / "full.pt"), point_features="depth"))
