"""The evidence stage of the confidence calibration: features, the fit, the file, the estimator's use of it."""

from __future__ import annotations

import argparse
import json
from types import SimpleNamespace

import numpy as np
import pytest

from perception.errors import ConfigError, SensorFileError
from perception.pose.calibration import (
    ConfidenceCalibration,
    calibration_path,
    expected_calibration_error,
    load_calibration,
)
from perception.pose.calibration_evidence import FEATURES, EvidenceCalibration, evidence_features
from perception.pose.calibration_evidence_fit import (
    EvidenceSet,
    _ece,
    _fit_stage,
    _platt_of,
    _stage_conf,
    fit_all,
    fit_evidence,
    run_evidence,
    with_conf,
)
from perception.pose.config import PoseConfig
from perception.pose.estimator import PoseEstimator
from perception.pose.model import WEIGHTS_DIR
from perception.skeleton import JOINT_NAMES, NUM_JOINTS

J = {n: i for i, n in enumerate(JOINT_NAMES)}


def _boxes(skeletons: np.ndarray) -> np.ndarray:
    c = skeletons.mean(axis=1)
    c[:, 2] = 0.9
    return np.concatenate([c, np.tile([0.6, 0.5, 1.8, 0.0], (len(c), 1))], axis=1)


def _synthetic(n: int, seed: int, factor: float = 1.0):
    """Two features and outcomes with P(correct) = factor * sigmoid(1.5 x0 - 2 x1 + 0.1 j)."""
    rng = np.random.default_rng(seed)
    X = rng.normal(0.0, 1.0, (n, NUM_JOINTS, 2))
    z = 1.5 * X[..., 0] - 2.0 * X[..., 1] + 0.1 * np.arange(NUM_JOINTS)
    p = factor / (1.0 + np.exp(-z))
    return X, p, rng.uniform(size=p.shape) < p


def test_fit_recovers_a_known_logistic_relation():
    X, p, y = _synthetic(3000, 0)
    conf = np.full(y.shape, 0.5)
    stage = fit_evidence([X], [conf], [y], ("a", "b"))
    np.testing.assert_allclose(stage.w / stage.sd, [1.5, -2.0], rtol=0.1)
    np.testing.assert_allclose(
        stage.bias - stage.mu @ (stage.w / stage.sd), 0.1 * np.arange(NUM_JOINTS), atol=0.15
    )
    Xt, pt, yt = _synthetic(3000, 1)  # other samples of the same process
    out = stage.apply(conf, Xt)
    assert np.abs(out - pt).mean() < 0.02
    assert expected_calibration_error(out, yt) < 0.02 < expected_calibration_error(conf, yt)
    assert stage.apply(np.zeros((1, NUM_JOINTS)), Xt[:1]).max() == 0.0  # an unplaced joint stays 0


def test_fit_with_the_flags_scale_calibrates_the_reported_confidence():
    X, p, y = _synthetic(3000, 2, factor=0.8)
    conf = np.full(y.shape, 0.5)
    plain = fit_evidence([X], [conf], [y], ("a", "b"))
    scaled = fit_evidence([X], [conf], [y], ("a", "b"), [np.full(len(X), 0.8)])
    np.testing.assert_allclose(scaled.w / scaled.sd, [1.5, -2.0], rtol=0.12)
    assert np.abs(scaled.apply(conf, X) * 0.8 - p).mean() < np.abs(plain.apply(conf, X) * 0.8 - p).mean()


def test_sets_weigh_equally():
    # set A: 90 % correct (2,000 players), set B: 50 % (200 players); one offset serves both: near 70 %
    rng = np.random.default_rng(3)
    sets = [(rng.uniform(size=(n, NUM_JOINTS)) < a) for n, a in ((2000, 0.9), (200, 0.5))]
    feats = [np.zeros(s.shape + (1,)) for s in sets]
    stage = fit_evidence(feats, [np.full(s.shape, 0.5) for s in sets], sets, ("a",))
    assert stage.apply(np.full((1, NUM_JOINTS), 0.5), np.zeros((1, NUM_JOINTS, 1))).mean() == pytest.approx(
        0.7, abs=0.03
    )


def test_features_have_no_nan_and_say_what_they_measure(rig, skeletons, project_all):
    pose2d = project_all(rig, skeletons).astype(np.float64)
    boxes = _boxes(skeletons)
    raw = skeletons.copy()
    raw[0, J["l_wrist"]] += [0.0, 0.0, 0.3]  # the raw pose's forearm too long; the fit puts it back
    raw[1, J["nose"]] = np.nan
    conf = np.full((3, NUM_JOINTS), 0.8)
    conf[1, J["nose"]] = 0.0
    points = [np.repeat(s[J["mid_hip"]][None], 50, axis=0) for s in skeletons]
    pose2d[2, :, J["r_ankle"], 2] = 0.0  # no view sees it
    f = evidence_features(conf, raw, skeletons, pose2d, rig.cameras, boxes, points, np.array([0.0, 0.2, 0.5]))
    assert f.shape == (3, NUM_JOINTS, len(FEATURES)) and np.isfinite(f).all()
    col = {n: f[..., k] for k, n in enumerate(FEATURES)}
    assert col["log_shift"][0, J["l_wrist"]] > col["log_shift"][0, J["r_wrist"]]
    assert col["bone_dev"][0, J["l_wrist"]] > 0.5 > col["bone_dev"][0, J["r_wrist"]] + 0.4
    assert col["no_2d"][2, J["r_ankle"]] == 1.0 and col["view_frac"][2, J["r_ankle"]] == 0.0
    assert col["view_frac"][0, J["mid_hip"]] == 1.0
    assert (
        col["log_points"][0, J["mid_hip"]] == pytest.approx(np.log1p(50))
        and col["log_points"][0, J["nose"]] == 0
    )
    assert col["flag_dev"][2, 0] == 0.5


def test_round_trip_and_bad_files(tmp_path):
    stage = EvidenceCalibration(
        ("logit_conf", "log_disagree"), np.array([1.0, -0.5]), np.linspace(0, 1, 15), np.zeros(2), np.ones(2)
    )
    cal = ConfidenceCalibration(np.ones(15), np.zeros(15), evidence=stage)
    again = ConfidenceCalibration.from_json(json.loads(json.dumps(cal.to_json())))
    assert again.evidence.names == stage.names and np.allclose(again.evidence.bias, stage.bias)
    bad = cal.to_json()
    bad["evidence"]["features"] = ["logit_conf", "moon_phase"]
    with pytest.raises(SensorFileError, match="moon_phase"):
        ConfidenceCalibration.from_json(bad, tmp_path / "x.calibration.json")
    bad = cal.to_json()
    bad["evidence"]["sd"] = [1.0, 0.0]
    with pytest.raises(SensorFileError, match="sd"):
        ConfidenceCalibration.from_json(bad)


def test_an_old_file_loads_and_gives_the_old_confidences(rig, skeletons, project_all, tmp_path):
    shipped = json.loads(calibration_path(WEIGHTS_DIR / "fast.pt").read_text())
    old = {k: shipped[k] for k in ("kind", "threshold_mm", "a", "b", "checkpoint")}  # the format before the stage
    (tmp_path / "fast.calibration.json").write_text(json.dumps(old))
    cal = load_calibration(tmp_path / "fast.pt")  # a file with no evidence stage
    assert cal is not None and cal.evidence is None
    pose2d = project_all(rig, skeletons).astype(np.float64)
    boxes = _boxes(skeletons)
    conf = np.full((3, NUM_JOINTS), 0.8)
    est = PoseEstimator(PoseConfig(), rig)
    est.model = SimpleNamespace(calibration=cal)
    assert est.rescale_by_2d(skeletons, conf, pose2d, boxes) is conf
    tall = skeletons.copy()
    tall[0, J["l_wrist"]] += [0.0, 0.0, 0.2]  # a forearm 20 cm long: the flag's doubt
    c = conf.copy()
    dev = est.flag_implausible([1, 2, 3], tall, c, np.zeros(3, int), boxes)
    assert dev[0] > 0.1 and c[0, 0] < 0.8 and c[1, 0] == 0.8


def test_estimator_applies_the_stage_to_its_players_only(rig, skeletons, project_all):
    pose2d = project_all(rig, skeletons).astype(np.float64)
    boxes = _boxes(skeletons)
    moved = skeletons.copy()
    moved[0, J["l_wrist"]] += [0.0, 0.0, 0.2]
    conf = np.full((3, NUM_JOINTS), 0.8)
    conf[2, J["nose"]] = 0.0
    stage = EvidenceCalibration(
        ("log_disagree",), np.array([-3.0]), np.full(15, 1.0), np.array([-4.0]), np.array([1.0])
    )
    est = PoseEstimator(PoseConfig(), rig)
    est.model = SimpleNamespace(calibration=ConfidenceCalibration(np.ones(15), np.zeros(15), evidence=stage))
    out = est.rescale_by_2d(moved, conf, pose2d, boxes, main=np.array([True, True, False]))
    assert out[0, J["l_wrist"]] < 0.2 < 0.9 < out[0, J["r_wrist"]]  # far from its 2D: low
    assert np.array_equal(out[2], conf[2])  # not a main-route player: unchanged
    near = skeletons.copy()
    near[0, J["l_wrist"]] += [
        0.0,
        0.0,
        0.07,
    ]  # doubtful, not implausible: the flag's scaling follows the stage
    c = out.copy()
    dev = est.flag_implausible([1, 2, 3], near, c, np.zeros(3, int), boxes)
    assert 0.1 < dev[0] < 0.4 and (c[0] < out[0]).all() and np.array_equal(c[1], out[1])


def test_fit_all_reports_each_set_and_the_command_refuses_bad_arguments(tmp_path):
    rng = np.random.default_rng(4)
    sets = []
    for k, hard in enumerate((0.0, 1.0)):
        S = 400
        feats = np.zeros((S, NUM_JOINTS, len(FEATURES)))
        feats[..., FEATURES.index("log_disagree")] = rng.normal(-3.0 + hard, 0.5, (S, NUM_JOINTS))
        p = 1.0 / (1.0 + np.exp(2.0 * (feats[..., FEATURES.index("log_disagree")] + 2.5)))
        raw = np.full((S, NUM_JOINTS), 0.7)  # the net says the same on both sets
        sets.append(EvidenceSet(f"s{k}", raw, rng.uniform(size=p.shape) < p, np.ones(S), feats))
    cal, rep = fit_all(sets, ("logit_conf", "log_disagree"), 50.0, {})
    for row in rep["sets"].values():
        assert row["ece"] < 0.05 and row["ece"] < row["ece_platt"] and "ece_left_out" in row
    assert with_conf(sets[0].feats, raw, ("logit_conf",)).shape == (400, NUM_JOINTS, 1)
    args = argparse.Namespace(features=["nope"], agreement=False, data=[str(tmp_path)], cache=None)
    with pytest.raises(ConfigError, match="--features"):
        run_evidence(args)
    args.features, args.agreement = None, True
    with pytest.raises(ConfigError, match="--agreement"):
        run_evidence(args)
    args.agreement, args.data = False, [str(tmp_path / "missing")]
    with pytest.raises(ConfigError, match="--data"):
        run_evidence(args)
    (tmp_path / "a_file").write_text("x")
    args.data, args.cache = [str(tmp_path)], str(tmp_path / "a_file")
    with pytest.raises(ConfigError, match="--cache"):
        run_evidence(args)


def _flat_sets(rng):
    """A maker of sets whose joints are right with probability ``acc`` while the net says 0.7 on all."""

    def one(name, acc, S=300):
        feats = np.zeros((S, NUM_JOINTS, len(FEATURES)))
        return EvidenceSet(name, np.full((S, NUM_JOINTS), 0.7), rng.uniform(size=(S, NUM_JOINTS)) < acc,
                           np.ones(S), feats)

    return one


def test_leave_one_set_out_refits_the_platt_map_too_and_set_weights_tilt_the_stage(tmp_path):
    rng = np.random.default_rng(5)

    one = _flat_sets(rng)

    sets = [one("a", 0.9), one("b", 0.9), one("odd", 0.3)]
    cal, rep = fit_all(sets, ("logit_conf",), 50.0, {})
    odd = rep["sets"]["odd"]
    # in sample the fit has seen the odd set (each set one weight: about 0.7 said, 0.3 right); left out of both
    # the Platt map and the stage, only the others speak: about 0.9 said, ECE about 0.6
    assert odd["ece_loso"] > 0.5 and odd["ece"] < odd["ece_loso"] - 0.1
    others = [s for s in sets if s.name != "odd"]
    platt = _platt_of(others, 50.0, {})
    by_hand = _ece(_stage_conf(platt, sets[2], _fit_stage(platt, others, ("logit_conf",), 1e-4, True, None)),
                   sets[2].correct)
    assert odd["ece_loso"] == pytest.approx(by_hand, abs=1e-4)
    assert rep["worst_ece_loso"] == max(r["ece_loso"] for r in rep["sets"].values())
    _, heavy = fit_all(sets, ("logit_conf",), 50.0, {}, set_weights=[1.0, 1.0, 5.0])
    assert heavy["sets"]["odd"]["ece"] < odd["ece"]  # weighted up, the odd set pulls the stage its way
    args = argparse.Namespace(features=None, agreement=False, data=[str(tmp_path)], cache=None, set_weights=[1, 2])
    with pytest.raises(ConfigError, match="--set-weights"):
        run_evidence(args)


def test_step_reports_the_stages_confidences(rig, skeletons, project_all, tmp_path):
    from perception.pose import make_pose_estimator
    from perception.pose.calibration import calibration_path
    from perception.pose.config import NetConfig
    from perception.pose.model import PoseModel
    from tests.perception.pose.test_estimator import _scene

    frame, tracks = _scene(rig, skeletons, project_all)
    PoseModel(NetConfig(variant="fast", resolution=8, channels=(4, 4, 8, 8), sigma_m=0.15)).save(
        tmp_path / "t.pt"
    )
    plain = make_pose_estimator(PoseConfig(), rig, checkpoint=tmp_path / "t.pt", variant="fast")
    before = plain.step(frame, tracks, None)
    names = ("logit_conf", "log_points", "bone_dev", "rel_height", "flag_dev", "track_log_shift")
    stage = EvidenceCalibration(names, np.zeros(6), np.full(15, 2.0), np.zeros(6), np.ones(6))
    cal = ConfidenceCalibration(np.ones(15), np.zeros(15), evidence=stage)
    calibration_path(tmp_path / "t.pt").write_text(json.dumps(cal.to_json()))
    est = make_pose_estimator(PoseConfig(), rig, checkpoint=tmp_path / "t.pt", variant="fast")
    after = est.step(frame, tracks, None)
    for tid, p in after.poses.items():
        np.testing.assert_allclose(p.joints, before.poses[tid].joints)  # the stage never moves a joint
        # sigmoid(2) = 0.881 for every placed joint, times the plausibility flag's scale of the player
        scale = p.confidence / 0.8807970779778823
        assert np.allclose(scale, scale[0]) and 0 < scale[0] <= 1
    assert sorted(est.track_evidence._n) == [10, 11, 12]  # one running mean per estimated track


def test_track_features_are_causal_running_means():
    from perception.pose.calibration_evidence import TrackEvidence, causal_means

    vals = np.array([[1.0, 0.0], [3.0, 2.0], [10.0, 10.0], [5.0, 4.0]])
    keys, frames = np.array([7, 7, 8, 7]), np.array([2, 1, 1, 3])  # player 7's frames out of order
    out = causal_means(vals, keys, frames)
    np.testing.assert_allclose(out, [[2.0, 1.0], [3.0, 2.0], [10.0, 10.0], [3.0, 2.0]])
    live = TrackEvidence()
    np.testing.assert_allclose(live.means([7], vals[1:2]), [[3.0, 2.0]])  # frame 1
    np.testing.assert_allclose(live.means([7, 8], vals[[0, 2]]), [[2.0, 1.0], [10.0, 10.0]])  # frame 2
    np.testing.assert_allclose(
        live.means([7], vals[3:4]), [[3.0, 2.0]]
    )  # frame 3: the same as over the samples


def test_leave_one_subject_out_leaves_every_set_of_the_subject_out_together(tmp_path):
    rng = np.random.default_rng(6)

    one = _flat_sets(rng)

    # subject "odd" has two sets: left out one set at a time its twin still speaks for it; left out together,
    # only the subject "good" does (about 0.9 said, 0.3 right)
    sets = [one("g1", 0.9), one("g2", 0.9), one("odd1", 0.3), one("odd2", 0.3)]
    _, rep = fit_all(sets, ("logit_conf",), 50.0, {}, subjects=["good", "good", "odd", "odd"])
    odd = rep["sets"]["odd1"]
    assert odd["ece_loso_subject"] > 0.5 and odd["ece_loso"] < odd["ece_loso_subject"] - 0.1
    others = sets[:2]
    platt = _platt_of(others, 50.0, {})
    conf = _stage_conf(platt, sets[2], _fit_stage(platt, others, ("logit_conf",), 1e-4, True, None))
    assert odd["ece_loso_subject"] == pytest.approx(_ece(conf, sets[2].correct), abs=1e-4)
    joints = odd["joints_loso_subject"]
    assert set(joints) == set(JOINT_NAMES)
    assert all(j["mean_confidence"] > j["accuracy"] + 0.4 for j in joints.values())  # over-confident, each joint
    assert rep["worst_ece_loso_subject"] == max(r["ece_loso_subject"] for r in rep["sets"].values())
    assert rep["subjects"] == {"g1": "good", "g2": "good", "odd1": "odd", "odd2": "odd"}
    _, plain = fit_all(sets, ("logit_conf",), 50.0, {})
    assert "worst_ece_loso_subject" not in plain and "ece_loso_subject" not in plain["sets"]["g1"]
    base = dict(features=None, agreement=False, data=[str(tmp_path)] * 2, cache=None, set_weights=None)
    for subjects, why in ((["a"], "one name per"), (["a", "a"], "at least two")):
        with pytest.raises(ConfigError, match=why) as err:
            run_evidence(argparse.Namespace(**base, subjects=subjects))
        assert "--subjects" in str(err.value)
    from perception.pose.calibration import run

    pooled = argparse.Namespace(**base, subjects=["a", "b"], threshold_mm=50.0, objective="pooled")
    with pytest.raises(ConfigError, match="needs --objective evidence"):
        run(pooled)
