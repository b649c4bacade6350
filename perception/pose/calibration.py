"""Per-joint confidence calibration: reliability diagram, expected calibration error, and a fitted map —
and the ``courtside train calibration`` command.

A joint is *correct* when its 3D error (the reported, bone-fitted joint against the ground truth) is at
most ``threshold_mm`` (50 mm unless stated); a joint that could not be placed is wrong. A calibrated
confidence c means "about c of the joints reported with confidence c are correct".

The map (``ConfidenceCalibration``) is Platt scaling on the logit of the network's raw confidence
(``1 - H_j / ln(R^3)``), one (a, b) pair per joint: ``p = sigmoid(a_j * logit(c) + b_j)``, with
``a_j > 0`` so the order of confidences is kept and the map can be inverted exactly (the bone fit's
mobility is computed from the raw confidence, so calibrating never moves a joint). It is fitted on
training/validation sequences only and stored beside its checkpoint as ``<checkpoint>.calibration.json``;
`perception.pose.model.PoseModel.load` reads it (found by that file name; the file's ``checkpoint`` entry,
the base name of the ``--model`` it was fitted on, is a record only and nothing matches on it).

An optional second stage (``AgreementCalibration``, the file's ``"agreement"`` entry) rescales the
calibrated confidence c of each bone-fitted joint by how far it projects from the 2D joints that saw it
(``perception.pose.pose2d_consistency.disagreement_2d``, d in person heights; a feature that does not
depend on the motion the network was trained on): ``p = sigmoid(al_j logit(c) + be_j + ga_j log(d + 0.01)
+ de_j [no 2D])`` (``log(d + 0.01)`` counted as 0 where no view has the joint), one set per joint.

Another optional stage (``EvidenceCalibration``, the file's ``"evidence"`` entry, used instead of the agreement
stage; `perception.pose.calibration_evidence`) is a logistic model over per-joint evidence after the bone fit,
fitted by ``--objective evidence`` (`perception.pose.calibration_evidence_fit`).

Expected calibration error (ECE): confidences in ``bins`` equal-width bins over [0, 1];
``sum_b n_b / N * |accuracy_b - mean confidence_b|`` over every joint of every sample.

    courtside train calibration --model perception/pose/weights/fast.pt --data VAL1 VAL2 --json
"""

from __future__ import annotations

import argparse
import json
import sys
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from perception.errors import SensorFileError
from perception.pose.calibration_evidence import FEATURES, EvidenceCalibration
from perception.skeleton import JOINT_NAMES, NUM_JOINTS

__all__ = ["AgreementCalibration", "ConfidenceCalibration", "correct_joints", "reliability", "expected_calibration_error",
           "fit_platt", "calibration_path", "load_calibration", "add_arguments", "run"]

_EPS = 1e-6
SUFFIX = ".calibration.json"


def _logit(c: np.ndarray) -> np.ndarray:
    c = np.clip(np.asarray(c, np.float64), _EPS, 1.0 - _EPS)
    return np.log(c) - np.log1p(-c)


def _sigmoid(x: np.ndarray) -> np.ndarray:
    return 0.5 * (1.0 + np.tanh(0.5 * np.asarray(x, np.float64)))


def agreement_features(conf: np.ndarray, disagreement: np.ndarray) -> np.ndarray:
    """(..., 15, 4) features of the second stage: logit(c), log(d + 0.01) (0 with no 2D), [no 2D], 1."""
    c = np.asarray(conf, np.float64)
    d = np.asarray(disagreement, np.float64)
    none = ~np.isfinite(d)
    logd = np.where(none, 0.0, np.log(np.where(none, 1.0, d) + 0.01))
    return np.stack([_logit(c), logd, none.astype(np.float64), np.ones_like(c)], axis=-1)


@dataclass
class AgreementCalibration:
    """The second stage: per-joint logistic map of (calibrated confidence, 2D disagreement)."""

    w: np.ndarray  # (15, 4) weights of ``agreement_features``

    def apply(self, conf: np.ndarray, disagreement: np.ndarray) -> np.ndarray:
        """(..., 15) confidences of the fitted joints; a confidence of 0 (unplaced) stays 0."""
        c = np.asarray(conf, np.float64)
        out = _sigmoid((agreement_features(c, disagreement) * self.w).sum(-1))
        return np.where(c <= 0.0, 0.0, out)

    def to_json(self) -> dict:
        return {"kind": "logistic-logit-log2d-per-joint", "w": [[round(float(x), 6) for x in r] for r in self.w]}

    @classmethod
    def from_json(cls, d: dict, path: Path | None = None) -> AgreementCalibration:
        try:
            w = np.asarray(d["w"], np.float64)
        except (KeyError, TypeError, ValueError) as exc:
            raise SensorFileError(path or "calibration", f"'agreement' needs a 'w' list ({exc})") from None
        if w.shape != (NUM_JOINTS, 4) or not np.isfinite(w).all() or not (w[:, 0] > 0).all():
            raise SensorFileError(path or "calibration", f"'agreement.w' must be {NUM_JOINTS} rows of 4 finite "
                                  "numbers, the first > 0")
        return cls(w)


@dataclass
class ConfidenceCalibration:
    """Per-joint Platt scaling of raw confidences (see the module docstring)."""

    a: np.ndarray  # (15,) slopes on logit(raw), > 0
    b: np.ndarray  # (15,) offsets
    threshold_mm: float = 50.0
    meta: dict = field(default_factory=dict)  # what it was fitted on
    agreement: AgreementCalibration | None = None  # the optional second stage
    # the optional evidence stage (`perception.pose.calibration_evidence`; used instead of ``agreement``)
    evidence: EvidenceCalibration | None = None

    def apply(self, raw: np.ndarray) -> np.ndarray:
        """(..., 15) calibrated confidences of raw ones; a raw 0 stays 0 (an unplaced joint)."""
        raw = np.asarray(raw, np.float64)
        out = _sigmoid(self.a * _logit(raw) + self.b)
        return np.where(raw <= 0.0, 0.0, out)

    def invert(self, calibrated: np.ndarray) -> np.ndarray:
        """(..., 15) raw confidences of calibrated ones (``apply``'s inverse)."""
        p = np.asarray(calibrated, np.float64)
        out = _sigmoid((_logit(p) - self.b) / self.a)
        return np.where(p <= 0.0, 0.0, out)

    def to_json(self) -> dict:
        out = {"kind": "platt-logit-per-joint", "threshold_mm": self.threshold_mm,
               "a": [round(float(v), 6) for v in self.a], "b": [round(float(v), 6) for v in self.b], **self.meta}
        if self.agreement is not None:
            out["agreement"] = self.agreement.to_json()
        if self.evidence is not None:
            out["evidence"] = self.evidence.to_json()
        return out

    @classmethod
    def from_json(cls, d: dict, path: Path | None = None) -> ConfidenceCalibration:
        try:
            a = np.asarray(d["a"], np.float64)
            b = np.asarray(d["b"], np.float64)
        except (KeyError, TypeError, ValueError) as exc:
            raise SensorFileError(path or "calibration", f"needs 'a' and 'b' lists of numbers ({exc})") from None
        if a.shape != (NUM_JOINTS,) or b.shape != (NUM_JOINTS,) or not (a > 0).all() or not np.isfinite(b).all():
            raise SensorFileError(path or "calibration",
                                  f"'a' and 'b' must be {NUM_JOINTS} finite numbers each, every 'a' > 0")
        meta = {k: v for k, v in d.items() if k not in ("a", "b", "kind", "threshold_mm", "agreement", "evidence")}
        agree, evid = d.get("agreement"), d.get("evidence")
        for key, v in (("agreement", agree), ("evidence", evid)):
            if v is not None and not isinstance(v, dict):
                raise SensorFileError(path or "calibration", f"'{key}' must be an object")
        return cls(a, b, float(d.get("threshold_mm", 50.0)), meta,
                   None if agree is None else AgreementCalibration.from_json(agree, path),
                   None if evid is None else EvidenceCalibration.from_json(evid, path))


def calibration_path(checkpoint: str | Path) -> Path:
    """``weights/fast.pt`` -> ``weights/fast.calibration.json``."""
    p = Path(checkpoint)
    return p.with_name(p.stem + SUFFIX)


def load_calibration(checkpoint: str | Path) -> ConfidenceCalibration | None:
    """The calibration stored beside a checkpoint, or None when there is none.

    Raises:
        SensorFileError: the file exists but is not valid JSON or not a calibration.
    """
    path = calibration_path(checkpoint)
    if not path.exists():
        return None
    try:
        d = json.loads(path.read_text())
    except (OSError, ValueError) as exc:
        raise SensorFileError(path, f"not readable JSON ({exc})") from None
    if not isinstance(d, dict):
        raise SensorFileError(path, "must hold a JSON object")
    return ConfidenceCalibration.from_json(d, path)


def correct_joints(pred: np.ndarray, gt: np.ndarray, threshold_mm: float) -> np.ndarray:
    """(S, 15) bool: joint error <= threshold (metres in, mm threshold); an unplaced (NaN) joint is wrong."""
    err = np.linalg.norm(np.asarray(pred, np.float64) - np.asarray(gt, np.float64), axis=-1) * 1000.0
    return np.where(np.isfinite(err), err <= threshold_mm, False)


def reliability(conf: np.ndarray, correct: np.ndarray, bins: int = 10) -> list[dict]:
    """Reliability diagram: per equal-width confidence bin its count, mean confidence and accuracy."""
    c = np.asarray(conf, np.float64).ravel()
    y = np.asarray(correct, bool).ravel()
    idx = np.clip((c * bins).astype(int), 0, bins - 1)
    rows = []
    for k in range(bins):
        m = idx == k
        n = int(m.sum())
        rows.append({"lo": k / bins, "hi": (k + 1) / bins, "count": n,
                     "confidence": round(float(c[m].mean()), 4) if n else None,
                     "accuracy": round(float(y[m].mean()), 4) if n else None})
    return rows


def expected_calibration_error(conf: np.ndarray, correct: np.ndarray, bins: int = 10) -> float:
    """ECE over all joints (see the module docstring); 0.0 for no joints."""
    rows = reliability(conf, correct, bins)
    total = sum(r["count"] for r in rows)
    if not total:
        return 0.0
    return float(sum(r["count"] / total * abs(r["accuracy"] - r["confidence"]) for r in rows if r["count"]))


def per_joint_calibration(conf: np.ndarray, correct: np.ndarray, bins: int = 10) -> dict[str, dict]:
    """Per joint name: accuracy, mean confidence and ECE of (S, 15) confidences against (S, 15) correctness (a
    joint convention unlike the training labels shows as one joint's accuracy far below its confidence)."""
    c, y = np.asarray(conf, np.float64), np.asarray(correct, bool)
    out = {}
    for j, name in enumerate(JOINT_NAMES):
        n = c[:, j].size
        out[name] = {"accuracy": round(float(y[:, j].mean()), 4) if n else 0.0,
                     "mean_confidence": round(float(c[:, j].mean()), 4) if n else 0.0,
                     "ece": round(expected_calibration_error(c[:, j], y[:, j], bins), 4)}
    return out


def _nll(X: np.ndarray, y: np.ndarray, w: np.ndarray, prior: np.ndarray, l2: float,
         offset: np.ndarray | float) -> float:
    """The penalised log-loss of ``fit_logistic``."""
    z = X @ w + offset
    return float((np.logaddexp(0.0, z) - y * z).mean() + 0.5 * l2 * np.sum((w - prior) ** 2))


def fit_logistic(X: np.ndarray, y: np.ndarray, prior: np.ndarray, iters: int = 100, l2: float = 1e-3,
                 offset: np.ndarray | float = 0.0) -> np.ndarray:
    """Logistic regression y ~ sigmoid(X w + offset) by damped Newton (each step halved until the penalised
    log-loss falls, so a fit far from its start cannot run away), X (n, k), a small ridge towards ``prior``."""
    w = np.array(prior, np.float64)
    k = X.shape[1]
    loss = _nll(X, y, w, prior, l2, offset)
    for _ in range(iters):
        p = _sigmoid(X @ w + offset)
        g = X.T @ (p - y) / len(y) + l2 * (w - prior)
        H = (X * (p * (1 - p))[:, None]).T @ X / len(y) + l2 * np.eye(k)
        step = np.linalg.solve(H, g)
        t = 1.0
        while t > 1e-6 and _nll(X, y, w - t * step, prior, l2, offset) > loss:
            t *= 0.5
        w = w - t * step
        loss = _nll(X, y, w, prior, l2, offset)
        if np.abs(t * step).max() < 1e-9:
            break
    return w


def fit_agreement(conf: np.ndarray, disagreement: np.ndarray, correct: np.ndarray) -> AgreementCalibration:
    """The second stage fitted per joint on (S, 15) calibrated confidences, 2D disagreements and
    correctness (joints with confidence 0 left out; a joint with too few samples keeps the identity)."""
    F = agreement_features(conf, disagreement)
    prior = np.array([1.0, 0.0, 0.0, 0.0])
    w = np.tile(prior, (NUM_JOINTS, 1))
    for j in range(NUM_JOINTS):
        m = np.asarray(conf)[:, j] > 0
        y = np.asarray(correct, np.float64)[m, j]
        if m.sum() >= 50 and 0 < y.mean() < 1:
            w[j] = fit_logistic(F[m, j], y, prior)
            if w[j, 0] < 1e-3:  # the order of confidences is kept: the slope on logit(c) stays positive
                w[j, 0] = 1e-3
                w[j, 1:] = fit_logistic(F[m, j, 1:], y, prior[1:], offset=1e-3 * F[m, j, 0])
    return AgreementCalibration(w)


def fit_platt(raw: np.ndarray, correct: np.ndarray, threshold_mm: float, meta: dict | None = None
              ) -> ConfidenceCalibration:
    """Per-joint Platt scaling of (S, 15) raw confidences onto (S, 15) correctness; joints with raw
    confidence 0 (unplaced) are left out of the fit (they stay 0)."""
    raw = np.asarray(raw, np.float64)
    correct = np.asarray(correct, np.float64)
    a, b = np.ones(NUM_JOINTS), np.zeros(NUM_JOINTS)
    for j in range(NUM_JOINTS):
        m = raw[:, j] > 0
        if m.sum() >= 20 and 0 < correct[m, j].mean() < 1:
            x = _logit(raw[m, j])
            w = fit_logistic(np.stack([x, np.ones_like(x)], axis=1), correct[m, j], np.array([1.0, 0.0]))
            a[j], b[j] = max(float(w[0]), 1e-3), float(w[1])
    return ConfidenceCalibration(a, b, threshold_mm, dict(meta or {}))


def reported_confidence(est, pred: np.ndarray, conf: np.ndarray, boxes: np.ndarray) -> np.ndarray:
    """The confidences the live stage reports for fitted poses: ``conf`` after the plausibility flag's
    scaling (`PoseEstimator.flag_implausible`, on a copy)."""
    from perception.types import PoseState

    c = np.array(conf, np.float64, copy=True)
    states = np.full(len(c), int(PoseState.ESTIMATED))
    est.flag_implausible(list(range(len(c))), np.asarray(pred, np.float64), c, states, boxes)
    return c


def calibration_metrics(est, pred: np.ndarray, conf: np.ndarray, gt: np.ndarray, boxes: np.ndarray,
                        threshold_mm: float = 50.0, bins: int = 10, conf_net: np.ndarray | None = None) -> dict:
    """ECE, reliability diagram and per-joint breakdown (`per_joint_calibration`) of the reported confidences
    of one ``eval pose`` row; for a model with
    a calibration, also the ECE its raw (uncalibrated) confidences would have had, and with a 2D-agreement
    or evidence stage the ECE of the first stage alone (``conf_net``: the confidences before that stage)."""
    correct = correct_joints(pred, gt, threshold_mm)
    rep = reported_confidence(est, pred, conf, boxes)
    out = {"threshold_mm": threshold_mm, "bins": bins, "accuracy": round(float(correct.mean()), 4) if correct.size else 0.0,
           "mean_confidence": round(float(rep.mean()), 4) if rep.size else 0.0,
           "ece": round(expected_calibration_error(rep, correct, bins), 4),
           "reliability": reliability(rep, correct, bins),
           "per_joint": per_joint_calibration(rep, correct, bins)}
    cal = getattr(est.model, "calibration", None) if est.model is not None else None
    out["calibrated"] = cal is not None
    if cal is not None:
        first = conf if conf_net is None else conf_net
        raw = reported_confidence(est, pred, cal.invert(first), boxes)
        out["ece_uncalibrated"] = round(expected_calibration_error(raw, correct, bins), 4)
        if cal.agreement is not None or cal.evidence is not None:
            rep1 = reported_confidence(est, pred, first, boxes)
            out["ece_first_stage"] = round(expected_calibration_error(rep1, correct, bins), 4)
    return out


# -- the command ---------------------------------------------------------------------------------
def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--model", required=True, help="the PointVoxel checkpoint to calibrate")
    parser.add_argument("--data", nargs="+", required=True,
                        help="training/validation sequence directories with ground truth (never test sets)")
    parser.add_argument("--threshold-mm", type=float, default=50.0, help="a joint is correct within this error")
    parser.add_argument("--max-samples", type=int, default=0, help="a fixed random subset per run (0: all)")
    parser.add_argument("--agreement", action="store_true",
                        help="also fit the second stage on the fitted joints' 2D disagreement (AgreementCalibration)")
    parser.add_argument("--objective", choices=["pooled", "minimax", "evidence"], default="pooled",
                        help="pooled: one fit on all --data together (default); minimax: that fit, then one global "
                             "logit scale and shift chosen to minimise the worst --data set's ECE, each set cut to "
                             "--max-samples like eval pose (perception.pose.calibration_minimax); evidence: the "
                             "pooled Platt fit, then a logistic stage over per-joint evidence (2D agreement, views, "
                             "bone-fit shift, bone deviation, LiDAR points; perception.pose.calibration_evidence_fit), "
                             "each set cut to --max-samples and weighted equally")
    parser.add_argument("--features", nargs="+", default=None, choices=FEATURES, metavar="FEATURE",
                        help="--objective evidence: the features of the stage (default: "
                             "perception.pose.calibration_evidence_fit.DEFAULT_FEATURES; one of "
                             + ", ".join(FEATURES) + ")")
    parser.add_argument("--set-weights", nargs="+", type=float, default=None, metavar="W",
                        help="--objective evidence: one weight per --data set in the evidence stage's fit (default: "
                             "1 each; every set then weighs the same)")
    parser.add_argument("--subjects", nargs="+", default=None, metavar="NAME",
                        help="--objective evidence: one subject (or source) name per --data set; the report adds "
                             "leave-one-subject-out ECE, per set and per joint (every set of a subject left out of "
                             "both stages' fits together)")
    parser.add_argument("--joint-map", choices=["temperature", "temperature-shift"], default=None,
                        help="--objective evidence with --subjects: a per-joint temperature (and shift) of the stage's "
                             "logit fitted on leave-one-subject-out logits (perception.pose.calibration_joint; "
                             "default: none)")
    parser.add_argument("--joint-objective", choices=["pooled", "worst-subject"], default="pooled",
                        help="--joint-map: minimise the log-loss over all subjects' sets (pooled, default) or the "
                             "worst subject's ECE of the joint (worst-subject)")
    parser.add_argument("--cache", default=None,
                        help="--objective evidence: a directory for each set's extracted evidence (refits skip the "
                             "network; keyed by checkpoint contents, set directory and --max-samples)")
    parser.add_argument("--out", default=None, help="output JSON (default: beside the checkpoint, "
                        "<name>.calibration.json)")
    parser.add_argument("--json", action="store_true", help="print the result as JSON on stdout")


def _raw_predictions(model_path: str, data_dirs: list[str], max_samples: int):
    """Bone-fitted joints, raw confidences and ground truth of the model on the sequences."""
    from perception.pose.config import PoseConfig
    from perception.pose.estimator import PoseEstimator
    from perception.pose.model import PoseModel
    from perception.pose.samples import concat_samples, load_samples

    cfg = PoseConfig()
    data = concat_samples([load_samples(d, cfg) for d in data_dirs])
    if max_samples and len(data) > max_samples:
        data = data.subset(np.sort(np.random.default_rng(0).choice(len(data), max_samples, replace=False)))
    model = PoseModel.load(model_path)
    model.calibration = None  # fit on the raw confidences
    est = PoseEstimator(cfg, data.rig, model)
    points = [data.player_points(i) for i in range(len(data))]
    raw, conf = _estimate(est, points, data)
    pred = est.fit_samples(raw, conf, data.player_keys(), data.frame_ids)
    return est, pred, conf, data


def _estimate(est, points: list[np.ndarray], data, batches: int = 16) -> tuple[np.ndarray, np.ndarray]:
    """``est.estimate`` of every player, in chunks of ``batches`` whole network batches (the same batches
    as one call, so the same result) with progress on stderr."""
    from perception.progress import progress

    chunk = max(1, batches) * max(1, int(est.config.batch_size))
    raws, confs = [], []
    with progress(total=len(points), desc="train calibration: estimate", unit="player") as bar:
        for s in range(0, len(points), chunk):
            r, c = est.estimate(points[s:s + chunk], data.centres[s:s + chunk], data.pose2d[s:s + chunk],
                                data.boxes[s:s + chunk])
            raws.append(r)
            confs.append(c)
            bar.update(len(r))
    if not raws:
        return est.estimate(points, data.centres, data.pose2d, data.boxes)
    return np.concatenate(raws), np.concatenate(confs)


def run(args: argparse.Namespace) -> int:
    import torch

    from perception.errors import ConfigError

    if not 0 < args.threshold_mm < 1000:
        raise ConfigError("--threshold-mm", f"must be in (0, 1000), got {args.threshold_mm}")
    torch.set_num_threads(1)
    if getattr(args, "joint_map", None) is not None and (getattr(args, "objective", "pooled") != "evidence"
                                                         or getattr(args, "subjects", None) is None):
        raise ConfigError("--joint-map", "is fitted under leave-one-subject-out: needs --objective evidence and "
                          "--subjects")
    if getattr(args, "set_weights", None) is not None and getattr(args, "objective", "pooled") != "evidence":
        raise ConfigError("--set-weights", "weights the evidence stage's sets: needs --objective evidence")
    if getattr(args, "subjects", None) is not None and getattr(args, "objective", "pooled") != "evidence":
        raise ConfigError("--subjects", "names the evidence stage's sets' subjects: needs --objective evidence")
    if getattr(args, "objective", "pooled") == "minimax":
        return _run_minimax(args)
    if getattr(args, "objective", "pooled") == "evidence":
        from perception.pose.calibration_evidence_fit import run_evidence

        return run_evidence(args)
    est, pred, conf, data = _raw_predictions(args.model, args.data, args.max_samples)
    correct = correct_joints(pred, data.joints, args.threshold_mm)
    cal = fit_platt(conf, correct, args.threshold_mm,
                    {"checkpoint": Path(args.model).name, "fitted_on": [Path(d).name for d in args.data],
                     "samples": int(len(data)), "max_samples": args.max_samples})
    final = cal.apply(conf)
    if args.agreement:
        from perception.pose.pose2d_consistency import disagreement_2d

        cal.agreement = fit_agreement(final, disagreement_2d(pred, data.pose2d, data.rig.cameras, data.boxes),
                                      correct)
        est.model.calibration = cal
        final = est.rescale_by_2d(pred, final, data.pose2d, data.boxes)
    out = Path(args.out) if args.out else calibration_path(args.model)
    out.write_text(json.dumps(cal.to_json(), indent=1) + "\n")
    before = expected_calibration_error(reported_confidence(est, pred, conf, data.boxes), correct)
    after = expected_calibration_error(reported_confidence(est, pred, final, data.boxes), correct)
    res = {"model": args.model, "out": str(out), "samples": int(len(data)), "threshold_mm": args.threshold_mm,
           "accuracy": round(float(correct.mean()), 4), "ece_fit_before": round(before, 4),
           "ece_fit_after": round(after, 4), **cal.to_json()}
    print(f"train calibration: {len(data)} players; ECE on the fitting data {before:.3f} -> {after:.3f} "
          f"(correct = within {args.threshold_mm:g} mm: {correct.mean():.3f}) -> {out}", file=sys.stderr)
    if args.json:
        print(json.dumps(res))
    return 0


def _run_minimax(args: argparse.Namespace) -> int:
    """``--objective minimax`` (`perception.pose.calibration_minimax.fit_minimax`)."""
    from perception.pose.calibration_minimax import fit_minimax

    meta = {"checkpoint": Path(args.model).name, "fitted_on": [Path(d).name for d in args.data],
            "max_samples_per_set": args.max_samples}
    cal, rep = fit_minimax(args.model, args.data, args.max_samples, args.threshold_mm, args.agreement, meta)
    out = Path(args.out) if args.out else calibration_path(args.model)
    out.write_text(json.dumps(cal.to_json(), indent=1) + "\n")
    worst = ", ".join(f"{k} {v['ece']:.3f}" for k, v in rep["sets"].items())
    print(f"train calibration: {rep['samples']} players, minimax over {len(rep['sets'])} sets; worst ECE pooled "
          f"{rep['worst_ece_pooled']:.3f} -> {rep['worst_ece']:.3f} ({worst}) -> {out}", file=sys.stderr)
    if args.json:
        print(json.dumps({"model": args.model, "out": str(out), "threshold_mm": args.threshold_mm, **rep,
                          **cal.to_json()}))
    return 0
