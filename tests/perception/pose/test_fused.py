"""The fast network's compiled inference path (`perception.pose.fused`) gives the torch path's results."""

import numpy as np
import pytest
import torch

from perception.pose import fused
from perception.pose.config import NetConfig
from perception.pose.model import PoseModel
from perception.pose.nets import max_over, soft_argmax

pytestmark = pytest.mark.skipif(not fused.HAVE_NUMBA, reason="numba is not installed")


def test_max_planes_are_the_max_projections_exactly():
    vol = torch.randn(2, 3, 8, 7, 6)
    xy, xz, yz = fused.max_planes(vol)
    assert torch.equal(xy, max_over(vol, 4)) and torch.equal(xz, max_over(vol, 3))
    assert torch.equal(yz, vol.amax(dim=2))


def test_plane_soft_argmax_matches_the_broadcast_sum_and_soft_argmax():
    g = torch.Generator().manual_seed(3)
    B, J, R = 3, 15, 16
    a, b, c = (torch.randn(B, J, R, R, generator=g) * 0.3 for _ in range(3))
    heat = torch.rand(B, J, R, R, R, generator=g)
    heat[0, 2] = 0.0  # a joint no view saw
    for h, gain in ((heat, 1.7), (None, 0.0)):
        logits = a[..., :, :, None] + b[..., :, None, :] + c[..., None, :, :]
        if h is not None:
            logits = logits + gain * h
        ref_j, ref_h = soft_argmax(logits, 2.0, 30.0)
        j, ent = fused.plane_soft_argmax(a, b, c, h, gain, 2.0, 30.0)
        np.testing.assert_allclose(j.numpy(), ref_j.numpy(), atol=2e-5)
        np.testing.assert_allclose(ent.numpy(), ref_h.numpy(), atol=2e-4)


@pytest.mark.parametrize("mode", ["both", "points", "heatmaps"])
def test_the_fused_forward_matches_the_networks_forward(mode):
    torch.manual_seed(2)
    model = PoseModel(NetConfig(variant="fast", mode=mode, resolution=8, channels=(8, 8, 8, 8)))
    for p in model.net.parameters():  # non-zero last layers: the planes matter
        torch.nn.init.normal_(p, std=0.1)
    model.net.eval()
    occ = (torch.rand(3, 1, 8, 8, 8) > 0.8).float()
    heat = torch.rand(3, 15, 8, 8, 8) ** 4
    centres = torch.randn(3, 3)
    with torch.inference_mode():
        ref_j, ref_h = model.forward(occ, heat, centres)
        j, ent = model.forward_fused(occ, heat, centres)
    np.testing.assert_allclose(j.numpy(), ref_j.numpy(), atol=2e-5)
    np.testing.assert_allclose(ent.numpy(), ref_h.numpy(), atol=5e-4)


def test_folded_batch_norms_give_the_planes_maps_and_follow_new_weights():
    from perception.pose.nets import fold_batch_norms

    torch.manual_seed(3)
    model = PoseModel(NetConfig(variant="fast", mode="both", resolution=8, channels=(8, 8, 8, 8)))
    for m in model.net.modules():  # batch norms with statistics of their own: the fold has work to do
        if isinstance(m, torch.nn.BatchNorm2d):
            m.running_mean.uniform_(-0.5, 0.5)
            m.running_var.uniform_(0.5, 2.0)
            torch.nn.init.normal_(m.weight, 1.0, 0.2)
            torch.nn.init.normal_(m.bias, 0.0, 0.2)
    model.net.eval()
    occ = (torch.rand(3, 1, 8, 8, 8) > 0.8).float()
    heat = torch.rand(3, 15, 8, 8, 8) ** 4
    folded = [fold_batch_norms(p) for p in model.net.planes]
    assert not any(isinstance(m, torch.nn.BatchNorm2d) for f in folded for m in f.modules())
    assert any(isinstance(m, torch.nn.BatchNorm2d) for m in model.net.planes[0].modules())  # the original kept
    with torch.inference_mode():
        ref = model.net.plane_maps(occ, heat)
        got = model.net.plane_maps(occ, heat, nets=folded)
        for r, g in zip(ref, got, strict=True):
            np.testing.assert_allclose(g.numpy(), r.numpy(), atol=1e-5)
        first = model._folded_planes()
        assert model._folded_planes() is first  # made once
    with torch.no_grad():
        model.net.planes[0].e0[0].weight.mul_(2.0)  # a training step changed a weight: folded again
    with torch.inference_mode():
        assert model._folded_planes() is not first
        ref = model.net.plane_maps(occ, heat)
        got = model.net.plane_maps(occ, heat, nets=model._folded_planes())
    np.testing.assert_allclose(got[0].numpy(), ref[0].numpy(), atol=1e-5)


def test_max_planes_of_inner_columns_are_the_whole_volumes_exactly():
    from perception.pose.backprojection import inner_columns

    g = torch.Generator().manual_seed(5)
    R = 12
    for columns in (0, 8, 9, 12, 20):
        n = inner_columns(R, columns)
        lo = (R - n) // 2
        vol = torch.zeros(3, 15, R, R, R)
        vol[:, :, lo:lo + n, lo:lo + n] = torch.rand(3, 15, n, n, R, generator=g) ** 3  # heatmaps: >= 0 inside
        vol[1, 4] = 0.0  # a joint no view saw
        got = fused.max_planes(vol, columns)
        want = (max_over(vol, 4), max_over(vol, 3), vol.amax(dim=2))
        assert all(torch.equal(a, b) for a, b in zip(got, want, strict=True)), columns
