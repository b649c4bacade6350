"""``train calibration --objective minimax``: one global logit map chosen for the worst set's ECE."""

from __future__ import annotations

import numpy as np
import pytest

from perception.pose.calibration import (
    AgreementCalibration,
    ConfidenceCalibration,
    expected_calibration_error,
    fit_platt,
)
from perception.pose.calibration_minimax import (
    CalSet,
    choose_global_map,
    fast_ece,
    set_confidence,
    set_ece,
    with_global_map,
)
from perception.skeleton import NUM_JOINTS


def _set(name: str, power: float, n: int, seed: int, factor: float = 1.0) -> CalSet:
    """Raw confidences whose true accuracy is raw ** power (power > 1: the raw confidence is too high)."""
    rng = np.random.default_rng(seed)
    raw = rng.uniform(0.3, 0.99, (n, NUM_JOINTS))
    correct = rng.uniform(size=raw.shape) < raw ** power
    return CalSet(name, raw, correct, np.full(n, factor), np.full((n, NUM_JOINTS), 0.05))


def test_minimax_lowers_the_worst_set_and_keeps_the_order():
    sets = [_set("easy", 0.6, 600, 0), _set("easy2", 0.7, 600, 1), _set("hard", 2.5, 300, 2)]
    pooled = fit_platt(np.concatenate([s.raw for s in sets]), np.concatenate([s.correct for s in sets]), 50.0)
    T, t = choose_global_map(pooled, sets)
    chosen = with_global_map(pooled, T, t)
    worst_pooled = max(set_ece(pooled, s) for s in sets)
    worst = max(set_ece(chosen, s) for s in sets)
    assert worst < worst_pooled - 0.005
    assert T > 0
    c0, c1 = set_confidence(pooled, sets[2]), set_confidence(chosen, sets[2])
    for j in range(NUM_JOINTS):  # a monotone map of each joint's confidences
        o = np.argsort(c0[:, j])
        assert np.all(np.diff(c1[o, j]) >= -1e-12)


def test_identity_is_kept_when_it_is_already_best():
    rng = np.random.default_rng(3)
    raw = rng.uniform(0.05, 0.99, (2000, NUM_JOINTS))
    s = CalSet("calibrated", raw, rng.uniform(size=raw.shape) < raw, np.ones(len(raw)))
    ident = ConfidenceCalibration(np.ones(NUM_JOINTS), np.zeros(NUM_JOINTS))
    T, t = choose_global_map(ident, [s])
    assert T == pytest.approx(1.0, rel=0.15) and t == pytest.approx(0.0, abs=0.2)


def test_the_global_map_is_stored_in_the_per_joint_form():
    a, b = np.linspace(0.5, 1.5, NUM_JOINTS), np.linspace(-1, 1, NUM_JOINTS)
    cal = ConfidenceCalibration(a, b, 50.0, {"checkpoint": "x.pt"})
    m = with_global_map(cal, 2.0, -0.5)
    raw = np.random.default_rng(4).uniform(0.01, 0.99, (50, NUM_JOINTS))
    z = a * np.log(raw / (1 - raw)) + b
    assert np.allclose(m.apply(raw), 1 / (1 + np.exp(-(2.0 * z - 0.5))))
    assert np.array_equal(cal.a, a) and m.meta == cal.meta and m.meta is not cal.meta
    w = np.tile([1.0, -0.5, 0.2, 0.1], (NUM_JOINTS, 1))
    cal.agreement = AgreementCalibration(w.copy())
    g = with_global_map(cal, 3.0, 1.0)
    assert np.array_equal(g.a, cal.a) and np.allclose(g.agreement.w[:, :3], 3.0 * w[:, :3])
    assert np.allclose(g.agreement.w[:, 3], 3.0 * w[:, 3] + 1.0) and np.array_equal(cal.agreement.w, w)
    back = ConfidenceCalibration.from_json(g.to_json())
    assert np.allclose(back.agreement.w, g.agreement.w, atol=1e-6)


def test_fast_ece_is_the_reported_ece():
    rng = np.random.default_rng(6)
    c = rng.uniform(size=(500, NUM_JOINTS))
    y = rng.uniform(size=c.shape) < c ** 2
    assert fast_ece(c, y) == pytest.approx(expected_calibration_error(c, y), abs=1e-3)
    assert fast_ece(np.zeros((0, NUM_JOINTS)), np.zeros((0, NUM_JOINTS), bool)) == 0.0


def test_the_plausibility_scale_is_part_of_the_reported_confidence():
    s = _set("halved", 1.0, 200, 5, factor=0.5)
    ident = ConfidenceCalibration(np.ones(NUM_JOINTS), np.zeros(NUM_JOINTS))
    assert np.allclose(set_confidence(ident, s), 0.5 * s.raw)


def _sequence(out, seed: int):
    from perception.io.sequence import SequenceWriter
    from perception.sim import SimConfig, Simulator

    sim = Simulator(SimConfig(players=3, seconds=0.4, rate_hz=5, seed=seed, image_scale=0.1, render_images=False))
    with SequenceWriter(out, sim.rig) as w:
        for frame, gt in sim.frames():
            w.write(frame, gt)
    return out


def test_the_command_fits_each_set_and_writes_a_loadable_file(tmp_path, capsys):
    import json

    from perception.cli import main
    from perception.pose.model import WEIGHTS_DIR

    dirs = [_sequence(tmp_path / f"seq{s}", s) for s in (5, 6)]
    out = tmp_path / "fast.calibration.json"
    assert main(["train", "calibration", "--model", str(WEIGHTS_DIR / "fast.pt"), "--data", *map(str, dirs),
                 "--objective", "minimax", "--max-samples", "4", "--out", str(out), "--json"]) == 0
    res = json.loads(capsys.readouterr().out)
    assert sorted(res["sets"]) == ["seq5", "seq6"] and all(v["samples"] == 4 for v in res["sets"].values())
    assert res["worst_ece"] <= res["worst_ece_pooled"] + 1e-4
    cal = ConfidenceCalibration.from_json(json.loads(out.read_text()))
    assert cal.meta["objective"] == "minimax" and cal.meta["fitted_on"] == ["seq5", "seq6"]
    assert cal.meta["global_scale"] > 0 and (cal.a > 0).all()
