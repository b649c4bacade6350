"""Per-joint confidence calibration: ECE, reliability, the Platt fit, storage beside a checkpoint."""

from __future__ import annotations

import json
import shutil

import numpy as np
import pytest

from perception.errors import SensorFileError
from perception.pose.calibration import (
    ConfidenceCalibration,
    calibration_path,
    correct_joints,
    expected_calibration_error,
    fit_platt,
    load_calibration,
    reliability,
)
from perception.pose.model import WEIGHTS_DIR, PoseModel
from perception.skeleton import NUM_JOINTS


def _overconfident(n: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Raw confidences and outcomes whose true accuracy is raw ** 3 (raw is too high)."""
    rng = np.random.default_rng(seed)
    raw = rng.uniform(0.05, 0.99, (n, NUM_JOINTS))
    return raw, rng.uniform(size=raw.shape) < raw ** 3


def test_ece_of_a_perfectly_calibrated_and_a_constant_predictor():
    rng = np.random.default_rng(0)
    c = rng.uniform(size=200_000)
    assert expected_calibration_error(c, rng.uniform(size=c.size) < c) < 0.01
    y = rng.uniform(size=10_000) < 0.3  # 30 % correct, always said 0.9
    assert expected_calibration_error(np.full(10_000, 0.9), y) == pytest.approx(0.6, abs=0.02)
    rows = reliability(np.array([0.05, 0.95, 0.97]), np.array([False, True, False]), bins=10)
    assert [r["count"] for r in rows] == [1] + [0] * 8 + [2]
    assert rows[9]["accuracy"] == 0.5 and rows[1]["confidence"] is None
    assert expected_calibration_error(np.zeros(0), np.zeros(0, bool)) == 0.0


def test_platt_fit_calibrates_held_out_samples_and_inverts_exactly():
    raw, y = _overconfident(4000, 1)
    cal = fit_platt(raw, y, 50.0)
    assert (cal.a > 0).all()
    test_raw, test_y = _overconfident(4000, 2)  # other samples of the same process
    before = expected_calibration_error(test_raw, test_y)
    after = expected_calibration_error(cal.apply(test_raw), test_y)
    assert before > 0.1 and after < 0.03
    np.testing.assert_allclose(cal.invert(cal.apply(test_raw)), test_raw, atol=1e-9)
    # order kept per joint, an unplaced joint (raw 0) stays 0
    p = cal.apply(np.sort(test_raw, axis=0))
    assert (np.diff(p, axis=0) >= 0).all()
    assert cal.apply(np.zeros((1, NUM_JOINTS))).max() == 0.0


def test_platt_fit_converges_far_from_its_start():
    # raw confidences all high (0.65-0.99) but right only a quarter of the time, unrelated to the raw value:
    # undamped Newton from a=1, b=0 runs off here; the fit must give about the base rate everywhere
    rng = np.random.default_rng(5)
    raw = rng.uniform(0.65, 0.99, (1500, NUM_JOINTS))
    y = rng.random((1500, NUM_JOINTS)) < 0.24
    cal = fit_platt(raw, y, 50.0)
    p = cal.apply(raw)
    assert (cal.a < 5).all()
    np.testing.assert_allclose(p.mean(axis=0), y.mean(axis=0), atol=0.05)  # a < 0 fits are clamped to a > 0
    assert p.max() < 0.5


def test_correct_joints_counts_unplaced_as_wrong():
    gt = np.zeros((1, NUM_JOINTS, 3))
    pred = gt.copy()
    pred[0, 1, 0] = 0.049
    pred[0, 2, 0] = 0.051
    pred[0, 3] = np.nan
    ok = correct_joints(pred, gt, 50.0)[0]
    assert ok[0] and ok[1] and not ok[2] and not ok[3]


def test_stored_beside_a_checkpoint_and_used_by_the_model(tmp_path):
    ck = tmp_path / "m.pt"
    shutil.copy(WEIGHTS_DIR / "fast.pt", ck)
    assert load_calibration(ck) is None and PoseModel.load(ck).calibration is None
    raw, y = _overconfident(2000, 3)
    cal = fit_platt(raw, y, 50.0, {"fitted_on": ["val"]})
    calibration_path(ck).write_text(json.dumps(cal.to_json()))
    model = PoseModel.load(ck)
    assert model.calibration is not None and model.calibration.meta["fitted_on"] == ["val"]
    ent = np.random.default_rng(4).uniform(0.5, 8.0, (3, NUM_JOINTS))
    plain = PoseModel.load(WEIGHTS_DIR / "fast.pt")
    plain.calibration = None
    np.testing.assert_allclose(model.calibration.a, cal.a, atol=1e-6)  # stored to 6 decimals
    np.testing.assert_allclose(model.confidence(ent), model.calibration.apply(plain.confidence(ent)))
    assert not np.allclose(model.confidence(ent), plain.confidence(ent))
    # the bone fit's mobility comes from the raw confidence, so calibrating moves no joint
    np.testing.assert_allclose(model.mobility(model.confidence(ent)), plain.mobility(plain.confidence(ent)),
                               rtol=1e-6)


def test_bad_calibration_file_is_one_clear_error(tmp_path):
    ck = tmp_path / "m.pt"
    calibration_path(ck).write_text("{not json")
    with pytest.raises(SensorFileError, match="calibration.json"):
        load_calibration(ck)
    calibration_path(ck).write_text(json.dumps({"a": [1.0] * 3, "b": [0.0] * 3}))
    with pytest.raises(SensorFileError, match="15 finite numbers"):
        load_calibration(ck)
    calibration_path(ck).write_text(json.dumps({"a": [-1.0] * 15, "b": [0.0] * 15}))
    with pytest.raises(SensorFileError, match="'a' > 0"):
        load_calibration(ck)


def test_shipped_calibrations_are_valid():
    for ck in sorted(WEIGHTS_DIR.glob("*.pt")):
        cal = load_calibration(ck)
        if cal is not None:
            assert isinstance(cal, ConfidenceCalibration) and cal.meta.get("fitted_on")
            assert cal.meta.get("checkpoint") == ck.name  # the file it sits beside, not the training file
            assert not {"src_test14", "kh_test51", "kh_testfail52", "cmu_slow83", "cmu_slowfail84", "cmu_test81",
                        "cmu_testfail82"} & set(cal.meta["fitted_on"])


def test_calibration_metrics_of_an_eval_row_use_the_reported_confidences():
    from perception.pose.calibration import calibration_metrics
    from perception.pose.config import PoseConfig
    from perception.pose.estimator import PoseEstimator
    from perception.sim.body_motion import bone_lengths, retarget
    from perception.sim.pose_generator import pose_directions, sample_angles
    from perception.types import Rig

    rng = np.random.default_rng(0)
    L = bone_lengths(1.9)
    gt = np.stack([retarget(pose_directions(sample_angles("defense", rng)), 0.0, L, np.zeros(2), 0.0)
                   for _ in range(6)])
    boxes = np.array([[0.0, 0.0, 0.95, 0.8, 0.8, 1.9, 0.0]] * 6)
    pred = gt.copy()
    pred[:3, :, 0] += 0.08  # half the players 80 mm off: every joint wrong at 50 mm
    conf = np.full((6, NUM_JOINTS), 0.9)
    est = PoseEstimator(PoseConfig(), Rig("r", "basketball", (), ()), None)
    m = calibration_metrics(est, pred, conf, gt, boxes, threshold_mm=50.0)
    assert m["accuracy"] == 0.5 and m["ece"] == pytest.approx(0.4, abs=1e-6)
    assert not m["calibrated"] and sum(r["count"] for r in m["reliability"]) == 6 * NUM_JOINTS
    assert calibration_metrics(est, gt, conf, gt, boxes)["ece"] == pytest.approx(0.1, abs=1e-6)


def test_per_joint_calibration_shows_one_joint_labelled_elsewhere():
    from perception.pose.calibration import per_joint_calibration
    from perception.skeleton import JOINT_NAMES

    conf = np.full((10, NUM_JOINTS), 0.9)
    correct = np.ones((10, NUM_JOINTS), bool)
    correct[:, JOINT_NAMES.index("l_hip")] = False  # every l_hip off (another rig's hip joint)
    correct[:5, JOINT_NAMES.index("neck")] = False
    r = per_joint_calibration(conf, correct)
    assert list(r) == list(JOINT_NAMES)
    assert r["l_hip"] == {"accuracy": 0.0, "mean_confidence": 0.9, "ece": pytest.approx(0.9)}
    assert r["neck"]["accuracy"] == 0.5 and r["neck"]["ece"] == pytest.approx(0.4)
    assert r["r_hip"]["ece"] == pytest.approx(0.1)
