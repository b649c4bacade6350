"""A per-joint map of the evidence stage's logit, fitted under leave-one-subject-out (``train calibration
--objective evidence --joint-map MODE --subjects ...``).

The evidence stage (`perception.pose.calibration_evidence`) is one logistic model for every joint; its per-joint
offsets are fitted on the subjects it sees, so a joint whose accuracy varies from subject to subject (a pelvis or
a face unlike the training bodies) is as confident for a new subject as for the ones it has seen. The map
``z -> s_j z + t_j`` (``s_j > 0``: a per-joint temperature, ``t_j``: a per-joint shift, 0 for ``temperature``)
is fitted on *out-of-subject* logits: each subject's sets scored by the Platt map and the stage refitted without
that subject (`out_of_subject_logits`), so the fit sees how far a joint's confidence misses on a subject it has
not seen, not one subject's level. The objective (``--joint-objective``) is the weighted log-loss of the reported
confidence (the stage's output times the plausibility flag's scale) over all those sets (``pooled``), or the
worst subject's expected calibration error of the joint (``worst-subject``, ten bins, each subject's sets weighted
as in the stage's fit: a map that hedges between subjects that disagree; the log-loss would follow the subject
hardest to predict, not the one worst calibrated). A small ridge pulls ``(log s_j, t_j)`` toward the identity.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from perception.skeleton import NUM_JOINTS

__all__ = ["JOINT_MAPS", "JOINT_OBJECTIVES", "OutOfSubject", "out_of_subject_logits", "fit_joint_map"]

JOINT_MAPS = ("temperature", "temperature-shift")
JOINT_OBJECTIVES = ("pooled", "worst-subject")
RIDGE = 1e-3


@dataclass
class OutOfSubject:
    """One set's out-of-subject logits and what the map's fit needs with them."""

    subject: str
    z: np.ndarray  # (S, 15) the stage's logit, fitted without the subject
    placed: np.ndarray  # (S, 15) bool: the first stage's confidence > 0
    correct: np.ndarray  # (S, 15) bool
    factor: np.ndarray  # (S,) the plausibility flag's scale
    weight: float  # the set's weight in the stage's fit


def out_of_subject_logits(
    subjects: list[str],
    fit_without: Callable[[list[int]], Callable[[int], tuple[np.ndarray, np.ndarray]]],
    weights: list[float],
    correct: list[np.ndarray],
    factors: list[np.ndarray],
) -> list[OutOfSubject]:
    """Per set, its logits under a fit without its subject: ``fit_without(keep)`` fits on the sets ``keep`` and
    returns a scorer ``k -> (z, placed)`` of set ``k``. Needs two subjects or more."""
    out: list[OutOfSubject | None] = [None] * len(subjects)
    for g in dict.fromkeys(subjects):
        keep = [i for i, s in enumerate(subjects) if s != g]
        score = fit_without(keep)
        for k, s in enumerate(subjects):
            if s == g:
                z, placed = score(k)
                out[k] = OutOfSubject(
                    g, z, placed, np.asarray(correct[k], bool), np.asarray(factors[k]), weights[k]
                )
    return [o for o in out if o is not None]


def _sigmoid(x: np.ndarray) -> np.ndarray:
    return 0.5 * (1.0 + np.tanh(0.5 * x))


def _joint_rows(sets: list[OutOfSubject], j: int) -> dict[str, tuple[np.ndarray, ...]]:
    """Per subject: joint ``j``'s placed (z, y, factor, weight) rows, each set weighing its ``weight`` in all."""
    rows: dict[str, list[tuple[np.ndarray, ...]]] = {}
    for s in sets:
        m = s.placed[:, j]
        if not m.any():
            continue
        f = np.clip(np.asarray(s.factor, np.float64)[m], 1e-3, 1.0)
        rows.setdefault(s.subject, []).append(
            (s.z[m, j], s.correct[m, j].astype(np.float64), f, np.full(int(m.sum()), s.weight / m.sum()))
        )
    return {g: tuple(np.concatenate(c) for c in zip(*r, strict=True)) for g, r in rows.items()}


def _nll(p: np.ndarray, rows: tuple[np.ndarray, ...]) -> float:
    z, y, f, w = rows
    q = np.clip(f * _sigmoid(np.exp(p[0]) * z + p[1]), 1e-9, 1.0 - 1e-9)
    return float((w * -(y * np.log(q) + (1.0 - y) * np.log1p(-q))).sum() / w.sum())


def _ece(p: np.ndarray, rows: tuple[np.ndarray, ...], bins: int = 10) -> float:
    """The weighted expected calibration error of the reported confidence under the map ``p`` (log scale, shift)."""
    z, y, f, w = rows
    c = f * _sigmoid(np.exp(p[0]) * z + p[1])
    idx = np.clip((c * bins).astype(np.int64), 0, bins - 1)
    gap = np.bincount(idx, weights=w * (y - c), minlength=bins)
    return float(np.abs(gap).sum() / w.sum())


def _fit_one(per: dict[str, tuple[np.ndarray, ...]], mode: str, objective: str) -> tuple[float, float]:
    """One joint's (scale, shift) by Nelder-Mead on (log scale, shift)."""
    from scipy.optimize import minimize

    pooled = tuple(np.concatenate(c) for c in zip(*per.values(), strict=True))

    def loss(x: np.ndarray) -> float:
        p = (x[0], x[1] if mode == "temperature-shift" else 0.0)
        data = _nll(p, pooled) if objective == "pooled" else max(_ece(p, r) for r in per.values())
        return data + RIDGE * (p[0] ** 2 + p[1] ** 2)

    x0 = np.zeros(2 if mode == "temperature-shift" else 1)
    res = minimize(loss, x0, method="Nelder-Mead", options={"xatol": 1e-4, "fatol": 1e-7, "maxiter": 400})
    return float(np.exp(res.x[0])), float(res.x[1]) if mode == "temperature-shift" else 0.0


def fit_joint_map(sets: list[OutOfSubject], mode: str, objective: str) -> tuple[np.ndarray, np.ndarray]:
    """(15,) scales and (15,) shifts of the per-joint map on out-of-subject logits (a joint no set placed, or one
    always or never correct: the identity)."""
    if mode not in JOINT_MAPS or objective not in JOINT_OBJECTIVES:
        raise ValueError(
            f"joint map {mode!r} / objective {objective!r}: known {JOINT_MAPS} / {JOINT_OBJECTIVES}"
        )
    scale, shift = np.ones(NUM_JOINTS), np.zeros(NUM_JOINTS)
    for j in range(NUM_JOINTS):
        per = _joint_rows(sets, j)
        if not per:
            continue
        y = np.concatenate([r[1] for r in per.values()])
        if 0.0 < y.mean() < 1.0:
            scale[j], shift[j] = _fit_one(per, mode, objective)
    return scale, shift
