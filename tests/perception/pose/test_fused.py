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
