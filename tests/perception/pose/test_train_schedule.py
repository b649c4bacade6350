"""Learning-rate schedules and the new-network flags of ``courtside train pose``."""

import argparse

import numpy as np
import pytest

from perception.errors import ConfigError
from perception.pose.model import PoseModel
from perception.tools.pose.train import _net_config, add_arguments, learning_rate, train


def _args(*argv: str) -> argparse.Namespace:
    p = argparse.ArgumentParser()
    add_arguments(p)
    return p.parse_args(["--data", "x", "--out", "y.pt", *argv])


def test_step_schedule_drops_to_30_percent_after_70_percent():
    assert learning_rate(1e-3, 0.0, "step") == pytest.approx(1e-3)
    assert learning_rate(1e-3, 0.69, "step") == pytest.approx(1e-3)
    assert learning_rate(1e-3, 0.71, "step") == pytest.approx(3e-4)


def test_cosine_schedule_is_monotone_from_peak_to_two_percent():
    lr = [learning_rate(2e-3, p, "cosine") for p in np.linspace(0, 1, 21)]
    assert lr[0] == pytest.approx(2e-3) and lr[-1] == pytest.approx(4e-5)
    assert lr[10] == pytest.approx(2e-3 * (0.02 + 0.49))
    assert all(a > b for a, b in zip(lr[:-1], lr[1:], strict=True))
    assert learning_rate(2e-3, 1.5, "cosine") == pytest.approx(4e-5)  # progress is clipped


def test_unknown_schedule_is_refused():
    with pytest.raises(ConfigError, match="--schedule"):
        learning_rate(1e-3, 0.5, "linear")


def test_beta_and_sigma_reach_the_net_config(tmp_path):
    cfg = _net_config(_args("--variant", "fast", "--beta", "30", "--sigma", "0.1"))
    assert cfg.beta == 30.0 and cfg.sigma_m == 0.1 and cfg.resolution == 24
    PoseModel(cfg).save(tmp_path / "m.pt")
    back = PoseModel.load(tmp_path / "m.pt").cfg  # a checkpoint carries its beta / sigma
    assert back.beta == 30.0 and back.sigma_m == 0.1
    default = _net_config(_args())
    assert default.beta == 100.0 and default.sigma_m == 0.06


def test_bad_entropy_lambda_is_refused_before_loading_data():
    args = _args("--mode", "unsup", "--entropy-lambda", "-1")  # --data x does not exist: refused first
    with pytest.raises(ConfigError, match="--entropy-lambda"):
        train(args)
