"""The evidence stage's per-joint map fitted under leave-one-subject-out (`perception.pose.calibration_joint`)."""

from __future__ import annotations

import argparse
import json

import numpy as np
import pytest

from perception.errors import ConfigError, SensorFileError
from perception.pose.calibration import ConfidenceCalibration
from perception.pose.calibration_evidence import FEATURES, EvidenceCalibration
from perception.pose.calibration_evidence_fit import EvidenceSet, _ece, fit_all
from perception.pose.calibration_joint import OutOfSubject, _joint_rows, fit_joint_map
from perception.pose.calibration_joint import _ece as joint_ece
from perception.skeleton import JOINT_NAMES, NUM_JOINTS

NOSE = JOINT_NAMES.index("nose")


def _sig(x):
    return 1.0 / (1.0 + np.exp(-x))


def _oos(subject, z, p, rng, weight=1.0):
    return OutOfSubject(
        subject, z, np.ones(z.shape, bool), rng.uniform(size=z.shape) < p, np.ones(len(z)), weight
    )


def test_the_map_cools_an_over_confident_joint_and_leaves_the_calibrated_ones():
    rng = np.random.default_rng(0)
    z = rng.normal(0.0, 2.0, (4000, NUM_JOINTS))
    p = _sig(z)
    p[:, NOSE] = _sig(0.4 * z[:, NOSE])  # the nose says far more than it knows
    sets = [_oos("a", z[:2000], p[:2000], rng), _oos("b", z[2000:], p[2000:], rng)]
    scale, shift = fit_joint_map(sets, "temperature", "pooled")
    assert scale[NOSE] == pytest.approx(0.4, abs=0.08) and (shift == 0).all()
    others = np.delete(scale, NOSE)
    assert np.abs(others - 1.0).max() < 0.15
    before = _ece(_sig(z[:, NOSE]), np.concatenate([s.correct[:, NOSE] for s in sets]))
    after = _ece(_sig(scale[NOSE] * z[:, NOSE]), np.concatenate([s.correct[:, NOSE] for s in sets]))
    assert after < 0.03 < before


def test_worst_subject_hedges_between_subjects_that_disagree():
    rng = np.random.default_rng(1)
    z = rng.normal(1.5, 1.0, (3000, NUM_JOINTS))
    # one subject right far more often than the logit says, the other (a third of the weight) far less often
    sets = [
        _oos("many", z[:2000], _sig(z[:2000] + 1.5), rng, 2.0),
        _oos("odd", z[2000:], _sig(z[2000:] - 1.5), rng),
    ]
    pooled = fit_joint_map(sets, "temperature-shift", "pooled")
    worst = fit_joint_map(sets, "temperature-shift", "worst-subject")
    rows = _joint_rows(sets, NOSE)
    worst_of = lambda m: max(joint_ece((np.log(m[0][NOSE]), m[1][NOSE]), r) for r in rows.values())  # noqa: E731
    assert worst_of(worst) < worst_of(pooled) - 0.02
    assert pooled[1][NOSE] > worst[1][NOSE]  # the pooled map follows the heavier subject up


def test_bad_mode_and_a_joint_never_wrong_keeps_the_identity():
    rng = np.random.default_rng(2)
    z = rng.normal(0.0, 1.0, (200, NUM_JOINTS))
    s = _oos("a", z, np.ones_like(z), rng)
    scale, shift = fit_joint_map([s], "temperature-shift", "pooled")
    assert (scale == 1).all() and (shift == 0).all()
    with pytest.raises(ValueError, match="moon"):
        fit_joint_map([s], "moon", "pooled")


def test_the_file_keeps_the_map_and_old_files_still_load(tmp_path):
    stage = EvidenceCalibration(("logit_conf",), np.array([1.0]), np.zeros(15), np.zeros(1), np.ones(1))
    cal = ConfidenceCalibration(np.ones(15), np.zeros(15), evidence=stage)
    old = cal.to_json()
    assert "joint_scale" not in old["evidence"]
    again = ConfidenceCalibration.from_json(json.loads(json.dumps(old)))
    assert again.evidence.joint_scale is None  # an old file: no map, the old confidences
    feats = np.full((1, NUM_JOINTS, 1), 2.0)
    np.testing.assert_allclose(again.evidence.logit(feats), 2.0)
    stage.joint_scale, stage.joint_shift = np.full(15, 0.5), np.linspace(-1, 1, 15)
    again = ConfidenceCalibration.from_json(json.loads(json.dumps(cal.to_json())))
    np.testing.assert_allclose(again.evidence.logit(feats)[0], 1.0 + np.linspace(-1, 1, 15), atol=1e-6)
    for key, value, why in (
        ("joint_scale", [0.0] * 15, "scale > 0"),
        ("joint_shift", [1.0] * 3, "15 finite"),
        ("joint_shift", None, "or neither"),
    ):
        bad = cal.to_json()
        if value is None:
            del bad["evidence"][key]
        else:
            bad["evidence"][key] = value
        with pytest.raises(SensorFileError, match=why) as err:
            ConfidenceCalibration.from_json(bad, tmp_path / "x.calibration.json")
        assert "x.calibration.json" in str(err.value)


def _subject_sets(rng):
    """Two subjects' sets where the net says 0.7 on every joint; the nose's accuracy differs by subject."""

    def one(name, acc_nose, S=150):
        acc = np.full(NUM_JOINTS, 0.7)
        acc[NOSE] = acc_nose
        feats = np.zeros((S, NUM_JOINTS, len(FEATURES)))
        feats[..., FEATURES.index("bone_dev")] = rng.normal(0.0, 1.0, (S, NUM_JOINTS))
        y = rng.uniform(size=(S, NUM_JOINTS)) < acc
        return EvidenceSet(name, np.full((S, NUM_JOINTS), 0.7), y, np.ones(S), feats)

    return [one("a1", 0.95), one("a2", 0.95), one("b1", 0.45), one("b2", 0.45), one("c1", 0.7)]


def test_fit_all_with_the_map_moves_the_joint_and_refits_it_under_every_leave_out():
    sets = _subject_sets(np.random.default_rng(3))
    subjects = ["a", "a", "b", "b", "c"]
    names = ("logit_conf", "bone_dev")
    plain, rep0 = fit_all(sets, names, 50.0, {}, subjects=subjects)
    mapped, rep1 = fit_all(
        sets, names, 50.0, {}, subjects=subjects, joint=("temperature-shift", "worst-subject")
    )
    assert plain.evidence.joint_scale is None and mapped.evidence.joint_scale is not None
    # out of subject the nose misses by 0.25 either way; the worst-subject map pulls it toward the middle: a
    # shift (the stage's offset already sits on the pooled accuracy) and a steeper or flatter slope, not the identity
    assert abs(mapped.evidence.joint_shift[NOSE]) + abs(np.log(mapped.evidence.joint_scale[NOSE])) > 1e-3
    for row in rep1["sets"].values():
        assert {"ece_left_out", "ece_loso", "ece_loso_subject"} <= set(row)
    assert rep1["worst_ece_loso_subject"] == max(r["ece_loso_subject"] for r in rep1["sets"].values())


def test_the_command_names_a_joint_map_without_subjects(tmp_path):
    from perception.pose.calibration import run

    base = dict(
        model="x.pt", data=[str(tmp_path)], threshold_mm=50.0, set_weights=None, joint_objective="pooled"
    )
    for extra in (dict(objective="evidence", subjects=None), dict(objective="pooled", subjects=["a"])):
        with pytest.raises(ConfigError, match="--joint-map") as err:
            run(argparse.Namespace(**base, **extra, joint_map="temperature"))
        assert "--subjects" in str(err.value)
