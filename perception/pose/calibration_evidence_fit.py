"""``courtside train calibration --objective evidence``: fit the evidence stage (`perception.pose.calibration_evidence`).

Each ``--data`` directory is one set, cut to the fixed subset ``courtside eval pose DIR --max-samples N`` scores
(``default_rng(0)``). Per set, once (cached under ``--cache DIR`` when given): the raw network confidences, the
bone-fitted joints' correctness, the plausibility flag's scale of each player's confidences and every evidence
feature. Then the per-joint Platt map on all sets together (as ``--objective pooled``), and the evidence stage:
a weighted logistic regression (each set the same total weight, a small ridge) over the standardised features
and one offset per joint, on the joints the Platt map leaves above 0. The report gives each set's ECE under the
Platt map alone and with the stage, in sample and left out (the stage refitted without that set: how it does on
a set it has not seen; leave-one-set-out: the Platt map refitted without it too), each set's reliability diagram,
and with ``--subjects`` (one name per set) leave-one-subject-out: the Platt map and the stage refitted without every
set of the set's subject (the honest estimate for a subject no set has shown), per set and per joint.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from perception.pose.calibration import (
    ConfidenceCalibration,
    calibration_path,
    correct_joints,
    fit_platt,
    per_joint_calibration,
    reliability,
    reported_confidence,
)
from perception.pose.calibration_evidence import (
    FEATURES,
    EvidenceCalibration,
    causal_means,
    evidence_features,
    frame_evidence,
)
from perception.skeleton import NUM_JOINTS

__all__ = [
    "DEFAULT_FEATURES",
    "default_features",
    "EvidenceSet",
    "fit_evidence",
    "extract_set",
    "run_evidence",
]

# chosen on the six validation sets by the left-out ECE (the lowest worst set, then mean; docs/bench/history/pose.md,
# "Issue I, session 19 (calibration)"); a camera-only model leaves out log_points (`default_features`)
DEFAULT_FEATURES = (
    "logit_conf",
    "mean_logit_conf",
    "rel_height",
    "reach",
    "pose_spread",
    "log_points",
    "bone_dev",
    "flag_dev",
)
_CONF_FEATURES = ("logit_conf", "mean_logit_conf")
_CACHE_VERSION = 4


def default_features(model_path: str) -> tuple[str, ...]:
    """``DEFAULT_FEATURES``, without ``log_points`` for a model that reads no points (input ``heatmaps``)."""
    from perception.pose.model import PoseModel

    mode = PoseModel.load(model_path).cfg.mode
    return tuple(n for n in DEFAULT_FEATURES if mode != "heatmaps" or n != "log_points")


@dataclass
class EvidenceSet:
    """One set's fixed inputs of the fit (features of every name in ``FEATURES``, conf ones from the raw)."""

    name: str
    raw_conf: np.ndarray  # (S, 15) raw network confidences
    correct: np.ndarray  # (S, 15) bool
    factor: np.ndarray  # (S,) the plausibility flag's scale of the player's confidences
    feats: np.ndarray  # (S, 15, len(FEATURES))


def with_conf(feats: np.ndarray, conf: np.ndarray, names) -> np.ndarray:
    """(S, 15, len(names)) the columns ``names`` of full ``FEATURES`` rows, the confidence ones recomputed
    from ``conf`` (the first stage's output)."""
    fresh = evidence_features(
        conf,
        np.zeros(conf.shape + (3,)),
        np.zeros(conf.shape + (3,)),
        np.zeros((len(conf), 0, NUM_JOINTS, 3)),
        [],
        np.zeros((len(conf), 7)),
        None,
        None,
        None,
        _CONF_FEATURES,
    )
    cols = []
    for n in names:
        cols.append(
            fresh[..., _CONF_FEATURES.index(n)] if n in _CONF_FEATURES else feats[..., FEATURES.index(n)]
        )
    return np.stack(cols, axis=-1)


def _fit_weighted(
    X: np.ndarray, y: np.ndarray, sw: np.ndarray, factor: np.ndarray, l2: np.ndarray
) -> np.ndarray:
    """Weights w of ``P(correct) = factor * sigmoid(X w)`` (the reported confidence: the stage's output times the
    plausibility flag's scale) by weighted maximum likelihood with a ridge ``0.5 l2 w^2`` (L-BFGS; ``sw`` sums to
    1)."""
    from scipy.optimize import minimize

    f = np.clip(np.asarray(factor, np.float64), 1e-3, 1.0)

    def loss(w):
        z = X @ w
        ls = -np.logaddexp(0.0, -z)  # log sigmoid(z)
        s = np.exp(ls)
        q = np.clip(f * s, 1e-12, 1 - 1e-12)
        nll = -(y * (np.log(f) + ls) + (1 - y) * np.log1p(-q))
        dz = np.where(y > 0, -(1 - s), f * s * (1 - s) / (1 - q))
        return float((sw * nll).sum() + 0.5 * (l2 * w * w).sum()), X.T @ (sw * dz) + l2 * w

    res = minimize(
        loss, np.zeros(X.shape[1]), jac=True, method="L-BFGS-B", options={"maxiter": 500, "gtol": 1e-9}
    )
    return res.x


def fit_evidence(
    feats: list[np.ndarray],
    conf: list[np.ndarray],
    correct: list[np.ndarray],
    names,
    factors: list[np.ndarray] | None = None,
    l2: float = 1e-4,
    balance: bool = True,
    set_weights: list[float] | None = None,
) -> EvidenceCalibration:
    """The evidence stage fitted on sets of (S, 15, F) features, (S, 15) first-stage confidences, (S, 15)
    correctness and (S,) plausibility scales (None: 1); each set weighted equally (``balance``; else each joint;
    ``set_weights``: each set's weight times that), joints with confidence 0 left out, a ridge ``l2`` on the
    feature weights (not on the per-joint offsets)."""
    factors = factors if factors is not None else [np.ones(len(c)) for c in conf]
    set_weights = set_weights if set_weights is not None else [1.0] * len(conf)
    Xs, ys, ws, js, fs = [], [], [], [], []
    for f, c, y, fac, sw_set in zip(feats, conf, correct, factors, set_weights, strict=True):
        m = np.asarray(c) > 0
        if not m.any():
            continue
        Xs.append(f[m])
        ys.append(np.asarray(y, np.float64)[m])
        ws.append(np.full(int(m.sum()), float(sw_set) * (1.0 / m.sum() if balance else 1.0)))
        js.append(np.nonzero(m)[1])
        fs.append(np.broadcast_to(np.asarray(fac, np.float64)[:, None], m.shape)[m])
    X, y, sw, j = np.concatenate(Xs), np.concatenate(ys), np.concatenate(ws), np.concatenate(js)
    sw = sw / sw.sum()
    mu = (sw[:, None] * X).sum(0)
    sd = np.sqrt((sw[:, None] * (X - mu) ** 2).sum(0))
    sd = np.where(sd > 1e-9, sd, 1.0)
    onehot = np.eye(NUM_JOINTS)[j]
    pen = np.concatenate([np.full(len(names), l2), np.zeros(NUM_JOINTS)])
    w = _fit_weighted(np.concatenate([(X - mu) / sd, onehot], axis=1), y, sw, np.concatenate(fs), pen)
    return EvidenceCalibration(tuple(names), w[: len(names)], w[len(names) :], mu, sd)


# -- extraction, cached ------------------------------------------------------------------------------
def _cache_file(cache: Path, model_path: str, d: str, max_samples: int, threshold_mm: float) -> Path:
    h = hashlib.sha1(Path(model_path).read_bytes()).hexdigest()[:12]
    meta = Path(d) / "meta.json"
    stamp = (
        f"{Path(d).resolve()}|{meta.stat().st_mtime_ns if meta.exists() else 0}|{max_samples}|{threshold_mm}"
    )
    key = hashlib.sha1(f"{_CACHE_VERSION}|{stamp}|{','.join(FEATURES)}".encode()).hexdigest()[:12]
    return cache / f"{Path(model_path).stem}-{h}-{Path(d).name}-{key}.npz"


def extract_set(
    model_path: str, d: str, max_samples: int, threshold_mm: float, cache: Path | None = None
) -> EvidenceSet:
    """One directory's ``EvidenceSet`` (from ``cache`` when it has it)."""
    from perception.pose.calibration import _estimate
    from perception.pose.config import PoseConfig
    from perception.pose.estimator import PoseEstimator
    from perception.pose.model import PoseModel
    from perception.pose.samples import load_samples

    f = _cache_file(cache, model_path, d, max_samples, threshold_mm) if cache is not None else None
    if f is not None and f.exists():
        z = np.load(f)
        return EvidenceSet(Path(d).name, z["raw_conf"], z["correct"], z["factor"], z["feats"])
    cfg = PoseConfig()
    model = PoseModel.load(model_path)
    model.calibration = None  # the raw confidences
    data = load_samples(d, cfg)
    if max_samples and len(data) > max_samples:
        data = data.subset(np.sort(np.random.default_rng(0).choice(len(data), max_samples, replace=False)))
    est = PoseEstimator(cfg, data.rig, model)
    points = [data.player_points(i) for i in range(len(data))]
    raw, conf = _estimate(est, points, data)
    pred = est.fit_samples(raw, conf, data.player_keys(), data.frame_ids)
    factor = reported_confidence(est, pred, np.ones_like(conf), data.boxes)[:, 0]
    dev = est.deviation(list(range(len(pred))), pred, data.boxes)
    track = causal_means(frame_evidence(raw, pred), data.player_keys(), data.frame_ids)
    feats = evidence_features(conf, raw, pred, data.pose2d, data.rig.cameras, data.boxes, points, dev, track)
    s = EvidenceSet(Path(d).name, conf, correct_joints(pred, data.joints, threshold_mm), factor, feats)
    if f is not None:
        f.parent.mkdir(parents=True, exist_ok=True)
        np.savez_compressed(f, raw_conf=s.raw_conf, correct=s.correct, factor=s.factor, feats=s.feats)
    return s


# -- the fit and its report --------------------------------------------------------------------------
def _ece(conf: np.ndarray, correct: np.ndarray) -> float:
    from perception.pose.calibration_minimax import fast_ece

    return fast_ece(conf, correct)


def _stage_conf(cal: ConfidenceCalibration, s: EvidenceSet, stage: EvidenceCalibration | None) -> np.ndarray:
    """(S, 15) the reported confidences of a set under the Platt map and the stage (None: Platt alone)."""
    c1 = cal.apply(s.raw_conf)
    if stage is not None:
        c1 = stage.apply(c1, with_conf(s.feats, c1, stage.names))
    return c1 * s.factor[:, None]


def _fit_stage(
    cal: ConfidenceCalibration,
    use: list[EvidenceSet],
    names,
    l2: float,
    balance: bool,
    weights: list[float] | None,
) -> EvidenceCalibration:
    """The evidence stage on ``use`` after the Platt map ``cal`` (``weights``: one per set of ``use``)."""
    c1 = [cal.apply(s.raw_conf) for s in use]
    return fit_evidence(
        [with_conf(s.feats, c, names) for s, c in zip(use, c1, strict=True)],
        c1,
        [s.correct for s in use],
        names,
        [s.factor for s in use],
        l2,
        balance,
        weights,
    )


def _platt_of(use: list[EvidenceSet], threshold_mm: float, meta: dict) -> ConfidenceCalibration:
    raw = np.concatenate([s.raw_conf for s in use])
    return fit_platt(raw, np.concatenate([s.correct for s in use]), threshold_mm, meta)


def _fit_pair(
    sets: list[EvidenceSet],
    subjects: list[str] | None,
    names,
    threshold_mm: float,
    fit: tuple[float, bool, list[float]],
    joint: tuple[str, str] | None = None,
    platt: ConfidenceCalibration | None = None,
) -> tuple[ConfidenceCalibration, EvidenceCalibration]:
    """The Platt map (``platt``: kept, else fitted on ``sets``) and the stage on ``sets`` (``fit``: l2, balance, one
    weight per set); with ``joint`` (mode, objective) and two subjects or more, the stage's per-joint map fitted on
    out-of-subject logits (`perception.pose.calibration_joint`)."""
    l2, balance, w = fit
    p = platt if platt is not None else _platt_of(sets, threshold_mm, {})
    stage = _fit_stage(p, sets, names, l2, balance, w)
    if joint is not None and subjects is not None and len(set(subjects)) > 1:
        from perception.pose.calibration_joint import fit_joint_map, out_of_subject_logits

        def fit_without(keep: list[int]):
            pk, sk = _fit_pair([sets[i] for i in keep], None, names, threshold_mm, (l2, balance, [w[i] for i in keep]),
                               None, platt)

            def score(k: int) -> tuple[np.ndarray, np.ndarray]:
                c1 = pk.apply(sets[k].raw_conf)
                return sk.logit(with_conf(sets[k].feats, c1, names)), c1 > 0

            return score

        oos = out_of_subject_logits(subjects, fit_without, w, [s.correct for s in sets], [s.factor for s in sets])
        stage.joint_scale, stage.joint_shift = fit_joint_map(oos, *joint)
    return p, stage


def _loso_subject(
    sets: list[EvidenceSet],
    groups: list[str],
    names,
    threshold_mm: float,
    fit: tuple[float, bool, list[float]],
    joint: tuple[str, str] | None = None,
    subjects: list[str] | None = None,
) -> list[dict]:
    """Per set (in order): its ECE and per-joint calibration with the Platt map and the stage (and its per-joint map,
    ``joint``, on the others' ``subjects``) all refitted without every set of its group (``groups``: one name per
    set; a group with all the sets: no entry)."""
    out: list[dict] = [{} for _ in sets]
    for g in dict.fromkeys(groups):
        keep = [i for i, name in enumerate(groups) if name != g]
        if not keep:
            continue
        sub = None if subjects is None else [subjects[i] for i in keep]
        platt, stage = _fit_pair([sets[i] for i in keep], sub, names, threshold_mm,
                                 (fit[0], fit[1], [fit[2][i] for i in keep]), joint)
        for i, name in enumerate(groups):
            if name == g:
                rep = _stage_conf(platt, sets[i], stage)
                out[i] = {
                    "ece_loso_subject": round(_ece(rep, sets[i].correct), 4),
                    "joints_loso_subject": per_joint_calibration(rep, sets[i].correct),
                }
    return out


def _set_row(
    cal: ConfidenceCalibration,
    sets: list[EvidenceSet],
    k: int,
    names,
    threshold_mm: float,
    fit: tuple[float, bool, list[float]],
    leave_out: bool,
    joint: tuple[tuple[str, str], list[str]] | None = None,
) -> dict:
    """Set ``k``'s report row: in sample and left out of the stage (``fit``: l2, balance, weights; ``joint``: the
    per-joint map and every set's subject, the map refitted too); left out of both is ``fit_all``'s
    (``_loso_subject``, each set its own subject)."""
    l2, balance, w = fit
    s = sets[k]
    rep = _stage_conf(cal, s, cal.evidence)
    row = {
        "samples": len(s.raw_conf),
        "accuracy": round(float(s.correct.mean()), 4),
        "ece_platt": round(_ece(_stage_conf(cal, s, None), s.correct), 4),
        "ece": round(_ece(rep, s.correct), 4),
        "mean_confidence": round(float(rep.mean()), 4),
    }
    if leave_out and len(sets) > 1:
        others = [t for i, t in enumerate(sets) if i != k]
        ow = [x for i, x in enumerate(w) if i != k]
        sub = None if joint is None else [g for i, g in enumerate(joint[1]) if i != k]
        stage = _fit_pair(others, sub, names, threshold_mm, (l2, balance, ow), joint and joint[0], cal)[1]
        row["ece_left_out"] = round(_ece(_stage_conf(cal, s, stage), s.correct), 4)
    row["reliability"] = reliability(rep, s.correct)
    return row


def fit_all(
    sets: list[EvidenceSet],
    names,
    threshold_mm: float,
    meta: dict,
    l2: float = 1e-4,
    leave_out: bool = True,
    balance: bool = True,
    set_weights: list[float] | None = None,
    subjects: list[str] | None = None,
    joint: tuple[str, str] | None = None,
) -> tuple[ConfidenceCalibration, dict]:
    """Platt on all sets, the evidence stage on top (with ``joint``, (mode, objective), and ``subjects``: its
    per-joint map, `perception.pose.calibration_joint`, refitted inside every fit below); the report (per-set ECE in
    sample, left out: the stage refitted without the set, leave-one-set-out: the Platt map and the stage both
    refitted without it, and with ``subjects``, one name per set, leave-one-subject-out: both refitted without
    every set of its subject)."""
    w = list(set_weights) if set_weights is not None else [1.0] * len(sets)
    fit = (l2, balance, w)
    cal = _platt_of(sets, threshold_mm, meta)
    cal.evidence = _fit_pair(sets, subjects, names, threshold_mm, fit, joint)[1]  # the same Platt map, refitted
    jt = None if joint is None or subjects is None else (joint, subjects)
    rows = {s.name: _set_row(cal, sets, k, names, threshold_mm, fit, leave_out, jt) for k, s in enumerate(sets)}
    if leave_out and len(sets) > 1:  # leave-one-set-out: each set its own subject
        for s, extra in zip(sets, _loso_subject(sets, [s.name for s in sets], names, threshold_mm, fit, joint, subjects),
                            strict=True):
            rows[s.name]["ece_loso"] = extra["ece_loso_subject"]
    out = {
        "sets": rows,
        "worst_ece": max(r["ece"] for r in rows.values()),
        "worst_ece_left_out": max((r.get("ece_left_out", 0.0) for r in rows.values()), default=0.0),
        "worst_ece_loso": max((r.get("ece_loso", 0.0) for r in rows.values()), default=0.0),
        "worst_ece_platt": max(r["ece_platt"] for r in rows.values()),
    }
    if subjects is not None:
        for s, extra in zip(
            sets, _loso_subject(sets, subjects, names, threshold_mm, fit, joint, subjects), strict=True
        ):
            rows[s.name].update(extra)
        out["subjects"] = {s.name: g for s, g in zip(sets, subjects, strict=True)}
        out["worst_ece_loso_subject"] = max(r.get("ece_loso_subject", 0.0) for r in rows.values())
    return cal, out


def _set_weights(args: argparse.Namespace) -> list[float] | None:
    """``--set-weights``: None, or one weight > 0 per ``--data`` set (ConfigError otherwise)."""
    from perception.errors import ConfigError

    w = getattr(args, "set_weights", None)
    if w is not None and (len(w) != len(args.data) or not all(x > 0 for x in w)):
        raise ConfigError("--set-weights", f"needs one weight > 0 per --data set ({len(args.data)}), got {w}")
    return None if w is None else [float(x) for x in w]


def _subjects(args: argparse.Namespace) -> list[str] | None:
    """``--subjects``: None, or one name per ``--data`` set naming at least two subjects (ConfigError otherwise)."""
    from perception.errors import ConfigError

    g = getattr(args, "subjects", None)
    if g is None:
        return None
    if len(g) != len(args.data):
        raise ConfigError("--subjects", f"needs one name per --data set ({len(args.data)}), got {len(g)}")
    if len(set(g)) < 2:
        raise ConfigError("--subjects", "needs at least two subjects to leave one out")
    return [str(x) for x in g]


def _summary(rep: dict) -> str:
    """The report's per-set ECEs in one line."""
    per = ", ".join(
        f"{k} {v['ece_platt']:.3f} -> {v['ece']:.3f} (left out {v.get('ece_left_out', v['ece']):.3f}, "
        f"leave-one-set-out {v.get('ece_loso', v['ece']):.3f}"
        + (f", leave-one-subject-out {v['ece_loso_subject']:.3f})" if "ece_loso_subject" in v else ")")
        for k, v in rep["sets"].items()
    )
    return f"ECE Platt -> stage: {per}"


def run_evidence(args: argparse.Namespace) -> int:
    """The command's ``--objective evidence`` (`perception.pose.calibration.run`)."""
    from perception.errors import ConfigError
    from perception.progress import progress

    names = tuple(args.features) if getattr(args, "features", None) else None
    bad = [n for n in names or () if n not in FEATURES]
    if bad:
        raise ConfigError("--features", f"unknown feature(s) {', '.join(bad)}; known: {', '.join(FEATURES)}")
    if getattr(args, "agreement", False):
        raise ConfigError(
            "--agreement", "the evidence stage has the 2D agreement among its features; leave it out"
        )
    for d in args.data:
        if not Path(d).is_dir():
            raise ConfigError("--data", f"{d} is not a directory")
    weights = _set_weights(args)
    subjects = _subjects(args)
    cache = Path(args.cache) if getattr(args, "cache", None) else None
    if cache is not None and cache.exists() and not cache.is_dir():
        raise ConfigError("--cache", f"{cache} exists and is not a directory")
    names = names or default_features(args.model)
    sets = []
    with progress(total=len(args.data), desc="train calibration: sets", unit="set") as bar:
        for d in args.data:
            sets.append(extract_set(args.model, d, args.max_samples, args.threshold_mm, cache))
            bar.update(1)
    meta = {
        "checkpoint": Path(args.model).name,
        "fitted_on": [Path(d).name for d in args.data],
        "max_samples_per_set": args.max_samples,
        "objective": "evidence",
    }
    if weights is not None:
        meta["set_weights"] = list(weights)
    joint = None
    if getattr(args, "joint_map", None) is not None:
        joint = (args.joint_map, getattr(args, "joint_objective", "pooled"))
        meta.update({"subjects": list(subjects or []), "joint_map": joint[0], "joint_objective": joint[1]})
    cal, rep = fit_all(sets, names, args.threshold_mm, meta, set_weights=weights, subjects=subjects, joint=joint)
    out = Path(args.out) if args.out else calibration_path(args.model)
    out.write_text(json.dumps(cal.to_json(), indent=1) + "\n")
    print(f"train calibration: evidence stage on {len(sets)} sets; {_summary(rep)} -> {out}", file=sys.stderr)
    if args.json:
        print(
            json.dumps(
                {
                    "model": args.model,
                    "out": str(out),
                    "threshold_mm": args.threshold_mm,
                    **rep,
                    **cal.to_json(),
                }
            )
        )
    return 0
