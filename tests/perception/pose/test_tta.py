"""Test-time augmentation of the pose network (``PoseModel.forward_tta``) and its labels for adaptation."""

import numpy as np
import pytest
import torch

from perception.pose.config import NetConfig
from perception.pose.model import PoseModel, _from_view, _to_view, tta_transforms
from perception.skeleton import FLIP_PAIRS, JOINT_NAMES

R = 8  # voxel centres linspace(-L/2, L/2, R): symmetric, so quarter turns and mirrors are exact


class _HeatIsLogits(torch.nn.Module):
    """A stand-in network whose 15 output heatmaps are its 15 input heatmap channels, scaled."""

    def forward(self, occ, heat):
        return 20.0 * heat


def _model() -> PoseModel:
    model = PoseModel(NetConfig(variant="fast", mode="heatmaps", resolution=R), net=_HeatIsLogits())
    return model


def _peaks(rng) -> tuple[torch.Tensor, np.ndarray]:
    """Heatmaps (1, 15, R, R, R) with one peak per joint at a random voxel, and those voxels' centres (m)."""
    heat = torch.zeros((1, 15, R, R, R))
    idx = rng.integers(0, R, (15, 3))
    for j, (a, b, c) in enumerate(idx):
        heat[0, j, a, b, c] = 1.0
    axis = np.linspace(-1.0, 1.0, R)  # the default 2 m cube
    return heat, axis[idx]


@pytest.mark.parametrize("tta", ["none", "flip", "d4"])
def test_every_copy_turned_back_finds_each_joint_at_its_own_peak(tta):
    heat, where = _peaks(np.random.default_rng(3))
    centre = torch.tensor([[1.0, -2.0, 1.0]])
    joints, ent = _model().forward_tta(torch.zeros((1, 0, R, R, R)), heat, centre, tta)
    # a wrong inverse turn, or a mirror whose left / right channels were not swapped back, moves a joint
    assert np.abs(joints[0].numpy() - (where + centre.numpy())).max() < 1e-3
    assert ent.shape == (1, 15)


def test_transforms_are_undone_exactly_and_d4_has_eight_distinct_copies():
    v = torch.arange(2 * 4 * 4 * 3, dtype=torch.float32).reshape(1, 2, 4, 4, 3)
    views = tta_transforms("d4")
    assert len(set(views)) == 8 and views[0] == (0, False)
    copies = {tuple(_to_view(v, k, m).flatten().tolist()) for k, m in views}
    assert len(copies) == 8
    for k, m in views:
        assert torch.equal(_from_view(_to_view(v, k, m), k, m), v)
    with pytest.raises(ValueError, match="tta"):
        tta_transforms("rot3")


def test_the_mirrored_copy_shows_a_left_wrist_at_plus_x_as_a_right_wrist_at_minus_x():
    lw, rw = JOINT_NAMES.index("l_wrist"), JOINT_NAMES.index("r_wrist")
    assert (lw, rw) in FLIP_PAIRS
    heat = torch.zeros((1, 15, R, R, R))
    heat[0, lw, R - 1, 2, 3] = 1.0
    seen = []

    class Spy(torch.nn.Module):
        def forward(self, occ, h):
            seen.append(h.clone())
            return 20.0 * h

    model = PoseModel(NetConfig(variant="fast", mode="heatmaps", resolution=R), net=Spy())
    joints, _ = model.forward_tta(torch.zeros((1, 0, R, R, R)), heat, torch.zeros((1, 3)), "flip")
    identity, mirrored = seen
    assert identity[0, lw, R - 1, 2, 3] == 1.0
    assert mirrored[0, rw, 0, 2, 3] == 1.0 and mirrored[0, lw].sum() == 0.0
    assert joints[0, lw, 0] > 0.99  # and back: the left wrist at +x


def test_the_estimator_rejects_an_unknown_tta(rig):
    from perception.errors import ConfigError
    from perception.pose.config import PoseConfig
    from perception.pose.estimator import PoseEstimator

    with pytest.raises(ConfigError, match="pose.tta"):
        PoseEstimator(PoseConfig(tta="sideways"), rig, _model())


def test_the_recorded_games_preset_turns_d4_on_and_leaves_the_rest():
    from perception.config import CourtsideConfig, load_config

    cfg, base = load_config("pose-recorded"), CourtsideConfig()
    assert cfg.pose.tta == "d4" and base.pose.tta == "none"
    assert cfg.tracking == base.tracking and cfg.pose.bone_fit == base.pose.bone_fit
