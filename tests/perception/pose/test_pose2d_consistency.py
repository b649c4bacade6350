"""Multi-view consistency of the 2D joints: gross errors lose confidence, limb swaps are undone, clean
views pass unchanged; the 3D joints' 2D disagreement and the calibration stage built on it."""

from __future__ import annotations

import json

import numpy as np
import pytest

from perception.errors import ConfigError, SensorFileError
from perception.pose.calibration import ConfidenceCalibration, expected_calibration_error, fit_agreement
from perception.pose.config import ConsistencyConfig, PoseConfig
from perception.pose.estimator import PoseEstimator
from perception.pose.pose2d_consistency import consistency_scale, disagreement_2d, make_consistent
from perception.skeleton import JOINT_NAMES

J = {n: i for i, n in enumerate(JOINT_NAMES)}


def _boxes(skeletons: np.ndarray) -> np.ndarray:
    c = skeletons.mean(axis=1)
    c[:, 2] = 0.9
    return np.concatenate([c, np.tile([0.6, 0.5, 1.8, 0.0], (len(c), 1))], axis=1)


def _noisy(rig, skeletons, project_all, seed=0):
    rng = np.random.default_rng(seed)
    pose2d = project_all(rig, skeletons).astype(np.float64)
    pose2d[..., :2] += rng.normal(0, 0.5, pose2d[..., :2].shape)
    return pose2d


def test_scale_is_one_inside_the_inlier_distance_and_floor_beyond_drop():
    g = consistency_scale(np.array([0.0, 0.08, 0.165, 0.25, 1.0, np.nan]), 0.08, 0.25, 0.1)
    assert g.tolist() == pytest.approx([1.0, 1.0, 0.55, 0.1, 0.1, 1.0])


def test_clean_views_pass_unchanged(rig, skeletons, project_all):
    pose2d = _noisy(rig, skeletons, project_all)
    r = make_consistent(pose2d, rig.cameras, _boxes(skeletons))
    assert r.swapped == 0 and r.lowered == 0
    assert np.array_equal(r.pose2d, pose2d)
    assert np.nanmax(r.error) < 0.08 and (r.agree == len(rig.cameras)).all()


def test_a_gross_error_loses_confidence_and_only_it(rig, skeletons, project_all):
    pose2d = _noisy(rig, skeletons, project_all)
    bad = pose2d.copy()
    h = np.ptp(bad[1, 2, :, 1])  # the player's image height in view 2
    bad[1, 2, J["l_wrist"], :2] += [0.4 * h, -0.3 * h]  # a confident wrist half a body away
    r = make_consistent(bad, rig.cameras, _boxes(skeletons))
    assert r.lowered == 1 and r.swapped == 0
    assert r.pose2d[1, 2, J["l_wrist"], 2] == pytest.approx(0.1 * bad[1, 2, J["l_wrist"], 2])
    keep = np.ones(bad.shape[:3], bool)
    keep[1, 2, J["l_wrist"]] = False
    assert np.array_equal(r.pose2d[..., 2][keep], bad[..., 2][keep])
    assert r.agree[1, J["l_wrist"]] == len(rig.cameras) - 1


def test_a_limb_swap_in_one_view_is_undone(rig, skeletons, project_all):
    pose2d = _noisy(rig, skeletons, project_all)
    bad = pose2d.copy()
    for a, b in (("l_knee", "r_knee"), ("l_ankle", "r_ankle")):  # one view trades the legs
        bad[0, 1, [J[a], J[b]]] = bad[0, 1, [J[b], J[a]]]
    r = make_consistent(bad, rig.cameras, _boxes(skeletons))
    assert r.swapped == 2 and r.lowered == 0
    assert np.array_equal(r.pose2d, pose2d)
    off = make_consistent(bad, rig.cameras, _boxes(skeletons), swap=False)
    assert off.swapped == 0 and off.lowered >= 2  # without swapping, the traded joints lose confidence


def test_two_views_cannot_tell_and_change_nothing(rig, skeletons, project_all):
    pose2d = _noisy(rig, skeletons, project_all)
    pose2d[:, 2:] = 0.0  # only views 0 and 1 see anyone
    pose2d[0, 0, J["nose"], :2] += 200.0
    r = make_consistent(pose2d, rig.cameras, _boxes(skeletons))
    assert r.lowered == 0 and np.array_equal(r.pose2d, pose2d) and np.isnan(r.error).all()


def test_estimator_applies_it_unless_disabled(rig, skeletons, project_all):
    bad = _noisy(rig, skeletons, project_all)
    bad[0, 3, J["nose"], :2] += 150.0
    boxes = _boxes(skeletons)
    on = PoseEstimator(PoseConfig(), rig).consistent_pose2d(bad, boxes)
    assert on[0, 3, J["nose"], 2] < bad[0, 3, J["nose"], 2]
    cfg = PoseConfig()
    cfg.consistency.enabled = False
    assert PoseEstimator(cfg, rig).consistent_pose2d(bad, boxes) is bad


def test_bad_settings_name_the_key(rig):
    cfg = PoseConfig(consistency=ConsistencyConfig(inlier=0.3, drop=0.2))
    with pytest.raises(ConfigError, match="pose.consistency.inlier"):
        PoseEstimator(cfg, rig)
    with pytest.raises(ConfigError, match="pose.consistency.floor"):
        PoseEstimator(PoseConfig(consistency=ConsistencyConfig(floor=2.0)), rig)


def test_disagreement_of_3d_joints_with_their_2d(rig, skeletons, project_all):
    exact = project_all(rig, skeletons).astype(np.float64)
    boxes = _boxes(skeletons)
    d = disagreement_2d(skeletons, exact, rig.cameras, boxes)
    assert d.shape == (3, 15) and np.nanmax(d) < 1e-6
    moved = skeletons.copy()
    moved[0, J["l_wrist"]] += [0.0, 0.0, 0.54]  # 0.3 of the box height
    d = disagreement_2d(moved, exact, rig.cameras, boxes)
    assert 0.2 < d[0, J["l_wrist"]] <= 0.5 and np.nanmax(np.delete(d.ravel(), J["l_wrist"])) < 1e-6
    none = exact.copy()
    none[1, :, J["nose"], 2] = 0.0
    assert np.isnan(disagreement_2d(skeletons, none, rig.cameras, boxes)[1, J["nose"]])


def test_agreement_stage_fits_round_trips_and_refuses_bad_files(tmp_path):
    rng = np.random.default_rng(0)
    S = 4000
    conf = rng.uniform(0.5, 0.95, (S, 15))
    d = rng.uniform(0.005, 0.4, (S, 15))
    d[:100] = np.nan  # no 2D
    p = 1.0 / (1.0 + np.exp(1.5 * np.log(np.nan_to_num(d, nan=0.1) + 0.01) + 3.5))  # correct less often far off
    correct = rng.uniform(size=(S, 15)) < p
    stage = fit_agreement(conf, d, correct)
    assert (stage.w[:, 1] < 0).all()  # further from the 2D: less confident
    out = stage.apply(conf, d)
    assert expected_calibration_error(out, correct) < 0.03 < expected_calibration_error(conf, correct)
    assert stage.apply(np.zeros((1, 15)), d[:1]).max() == 0.0
    cal = ConfidenceCalibration(np.ones(15), np.zeros(15), agreement=stage)
    again = ConfidenceCalibration.from_json(json.loads(json.dumps(cal.to_json())))
    assert np.allclose(again.agreement.w, stage.w, atol=1e-5)
    bad = cal.to_json()
    bad["agreement"] = {"w": [[1.0, 0.0]] * 15}
    with pytest.raises(SensorFileError, match="agreement.w"):
        ConfidenceCalibration.from_json(bad, tmp_path / "x.calibration.json")


def test_estimator_rescales_by_2d_only_with_a_stage(rig, skeletons, project_all):
    from types import SimpleNamespace

    from perception.pose.calibration import AgreementCalibration

    pose2d = project_all(rig, skeletons).astype(np.float64)
    boxes = _boxes(skeletons)
    moved = skeletons.copy()
    moved[0, J["l_wrist"]] += [0.0, 0.0, 0.54]
    conf = np.full((3, 15), 0.8)
    est = PoseEstimator(PoseConfig(), rig)
    assert est.rescale_by_2d(moved, conf, pose2d, boxes) is conf  # triangulation: no calibration stage
    w = np.tile([1.0, -1.0, 0.0, -3.0], (15, 1))  # further from the 2D: less confident
    est.model = SimpleNamespace(calibration=SimpleNamespace(agreement=AgreementCalibration(w)))
    out = est.rescale_by_2d(moved, conf, pose2d, boxes, main=np.array([True, True, False]))
    assert out[0, J["l_wrist"]] < 0.5 < 0.8 < out[0, J["r_wrist"]] and np.array_equal(out[2], conf[2])
