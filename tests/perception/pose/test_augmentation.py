import numpy as np
import pytest

from perception.errors import ConfigError
from perception.pose.augmentation import PoseAugmentation, drop_views


def _pose2d(b=64, v=4):
    p = np.random.default_rng(0).uniform(1, 100, (b, v, 15, 3)).astype(np.float32)
    p[..., 2] = 0.8
    return p


def test_view_dropout_keeps_two_to_n_minus_one_seen_views():
    p = _pose2d()
    p[0, 2:] = 0.0  # a sample seen by 2 views: never touched
    aug = PoseAugmentation(view_dropout=1.0)
    out = aug.apply(p, np.random.default_rng(1))
    kept = (out[..., 2] > 0).any(-1).sum(1)
    assert kept[0] == 2 and np.array_equal(out[0], p[0])
    assert kept[1:].min() >= 2 and kept[1:].max() <= 3
    # kept views are unchanged copies, dropped ones are exact zeros, the input is not modified
    for b in range(1, len(p)):
        for v in range(4):
            assert np.array_equal(out[b, v], p[b, v]) or not out[b, v].any()
    assert (p[1:, :, :, 2] > 0).all()


def test_no_dropout_is_identity_and_joint_dropout_rate():
    p = _pose2d(256)
    assert np.array_equal(PoseAugmentation().apply(p, np.random.default_rng(0)), p)
    out = PoseAugmentation(joint_dropout=0.2).apply(p, np.random.default_rng(0))
    missing = (out[..., 2] == 0).mean()
    assert 0.17 < missing < 0.23
    assert not out[out[..., 2] == 0].any()


def test_drop_views_and_validation():
    p = _pose2d(2)
    keep = np.array([[True, False, True, True], [False, False, True, True]])
    out = drop_views(p, keep)
    assert not out[0, 1].any() and np.array_equal(out[0, 0], p[0, 0]) and not out[1, :2].any()
    with pytest.raises(ConfigError, match="view-dropout"):
        PoseAugmentation(view_dropout=1.5).validate()
