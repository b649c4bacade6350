"""``train pose --data-weights``: a sequence's samples drawn W times per epoch."""

from __future__ import annotations

import numpy as np
import pytest

from perception.errors import ConfigError
from perception.pose.samples import SampleSet
from perception.tools.pose.train_args import add_arguments
from perception.tools.pose.train_weights import check_weights, weighted


def _samples(rig, n: int = 10) -> SampleSet:
    V = len(rig.cameras)
    return SampleSet(rig, np.zeros((n, 4, 3), np.float32), np.arange(n, dtype=np.int64) % 4, np.zeros((n, 3)),
                     np.zeros((n, V, 15, 3), np.float32), np.zeros((n, 15, 3)), np.zeros((n, 7)),
                     np.arange(n, dtype=np.int64), np.arange(n, dtype=np.int64) * 2)


def test_weights_repeat_and_subsample(rig):
    s = _samples(rig)
    rng = np.random.default_rng(0)
    two = weighted(s, 2.0, rng)
    assert len(two) == 20 and np.array_equal(np.bincount(two.player_ids), np.full(10, 2))
    half = weighted(s, 1.5, rng)
    counts = np.bincount(half.player_ids, minlength=10)
    assert len(half) == 15 and set(counts) == {1, 2} and (counts == 2).sum() == 5
    assert np.array_equal(half.frame_ids, half.player_ids * 2)  # rows stay whole
    low = weighted(s, 0.3, rng)
    assert len(low) == 3 and len(set(low.player_ids)) == 3


def test_weight_one_is_the_set_itself_and_draws_nothing(rig):
    s = _samples(rig)
    rng = np.random.default_rng(5)
    assert weighted(s, 1.0, rng) is s
    assert rng.integers(1 << 30) == np.random.default_rng(5).integers(1 << 30)


def test_bad_weights_name_the_argument():
    assert check_weights(None, 3) == [1.0, 1.0, 1.0]
    for bad, n in (([1.0, 2.0], 3), ([1.0, 0.0], 2), ([float("nan")], 1), ([-1.0], 1)):
        with pytest.raises(ConfigError, match="--data-weights"):
            check_weights(bad, n)


def test_the_option_defaults_to_none():
    import argparse
    p = argparse.ArgumentParser()
    add_arguments(p)
    a = p.parse_args(["--data", "x", "y", "--out", "o.pt"])
    assert a.data_weights is None
    assert p.parse_args(["--data", "x", "y", "--data-weights", "1", "2.5", "--out", "o.pt"]).data_weights == [1.0, 2.5]


def test_train_pose_counts_the_weighted_samples(tmp_path, capsys):
    import json

    from perception.cli import main
    from perception.io.sequence import SequenceWriter
    from perception.sim import SimConfig, Simulator

    seqs = []
    for seed in (5, 6):
        sim = Simulator(SimConfig(players=3, seconds=0.4, rate_hz=5, seed=seed, image_scale=0.1, render_images=False))
        seqs.append(tmp_path / f"seq{seed}")
        with SequenceWriter(seqs[-1], sim.rig) as w:
            for frame, gt in sim.frames():
                w.write(frame, gt)
    args = ["train", "pose", "--data", *map(str, seqs), "--out", str(tmp_path / "w.pt"), "--variant", "fast",
            "--resolution", "8", "--channels", "4", "4", "8", "8", "--epochs", "1", "--batch-size", "2", "--json"]
    assert main(args) == 0
    plain = json.loads(capsys.readouterr().out)["samples"]
    assert main(args + ["--data-weights", "2", "0.5", "--fresh"]) == 0
    res = json.loads(capsys.readouterr().out)
    assert res["samples"] == 2 * (plain // 2) + round(0.5 * (plain // 2))
