import numpy as np
import pytest
import torch

from perception.pose.config import NetConfig
from perception.pose.nets import build_net, count_parameters, max_over, soft_argmax


def test_soft_argmax_of_one_hot_gives_that_voxel_centre():
    R, L = 8, 2.0
    logits = torch.zeros(2, 15, R, R, R)
    idx = [(1, 2, 3), (7, 0, 5)]
    for b, (i, j, k) in enumerate(idx):
        logits[b, :, i, j, k] = 1.0
    joints, ent = soft_argmax(logits, L, beta=100.0)
    axis = np.linspace(-L / 2, L / 2, R)
    for b, (i, j, k) in enumerate(idx):
        np.testing.assert_allclose(joints[b, 0].numpy(), [axis[i], axis[j], axis[k]], atol=1e-5)
    assert float(ent.max()) < 1e-3  # a one-hot distribution has no uncertainty


def test_soft_argmax_of_flat_heatmap_is_the_centre_with_maximal_entropy():
    joints, ent = soft_argmax(torch.zeros(1, 15, 8, 8, 8), 2.0)
    np.testing.assert_allclose(joints.numpy(), 0.0, atol=1e-6)
    np.testing.assert_allclose(ent.numpy(), np.log(8**3), rtol=1e-5)


@pytest.mark.parametrize("variant,mode,stride", [("full", "both", 2), ("full", "points", 1), ("full", "heatmaps", 2),
                                                 ("fast", "both", 2), ("fast", "points", 2)])
def test_networks_give_15_heatmaps_and_learn(variant, mode, stride):
    torch.manual_seed(0)
    cfg = NetConfig(variant=variant, mode=mode, resolution=8, channels=(4, 4, 8, 8), fusion_channels=4,
                    stem_stride=stride)
    net = build_net(cfg)
    assert count_parameters(net) > 0
    occ, heat = torch.rand(2, 1, 8, 8, 8), torch.rand(2, 15, 8, 8, 8)
    out = net(occ, heat)
    assert out.shape == (2, 15, 8, 8, 8)
    joints, _ = soft_argmax(out, 2.0)
    joints.abs().sum().backward()
    grads = [p.grad for p in net.parameters() if p.grad is not None]
    assert grads and any(float(g.abs().sum()) > 0 for g in grads)


def test_bad_net_config_names_the_field():
    from perception.errors import ConfigError

    with pytest.raises(ConfigError, match="resolution"):
        NetConfig(resolution=12).validate()
    with pytest.raises(ConfigError, match="mode"):
        NetConfig(mode="lidar").validate()


@pytest.mark.parametrize("shape", [(2, 3, 24, 24, 24), (1, 2, 7, 5, 9), (1, 1, 1, 3, 1)])
def test_max_over_is_amax_exactly(shape):
    x = torch.randn(shape)
    for dim in (2, 3, 4):
        assert torch.equal(max_over(x, dim), x.amax(dim=dim))
