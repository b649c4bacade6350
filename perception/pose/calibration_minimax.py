"""A calibration that holds across sets: ``courtside train calibration --objective minimax``.

The pooled fit (`perception.pose.calibration.fit_platt`, and the optional 2D-agreement stage) is made on all
``--data`` sets together; then one global map of its output logit, ``z -> T z + t`` (T > 0, the same for every
joint, so the order of confidences is kept and the file keeps its per-joint form: ``a_j T``, ``b_j T + t``, or
the agreement stage's weights scaled by T and its constant shifted by t), is chosen on a grid to minimise the
*worst* set's expected calibration error (ties: the lower mean), each ``--data`` directory one set, each
scored on the same fixed subset ``courtside eval pose DIR --max-samples N`` scores. A pooled fit is right on
average over the sets it saw; the minimax choice bounds how wrong it is on any one of them.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from perception.pose.calibration import (
    AgreementCalibration,
    ConfidenceCalibration,
    correct_joints,
    reported_confidence,
)

__all__ = ["CalSet", "fast_ece", "set_confidence", "set_ece", "with_global_map", "choose_global_map", "load_sets", "fit_minimax"]

SCALES = np.geomspace(0.4, 2.5, 17)
SHIFTS = np.linspace(-2.0, 2.0, 21)


@dataclass
class CalSet:
    """One set's fixed inputs of the calibration: raw confidences, correctness, the plausibility scale of
    each player's confidences (``reported_confidence``) and the fitted joints' 2D disagreement."""

    name: str
    raw: np.ndarray  # (S, 15) raw network confidences
    correct: np.ndarray  # (S, 15) bool
    factor: np.ndarray  # (S,) the plausibility flag's scale of the player's confidences
    disagreement: np.ndarray | None = None  # (S, 15) person heights (inf: no 2D), for the agreement stage


def set_confidence(cal: ConfidenceCalibration, s: CalSet) -> np.ndarray:
    """(S, 15) the confidences the live stage reports for the set's fitted joints under ``cal``."""
    conf = cal.apply(s.raw)
    if cal.agreement is not None:
        conf = cal.agreement.apply(conf, s.disagreement)
    return conf * s.factor[:, None]


def fast_ece(conf: np.ndarray, correct: np.ndarray, bins: int = 10) -> float:
    """``expected_calibration_error`` by bin sums (without its rounding of each bin's means to 4 decimals)."""
    c = np.asarray(conf, np.float64).ravel()
    if not c.size:
        return 0.0
    idx = np.clip((c * bins).astype(np.int64), 0, bins - 1)
    sc = np.bincount(idx, weights=c, minlength=bins)
    sy = np.bincount(idx, weights=np.asarray(correct, np.float64).ravel(), minlength=bins)
    return float(np.abs(sy - sc).sum() / c.size)


def set_ece(cal: ConfidenceCalibration, s: CalSet) -> float:
    return fast_ece(set_confidence(cal, s), s.correct)


def with_global_map(cal: ConfidenceCalibration, scale: float, shift: float) -> ConfidenceCalibration:
    """``cal`` with its output logit z mapped to ``scale * z + shift`` (scale > 0)."""
    if cal.agreement is None:
        return dataclasses.replace(cal, a=cal.a * scale, b=cal.b * scale + shift, meta=dict(cal.meta))
    w = cal.agreement.w * scale
    w[:, 3] += shift
    return dataclasses.replace(cal, meta=dict(cal.meta), agreement=AgreementCalibration(w))


def _score(cal: ConfidenceCalibration, sets: list[CalSet]) -> tuple[float, float]:
    e = [set_ece(cal, s) for s in sets]
    return max(e), float(np.mean(e))


def choose_global_map(cal: ConfidenceCalibration, sets: list[CalSet], scales: np.ndarray = SCALES,
                      shifts: np.ndarray = SHIFTS) -> tuple[float, float]:
    """The (scale, shift) of ``with_global_map`` with the lowest worst-set ECE over the grid, then over a
    grid about three times finer around it (ties: the lower mean ECE; the identity wins an exact tie)."""
    best = (_score(cal, sets), 1.0, 0.0)
    for _ in range(2):
        for T in scales:
            for t in shifts:
                sc = _score(with_global_map(cal, float(T), float(t)), sets)
                if sc < best[0]:
                    best = (sc, float(T), float(t))
        dT, dt = np.log(scales[1] / scales[0]), shifts[1] - shifts[0]
        scales = best[1] * np.exp(np.linspace(-dT, dT, 7))
        shifts = best[2] + np.linspace(-dt, dt, 7)
    return best[1], best[2]


def load_sets(model_path: str, dirs: list[str], max_samples: int, threshold_mm: float = 50.0):
    """The estimator (raw confidences) and each directory's ``(CalSet, fitted joints, samples)``, each
    directory cut to the fixed subset of ``eval pose --max-samples`` (``default_rng(0)``; 0: all)."""
    from perception.pose.calibration import _estimate
    from perception.pose.config import PoseConfig
    from perception.pose.estimator import PoseEstimator
    from perception.pose.model import PoseModel
    from perception.pose.pose2d_consistency import disagreement_2d
    from perception.pose.samples import load_samples

    cfg = PoseConfig()
    model = PoseModel.load(model_path)
    model.calibration = None  # fit on the raw confidences
    out, est = [], None
    for d in dirs:
        data = load_samples(d, cfg)
        if max_samples and len(data) > max_samples:
            data = data.subset(np.sort(np.random.default_rng(0).choice(len(data), max_samples, replace=False)))
        est = PoseEstimator(cfg, data.rig, model)
        raw, conf = _estimate(est, [data.player_points(i) for i in range(len(data))], data)
        pred = est.fit_samples(raw, conf, data.player_keys(), data.frame_ids)
        factor = reported_confidence(est, pred, np.ones_like(conf), data.boxes)[:, 0]
        dis = disagreement_2d(pred, data.pose2d, data.rig.cameras, data.boxes)
        out.append((CalSet(Path(d).name, conf, correct_joints(pred, data.joints, threshold_mm), factor, dis), pred, data))
    return est, out


def fit_minimax(model_path: str, dirs: list[str], max_samples: int, threshold_mm: float, agreement: bool,
                meta: dict) -> tuple[ConfidenceCalibration, dict]:
    """The pooled fit on every set, then the global map with the lowest worst-set ECE; returns the
    calibration and a report (per-set ECE uncalibrated, pooled and chosen)."""
    from perception.pose.calibration import fit_agreement, fit_platt

    _, loaded = load_sets(model_path, dirs, max_samples, threshold_mm)
    sets = [s for s, _, _ in loaded]
    raw = np.concatenate([s.raw for s in sets])
    correct = np.concatenate([s.correct for s in sets])
    cal = fit_platt(raw, correct, threshold_mm, meta)
    if agreement:
        cal.agreement = fit_agreement(cal.apply(raw), np.concatenate([s.disagreement for s in sets]), correct)
    scale, shift = choose_global_map(cal, sets)
    chosen = with_global_map(cal, scale, shift)
    ident = ConfidenceCalibration(np.ones(len(cal.a)), np.zeros(len(cal.b)), threshold_mm)
    rows = {s.name: {"samples": len(s.raw), "accuracy": round(float(s.correct.mean()), 4),
                     "ece_uncalibrated": round(set_ece(ident, s), 4), "ece_pooled": round(set_ece(cal, s), 4),
                     "ece": round(set_ece(chosen, s), 4),
                     "mean_confidence": round(float(set_confidence(chosen, s).mean()), 4)} for s in sets}
    chosen.meta.update({"objective": "minimax", "global_scale": round(scale, 6), "global_shift": round(shift, 6),
                        "worst_ece": max(r["ece"] for r in rows.values())})
    return chosen, {"sets": rows, "samples": int(len(raw)), "accuracy": round(float(correct.mean()), 4),
                    "worst_ece_pooled": max(r["ece_pooled"] for r in rows.values()),
                    "worst_ece": chosen.meta["worst_ece"]}
