"""3D pose accuracy: MPJPE, PA-MPJPE and PCP — and the ``courtside eval pose`` command.

Per player sample (a ground-truth player on the court in one frame, cropped with its ground-truth box;
its 2D poses picked by the simulated detector's id, see `perception.pose.samples`):

- MPJPE: mean over joints of the Euclidean error (mm), world (court) frame, no alignment.
- PA-MPJPE: the same after a similarity Procrustes alignment (rotation, translation, isotropic scale)
  of the prediction onto the ground truth (Umeyama's closed form).
- PCP: a bone (`perception.skeleton.BONES`, 14) is correct when the mean of its two end-point errors is
  at most ``alpha`` (0.5) times its true length; PCP is the share of correct bones.

Rows: each ``--model NAME=CKPT`` (default: every shipped checkpoint, ``perception/pose/weights/*.pt``) and
triangulation (the weights-free baseline). Each row's poses are
fitted to their player's median bone lengths so far, as the live stage does (``pose.bone_fit``,
`perception.pose.bonefit`: samples of each sequence in frame order; ``--no-bone-fit``: the raw estimates).

Body profiles (``--profiles``): every row's poses are fed, in frame order, to
`perception.pose.profile.BodyProfileTracker` per player; its height and median bone lengths are compared
with the same tracker fed the ground-truth joints (so the figure is the error the poses add, not the
estimator's own bias). Use all samples of a sequence (no ``--max-samples``): profiles need history.

    courtside eval pose /tmp/pose/src_test14 --model fused=perception/pose/weights/full.pt --json
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

from perception.pose.config import MIRROR_CHECK_CHOICES, TTA_CHOICES
from perception.skeleton import BONES

__all__ = ["mpjpe", "pa_mpjpe", "pcp", "similarity_procrustes", "pose_metrics", "profile_metrics", "add_arguments", "run"]


def mpjpe(pred: np.ndarray, gt: np.ndarray) -> np.ndarray:
    """Per-sample MPJPE (S,) in the input's units, for (S, J, 3) arrays."""
    return np.linalg.norm(np.asarray(pred) - np.asarray(gt), axis=-1).mean(axis=-1)


def similarity_procrustes(pred: np.ndarray, gt: np.ndarray) -> np.ndarray:
    """``pred`` (J, 3) aligned onto ``gt`` (J, 3) by the best rotation, translation and isotropic scale."""
    mp, mg = pred.mean(0), gt.mean(0)
    x, y = pred - mp, gt - mg
    var = (x**2).sum()
    if var < 1e-12:
        return np.broadcast_to(mg, pred.shape).copy()
    u, s, vt = np.linalg.svd(x.T @ y)
    d = np.sign(np.linalg.det(u @ vt))
    D = np.diag([1.0, 1.0, d])
    R = u @ D @ vt  # x @ R ~ y
    scale = (s * np.diag(D)).sum() / var
    return scale * x @ R + mg


def pa_mpjpe(pred: np.ndarray, gt: np.ndarray) -> np.ndarray:
    """Per-sample PA-MPJPE (S,) for (S, J, 3) arrays."""
    pred, gt = np.asarray(pred, np.float64), np.asarray(gt, np.float64)
    aligned = np.stack([similarity_procrustes(p, g) for p, g in zip(pred, gt, strict=True)]) if len(pred) else pred
    return mpjpe(aligned, gt)


def pcp(pred: np.ndarray, gt: np.ndarray, alpha: float = 0.5) -> float:
    """Share of correct bones over all samples (see the module docstring)."""
    pred, gt = np.asarray(pred), np.asarray(gt)
    p = np.array([b[0] for b in BONES])
    c = np.array([b[1] for b in BONES])
    err = 0.5 * (np.linalg.norm(pred[:, p] - gt[:, p], axis=-1) + np.linalg.norm(pred[:, c] - gt[:, c], axis=-1))
    length = np.linalg.norm(gt[:, c] - gt[:, p], axis=-1)
    return float(np.mean(err <= alpha * length)) if err.size else float("nan")


def pose_metrics(pred: np.ndarray, gt: np.ndarray) -> dict:
    """MPJPE / PA-MPJPE (mm, mean and median) and PCP of predictions in metres."""
    e = mpjpe(pred, gt) * 1000.0
    pa = pa_mpjpe(pred, gt) * 1000.0
    return {"mpjpe_mm": float(np.mean(e)), "mpjpe_median_mm": float(np.median(e)), "pa_mpjpe_mm": float(np.mean(pa)),
            "pcp": pcp(pred, gt), "samples": int(len(e))}


def profile_metrics(pred: np.ndarray, conf: np.ndarray, gt: np.ndarray, player_ids: np.ndarray,
                    frame_ids: np.ndarray, min_frames: int = 5) -> dict:
    """Body-profile error of predicted poses against the profiles of the ground-truth poses.

    Args:
        pred: (S, 15, 3) predicted joints (m).
        conf: (S, 15) their confidences.
        gt: (S, 15, 3) ground-truth joints (m).
        player_ids: (S,) player of each sample.
        frame_ids: (S,) frame of each sample (samples are fed in frame order).
        min_frames: the tracker's publishing threshold.

    Returns:
        ``players`` (published from the ground truth), ``published`` (of those, published from the
        predictions), ``height_mae_mm``, ``height_max_mm``, ``bone_mae_mm`` (over players and bones) and
        ``confidence_mean``; errors are NaN when no profile was published.
    """
    from perception.pose.profile import BodyProfileTracker
    from perception.types import Pose

    est, ref = BodyProfileTracker(min_frames=min_frames), BodyProfileTracker(min_frames=min_frames)
    for i in np.lexsort((np.asarray(player_ids), np.asarray(frame_ids))):
        pid = int(player_ids[i])
        est.update(Pose(pid, np.asarray(pred[i], np.float64), np.asarray(conf[i], np.float64)))
        ref.update(Pose(pid, np.asarray(gt[i], np.float64), np.ones(gt.shape[1])))
    truth, got = ref.estimates(), est.estimates()
    common = sorted(set(truth) & set(got))
    dh = np.array([abs(got[k].height_m - truth[k].height_m) for k in common]) * 1000.0
    db = np.array([np.nanmean(np.abs(got[k].bone_lengths_m - truth[k].bone_lengths_m)) for k in common]) * 1000.0
    nan = float("nan")
    return {"players": len(truth), "published": len(common),
            "height_mae_mm": float(dh.mean()) if len(dh) else nan, "height_max_mm": float(dh.max()) if len(dh) else nan,
            "bone_mae_mm": float(np.nanmean(db)) if len(db) else nan,
            "confidence_mean": float(np.mean([got[k].confidence for k in common])) if common else nan}


def plausibility_metrics(est, raw: np.ndarray, pred: np.ndarray, conf: np.ndarray, gt: np.ndarray,
                         boxes: np.ndarray, max_dev: float = 0.4) -> dict:
    """How often the stage's plausibility flag fires, and how many confident skeletons are still off.

    Each reported (fitted) sample is flagged as the live stage flags a pose with no profile history (the
    nominal body scaled by the box height, `perception.pose.plausibility`). ``confident_off_profile``
    counts the reported skeletons (fitted, after the flag lowered the confidence of implausible ones)
    with mean confidence > 0.5 whose bones are more than ``max_dev`` off the player's *true* bone
    lengths (from the ground truth, which the flag never sees).
    """
    from perception.pose.plausibility import skeleton_deviation
    from perception.types import PoseState

    states = np.full(len(raw), int(PoseState.ESTIMATED))
    c = np.array(conf, np.float64, copy=True)
    est.flag_implausible(list(range(len(raw))), np.asarray(pred, np.float64), c, states, boxes)
    p, q = np.array([b[0] for b in BONES]), np.array([b[1] for b in BONES])
    true_len = np.linalg.norm(gt[:, q] - gt[:, p], axis=-1)
    off = skeleton_deviation(pred, true_len)
    confident = c.mean(axis=1) > 0.5
    return {"implausible_rate": round(float(np.mean(states == int(PoseState.IMPLAUSIBLE))), 4) if len(raw) else 0.0,
            "off_profile": int((off > max_dev).sum()),
            "confident_off_profile": int((confident & (off > max_dev)).sum())}


def row_checks(est, raw: np.ndarray, pred: np.ndarray, conf: np.ndarray, data, args: argparse.Namespace,
               conf_net: np.ndarray | None = None) -> dict:
    """A row's ``plausibility_metrics`` and its confidence calibration under ``calibration``
    (`perception.pose.calibration.calibration_metrics`: ECE and reliability diagram; ``conf_net``: the
    confidences before the 2D-agreement stage, when it differs)."""
    from perception.pose.calibration import calibration_metrics

    return {**plausibility_metrics(est, raw, pred, conf, data.joints, data.boxes),
            "calibration": calibration_metrics(est, pred, conf, data.joints, data.boxes,
                                               getattr(args, "calibration_threshold_mm", 50.0), conf_net=conf_net)}


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("data", nargs="+", help="sequence directories with ground truth (courtside simulate --out)")
    parser.add_argument("--model", action="append", default=[],
                        help="NAME=CKPT (repeatable): a PointVoxel checkpoint row; a bare path is named by its file "
                             "(default: every shipped checkpoint, perception/pose/weights/*.pt)")
    parser.add_argument("--no-triangulation", action="store_true", help="leave out the triangulation row")
    parser.add_argument("--max-samples", type=int, default=0, help="evaluate a fixed random subset (0: all)")
    parser.add_argument("--threads", type=int, default=1, help="torch threads (at most 2)")
    parser.add_argument("--tta", choices=TTA_CHOICES, default="none",
                        help="test-time augmentation of the network rows: flip (x2 cost) or d4 (x8, the "
                             "recorded-game setting of the preset pose-recorded; 1-3 mm better); see pose.tta")
    parser.add_argument("--no-bone-fit", action="store_true",
                        help="score the raw estimates, not fitted to each player's bone lengths (pose.bone_fit)")
    parser.add_argument("--mirror-check", choices=MIRROR_CHECK_CHOICES, default="auto",
                        help="the 3D left / right mirror check (pose.mirror_check, perception.pose.pose_mirror): "
                             "auto (off here: the data's own 2D) | on (2D from a real estimator, e.g. MediaPipe "
                             "sets) | off")
    parser.add_argument("--no-mirror-check", action="store_const", const="off", dest="mirror_check",
                        help="the same as --mirror-check off")
    parser.add_argument("--no-consistency", action="store_true",
                        help="feed the 2D poses as they are, without the multi-view consistency check "
                             "(pose.consistency, perception.pose.pose2d_consistency)")
    parser.add_argument("--profiles", action="store_true",
                        help="also score per-player body profiles (height, bone lengths) against ground truth")
    parser.add_argument("--calibration-threshold-mm", type=float, default=50.0,
                        help="per-joint confidence calibration: a joint is correct within this error (each row's "
                             "'calibration': ECE and reliability diagram, perception.pose.calibration)")
    parser.add_argument("--json", action="store_true", help="print the rows as JSON on stdout")


def sequence_rates(dirs: list[str]) -> np.ndarray:
    """(len(dirs),) each sequence's frame rate from its meta.json's ``rate_hz`` (10 Hz when it has none)."""
    rates = []
    for d in dirs:
        try:
            rates.append(float(json.loads((Path(d) / "meta.json").read_text()).get("rate_hz", 10.0)))
        except (OSError, ValueError, TypeError, AttributeError):
            rates.append(10.0)
    return np.array(rates)


def _model_specs(args: argparse.Namespace) -> list[tuple[str, str | None]]:
    """The rows to score: (name, checkpoint path) per --model NAME=PATH (every shipped checkpoint when none),
    then triangulation (path None) unless --no-triangulation."""
    specs: list[tuple[str, str | None]] = []
    for m in args.model:
        name, _, path = m.rpartition("=")
        specs.append((name or m.rsplit("/", 1)[-1], path))
    if not args.model:
        from perception.pose.model import WEIGHTS_DIR

        specs = [(p.stem, str(p)) for p in sorted(WEIGHTS_DIR.glob("*.pt"))]
    if not args.no_triangulation:
        specs.append(("triangulation", None))
    return specs


def run(args: argparse.Namespace) -> int:
    import torch

    from perception.errors import ConfigError
    from perception.pose.config import PoseConfig
    from perception.pose.estimator import PoseEstimator
    from perception.pose.model import PoseModel
    from perception.pose.samples import concat_samples, load_samples

    if not 1 <= args.threads <= 2:
        raise ConfigError("--threads", f"must be 1 or 2, got {args.threads}")
    torch.set_num_threads(args.threads)
    cfg = PoseConfig(tta=args.tta, bone_fit=not args.no_bone_fit)
    cfg.consistency.enabled = not args.no_consistency
    cfg.mirror_check = args.mirror_check
    data = concat_samples([load_samples(d, cfg) for d in args.data])
    if args.max_samples and len(data) > args.max_samples:
        data = data.subset(np.sort(np.random.default_rng(0).choice(len(data), args.max_samples, replace=False)))
    points = [data.player_points(i) for i in range(len(data))]
    rows = []
    for name, path in _model_specs(args):
        model = PoseModel.load(path) if path else None
        est = PoseEstimator(cfg, data.rig, model)
        t = time.perf_counter()
        raw, conf = est.estimate(points, data.centres, data.pose2d, data.boxes)
        if model is None or model.cfg.mode != "points":
            raw, conf = est.unmirror_samples(raw, conf, data.player_keys(), data.frame_ids, data.boxes[:, :3],
                                             sequence_rates(args.data)[data.sequence])
        pred = est.fit_samples(raw, conf, data.player_keys(), data.frame_ids) if cfg.bone_fit else raw
        conf_net = conf
        conf = est.rescale_by_2d(pred, conf, data.pose2d, data.boxes, raw=raw, points=points,
                                 keys=data.player_keys(), frame_ids=data.frame_ids)
        dt = time.perf_counter() - t
        plaus = row_checks(est, raw, pred, conf, data, args, conf_net)
        unplaced = ~np.isfinite(pred).all(-1)  # scored as if at the box centre (the old fallback position)
        pred = np.where(unplaced[..., None], np.asarray(data.boxes)[:, None, :3], pred)
        row = {"row": name, "checkpoint": path, **pose_metrics(pred, data.joints),
               "unplaced_joint_rate": round(float(unplaced.mean()), 4) if unplaced.size else 0.0, **plaus,
               "ms_per_player": round(1000 * dt / max(1, len(data)), 2),
               "tta": args.tta if model is not None else None, "bone_fit": cfg.bone_fit}
        if args.profiles:  # the profiles are of the raw poses, as in the live stage
            row["profile"] = profile_metrics(raw, conf, data.joints, data.player_keys(), data.frame_ids,
                                             cfg.profile_min_frames)
        if model is not None:
            row.update({"variant": model.cfg.variant, "input": model.cfg.mode, "resolution": model.cfg.resolution,
                        "train_mode": model.meta.get("mode"), "no_entropy": model.meta.get("no_entropy"),
                        "no_prior": model.meta.get("no_prior"), "beta": model.cfg.beta, "sigma_m": model.cfg.sigma_m,
                        "entropy_lambda": model.meta.get("entropy_lambda")})
        rows.append(row)
        print(f"eval pose: {name}: MPJPE {row['mpjpe_mm']:.1f} mm, PA-MPJPE {row['pa_mpjpe_mm']:.1f} mm, "
              f"PCP {row['pcp']:.3f} ({row['samples']} players)"
              + (f"; profile height error {row['profile']['height_mae_mm']:.1f} mm, bones "
                 f"{row['profile']['bone_mae_mm']:.1f} mm" if args.profiles else ""), file=sys.stderr)
    best = min(rows, key=lambda r: r["mpjpe_mm"]) if rows else None
    print(f"eval pose: {len(rows)} rows on {len(data)} players of {', '.join(args.data)}"
          + (f"; best {best['row']} {best['mpjpe_mm']:.1f} mm" if best else ""), file=sys.stderr)
    if args.json:
        print(json.dumps({"data": args.data, "rows": rows}))
    return 0
