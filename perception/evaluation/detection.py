"""Detection accuracy: precision, recall and AP at BEV centre distance, close-pair recall, false positives
outside the court, speed — and the `courtside eval detection` command.

Matching (per frame, per threshold d): detections in descending score each take the nearest unmatched
ground-truth centre within d (BEV distance); a match is a true positive, an unmatched detection a false
positive, an unmatched ground truth a miss. Ground truth outside the court grown by ``margin`` (players
stepping far out) is *ignored*: a detection on it is neither a true nor a false positive. AP is the area
under the all-point interpolated precision/recall curve (VOC 2010+) over every frame's detections pooled.

Close pairs: ground-truth players whose centre is less than ``close_m`` (0.8 m) from another's; their
recall at 0.5 m is reported apart, since merged neighbours are the detector's hardest case. Each missed
close-pair player is counted as ``merged`` when a detection within 0.5 m of it was matched to another
player (one box for two), else ``none_near``.

On a dataset without ground truth (the paper's BasketBall layout) only boxes per frame and speed are
reported.
"""

from __future__ import annotations

import argparse
import logging
import sys
import time
from collections.abc import Iterable
from dataclasses import asdict, dataclass, field

import numpy as np

from perception import jsonout
from perception.errors import PipelineError, SensorFileError
from perception.geometry.courts import Court
from perception.types import Detections, GroundTruth, SensorFrame

__all__ = ["match_frame", "average_precision", "DetectionEvaluator", "DetectionReport", "evaluate_frames",
           "add_arguments", "run"]

log = logging.getLogger(__name__)

THRESHOLDS = (0.5, 1.0)


def match_frame(det_xy: np.ndarray, scores: np.ndarray, gt_xy: np.ndarray, threshold: float,
                ignore: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Greedy score-ordered matching of detections to ground truth by BEV centre distance.

    Args:
        det_xy: (N, 2) detection centres.
        scores: (N,) detection scores.
        gt_xy: (M, 2) ground-truth centres.
        threshold: the largest matching distance (m).
        ignore: (M,) bool, ground truth to ignore (matches to it are dropped), or None.

    Returns:
        det_match (N,) int64 ground-truth index or -1 (-2: matched an ignored ground truth),
        gt_match (M,) int64 detection index or -1, and dist (N,) float64 distance to the match (nan).
    """
    det_xy = np.asarray(det_xy, dtype=np.float64).reshape(-1, 2)
    gt_xy = np.asarray(gt_xy, dtype=np.float64).reshape(-1, 2)
    n, m = len(det_xy), len(gt_xy)
    det_match = np.full(n, -1, np.int64)
    gt_match = np.full(m, -1, np.int64)
    dist_out = np.full(n, np.nan)
    if n == 0 or m == 0:
        return det_match, gt_match, dist_out
    ign = np.zeros(m, bool) if ignore is None else np.asarray(ignore, bool)
    dist = np.linalg.norm(det_xy[:, None, :] - gt_xy[None, :, :], axis=2)
    taken = np.zeros(m, bool)
    for i in np.argsort(-np.asarray(scores), kind="stable"):
        d = np.where(taken, np.inf, dist[i])
        j = int(np.argmin(d))
        if d[j] <= threshold:
            taken[j] = True
            det_match[i] = -2 if ign[j] else j
            gt_match[j] = i
            dist_out[i] = d[j]
    return det_match, gt_match, dist_out


def average_precision(scores: np.ndarray, is_tp: np.ndarray, n_gt: int) -> float:
    """All-point interpolated AP of pooled detections (``scores``, ``is_tp``) against ``n_gt`` truths."""
    if n_gt == 0:
        return float("nan")
    if len(scores) == 0:
        return 0.0
    order = np.argsort(-np.asarray(scores), kind="stable")
    tp = np.asarray(is_tp, bool)[order]
    ctp = np.cumsum(tp)
    cfp = np.cumsum(~tp)
    recall = ctp / n_gt
    precision = ctp / np.maximum(ctp + cfp, 1)
    mrec = np.r_[0.0, recall, recall[-1]]
    mpre = np.r_[1.0, precision, 0.0]
    mpre = np.maximum.accumulate(mpre[::-1])[::-1]
    idx = np.flatnonzero(mrec[1:] != mrec[:-1])
    return float(np.sum((mrec[idx + 1] - mrec[idx]) * mpre[idx + 1]))


@dataclass
class DetectionReport:
    """What `DetectionEvaluator.report` returns (JSON-able via ``asdict``)."""

    frames: int
    frames_skipped: int
    ground_truth: bool
    players: int = 0  # ground-truth players counted (inside court + margin), summed over frames
    detections: int = 0
    boxes_per_frame: float = 0.0
    precision: dict[str, float] = field(default_factory=dict)  # threshold "0.5" / "1.0" -> value
    recall: dict[str, float] = field(default_factory=dict)
    ap: dict[str, float] = field(default_factory=dict)
    mean_center_error_m: float = float("nan")  # over the matches at 0.5 m
    close_pairs: int = 0
    close_pair_recall: float = float("nan")  # at 0.5 m
    close_pair_misses: dict[str, int] = field(default_factory=dict)  # "merged" / "none_near" (see the module doc)
    fp_outside_court: int = 0  # unmatched (at 1.0 m) detections whose centre is outside the court lines
    boxes_on_spectators: int | None = None  # detections within 1 m of a known spectator (simulator runs)
    ms_per_frame: float = float("nan")  # mean detector time
    ms_per_frame_p95: float = float("nan")


class DetectionEvaluator:
    """Accumulates frames of detections against ground truth (state: pooled matches).

    Args:
        court: the court (which ground truth counts, what is outside).
        margin: ground truth outside the court grown by this is ignored (the detector's region).
        close_m: the close-pair distance.
    """

    def __init__(self, court: Court, margin: float = 1.0, close_m: float = 0.8):
        self.court = court
        self.margin = margin
        self.close_m = close_m
        self.frames = 0
        self.skipped = 0
        self.with_gt = 0
        self.n_gt = 0
        self.n_det = 0
        self.scores: list[np.ndarray] = []
        self.tp = {t: [] for t in THRESHOLDS}
        self.counted = {t: [] for t in THRESHOLDS}  # detections not matched to ignored truth
        self.hits = {t: 0 for t in THRESHOLDS}
        self.errors: list[float] = []
        self.close_total = 0
        self.close_hit = 0
        self.close_merged = 0
        self.fp_outside = 0
        self.on_spectators: int | None = None
        self.ms: list[float] = []

    def add(self, det: Detections, gt: GroundTruth | None, ms: float | None = None,
            spectators_xy: np.ndarray | None = None) -> None:
        """Add one frame (``gt`` None: a dataset without ground truth; only counts and speed)."""
        self.frames += 1
        self.n_det += len(det)
        if ms is not None:
            self.ms.append(ms)
        if spectators_xy is not None and len(spectators_xy):
            near = np.linalg.norm(det.centers[:, None, :2] - np.asarray(spectators_xy)[None, :, :2], axis=2)
            self.on_spectators = (self.on_spectators or 0) + int((near.min(axis=1) < 1.0).sum()) if len(det) \
                else (self.on_spectators or 0)
        elif spectators_xy is not None:
            self.on_spectators = self.on_spectators or 0
        if gt is None:
            return
        self.with_gt += 1
        gxy = np.asarray(gt.boxes, dtype=np.float64).reshape(-1, 7)[:, :2]
        ignore = ~self.court.contains(gxy, margin=self.margin)
        self.n_gt += int((~ignore).sum())
        dxy = det.centers[:, :2] if len(det) else np.zeros((0, 2))
        self.scores.append(np.asarray(det.scores, dtype=np.float64))
        for t in THRESHOLDS:
            dm, gm, dist = match_frame(dxy, det.scores, gxy, t, ignore)
            self.tp[t].append(dm >= 0)
            self.counted[t].append(dm != -2)
            self.hits[t] += int((dm >= 0).sum())
            if t == 0.5:
                self.errors.extend(dist[dm >= 0].tolist())
                if len(gxy) > 1:
                    gd = np.linalg.norm(gxy[:, None] - gxy[None], axis=2) + np.eye(len(gxy)) * 1e9
                    close = (gd.min(axis=1) < self.close_m) & ~ignore
                    self.close_total += int(close.sum())
                    self.close_hit += int((gm[close] >= 0).sum())
                    missed = np.flatnonzero(close & (gm < 0))
                    if len(missed) and len(dxy):
                        near = np.linalg.norm(dxy[:, None] - gxy[None, missed], axis=2) <= 0.5  # (N, missed)
                        other = (dm >= 0)[:, None] & (dm[:, None] != missed[None, :])
                        self.close_merged += int((near & other).any(axis=0).sum())
            if t == 1.0 and len(dxy):
                outside = ~self.court.contains(dxy)
                self.fp_outside += int(((dm == -1) & outside).sum())

    def skip(self) -> None:
        """Count a frame that could not be read or detected."""
        self.skipped += 1

    def report(self) -> DetectionReport:
        """The figures so far."""
        rep = DetectionReport(frames=self.frames, frames_skipped=self.skipped, ground_truth=self.with_gt > 0,
                              detections=self.n_det,
                              boxes_per_frame=self.n_det / self.frames if self.frames else 0.0)
        if self.ms:
            rep.ms_per_frame = float(np.mean(self.ms))
            rep.ms_per_frame_p95 = float(np.percentile(self.ms, 95))
        rep.boxes_on_spectators = self.on_spectators
        if not self.with_gt:
            return rep
        rep.players = self.n_gt
        scores = np.concatenate(self.scores) if self.scores else np.zeros(0)
        for t in THRESHOLDS:
            tp = np.concatenate(self.tp[t]) if self.tp[t] else np.zeros(0, bool)
            cnt = np.concatenate(self.counted[t]) if self.counted[t] else np.zeros(0, bool)
            key = f"{t:.1f}"
            n_counted = int(cnt.sum())
            rep.precision[key] = self.hits[t] / n_counted if n_counted else float("nan")
            rep.recall[key] = self.hits[t] / self.n_gt if self.n_gt else float("nan")
            rep.ap[key] = average_precision(scores[cnt], tp[cnt], self.n_gt)
        rep.mean_center_error_m = float(np.mean(self.errors)) if self.errors else float("nan")
        rep.close_pairs = self.close_total
        rep.close_pair_recall = self.close_hit / self.close_total if self.close_total else float("nan")
        n_miss = self.close_total - self.close_hit
        rep.close_pair_misses = {"merged": self.close_merged, "none_near": n_miss - self.close_merged}
        rep.fp_outside_court = self.fp_outside
        return rep


def evaluate_frames(detector, frames: Iterable[tuple[SensorFrame, GroundTruth | None]], court: Court,
                    margin: float = 1.0, spectators_xy: np.ndarray | None = None, limit: int | None = None,
                    progress: bool = False, evaluator: DetectionEvaluator | None = None) -> DetectionEvaluator:
    """Run ``detector`` over ``frames`` and score it; a frame the detector refuses (a typed error) is
    logged, counted as skipped and passed over.

    Args:
        detector: an object with ``step(frame) -> Detections``.
        frames: (SensorFrame, GroundTruth or None) pairs.
        court: the court of the frames.
        margin: ground truth beyond the court + margin is ignored.
        spectators_xy: (S, 2) known spectator positions (simulator), to count boxes on them.
        limit: stop after this many frames.
        progress: a progress line on stderr every 25 frames.
        evaluator: accumulate into this one (several sequences), or a new one.

    Returns:
        The evaluator (``.report()`` gives the figures).
    """
    ev = evaluator or DetectionEvaluator(court, margin)
    for k, (frame, gt) in enumerate(frames):
        if limit is not None and k >= limit:
            break
        t0 = time.perf_counter()
        try:
            det = detector.step(frame)
        except (PipelineError, SensorFileError) as exc:
            log.warning("skipping frame %s: %s", getattr(frame, "frame_id", k), exc)
            ev.skip()
            continue
        ev.add(det, gt, (time.perf_counter() - t0) * 1000.0, spectators_xy)
        if progress and (k + 1) % 25 == 0:
            print(f"eval detection: {k + 1} frames", file=sys.stderr, flush=True)
    return ev


# -- the command -----------------------------------------------------------------------------------
def add_arguments(parser: argparse.ArgumentParser) -> None:
    """`courtside eval detection` arguments."""
    parser.add_argument("dirs", nargs="*", metavar="DIR", help="sequence directories (ours or the paper's "
                        "BasketBall layout); none with --sim-seeds")
    parser.add_argument("--detector", choices=("geometric", "bev"), default="geometric")
    parser.add_argument("--checkpoint", default=None, help="BEV network weights (default: the shipped ones)")
    parser.add_argument("--config", default=None, help="a Courtside YAML config (its detection section)")
    parser.add_argument("--margin", type=float, default=1.0, help="ground truth outside court + margin is "
                        "ignored (default 1.0 m)")
    parser.add_argument("--limit", type=int, default=None, help="at most this many frames per sequence")
    parser.add_argument("--val-split", type=float, default=None, metavar="F", help="only the last fraction F of "
                        "each directory's frames (0.15: the validation split of `courtside train detector`)")
    parser.add_argument("--sim-seeds", default="", help="evaluate in-memory simulator runs instead: "
                        "comma-separated seeds")
    parser.add_argument("--sim-motion", default="procedural", help="motion spec of the simulator runs "
                        "(e.g. hawkeye:FILE:fit: real motion fitted onto the rig's court)")
    parser.add_argument("--sim-seconds", type=float, default=10.0)
    parser.add_argument("--sim-players", type=int, default=10)
    parser.add_argument("--sim-spectators", type=int, default=4)
    parser.add_argument("--rig", default="basketball-4", help="rig of the simulator runs")
    parser.add_argument("--threads", type=int, default=1, help="torch CPU threads for the BEV network (default 1)")
    parser.add_argument("--json", action="store_true", help="print the result as JSON")


def _sim_runs(args):
    from perception.sim import SimConfig, Simulator

    for seed in [int(s) for s in args.sim_seeds.split(",") if s.strip()]:
        sim = Simulator(SimConfig(rig=args.rig, players=args.sim_players, seconds=args.sim_seconds, seed=seed,
                                  motion=args.sim_motion, render_images=args.detector == "bev",
                                  pose2d=args.detector != "bev", image_scale=0.1, spectators=args.sim_spectators))
        spec = getattr(sim, "spectator_xy", None)
        if spec is None and getattr(sim, "_spectators", None) is not None and len(sim._spectators[1]):
            spec = np.asarray(sim._spectators[2]).mean(axis=1)[:, :2]
        yield f"sim:seed={seed}", sim.rig, sim.court, sim.frames(), spec, None


def _dir_runs(args):
    from perception.geometry.courts import get_court
    from perception.io.dataset import open_dataset

    for d in args.dirs:
        ds = open_dataset(d)
        frames = ds.iter_frames() if not getattr(args, "val_split", None) else _tail_frames(ds, args.val_split)
        yield d, ds.rig, get_court(ds.rig.court), frames, None, ds


def _tail_frames(ds, fraction: float):
    """The last ``fraction`` of a dataset's frames, split as `courtside train detector` splits them."""
    if not 0 < fraction <= 1:
        raise SensorFileError("--val-split", f"must be in (0, 1], got {fraction}")
    n = len(ds)
    n_val = max(1, int(round(n * fraction))) if n > 1 else n
    for i in range(n - n_val, n):
        try:
            yield ds.frame(i), ds.ground_truth(i)
        except SensorFileError as exc:  # counted as skipped by `run` (ds.errors)
            log.warning("skipping frame %d of %s: %s", i, ds.root, exc)
            ds.errors.append(exc)


def run(args: argparse.Namespace) -> int:
    """Evaluate a detector; prints a table (or JSON) and a one-line summary on stderr."""
    from perception.config import load_config
    from perception.detection import make_detector

    if args.detector == "bev":
        import torch

        torch.set_num_threads(max(1, args.threads))
    if not args.dirs and not args.sim_seeds:
        raise SensorFileError("DIR", "give at least one sequence directory, or --sim-seeds")
    cfg = load_config(args.config).detection
    runs = list(_dir_runs(args)) if args.dirs else []
    sources = runs if runs else _sim_runs(args)
    ev = None
    names = []
    t0 = time.perf_counter()
    for name, rig, court, frames, spec, ds in sources:
        names.append(name)
        print(f"eval detection: {name}", file=sys.stderr)
        det = make_detector(args.detector, rig, court, cfg, args.checkpoint)
        if ev is None:
            ev = DetectionEvaluator(court, args.margin)
        evaluate_frames(det, frames, court, args.margin, spec, args.limit, progress=True, evaluator=ev)
        if ds is not None:
            ev.skipped += len(ds.errors)
    rep = ev.report()
    out = {"detector": args.detector, "checkpoint": args.checkpoint, "sources": names, **asdict(rep)}
    if args.json:
        print(jsonout.dumps(out, indent=1))
    else:
        for k, v in out.items():
            print(f"{k:>22}: {v}")
    if rep.ground_truth:
        summary = (f"recall@0.5 {rep.recall['0.5']:.3f}  precision@0.5 {rep.precision['0.5']:.3f}  "
                   f"AP@0.5 {rep.ap['0.5']:.3f}  close-pair recall {rep.close_pair_recall:.3f}  "
                   f"err {rep.mean_center_error_m:.3f} m")
    else:
        summary = f"{rep.boxes_per_frame:.1f} boxes per frame (no ground truth)"
    print(f"eval detection ({args.detector}): {rep.frames} frames ({rep.frames_skipped} skipped), {summary}, "
          f"{rep.ms_per_frame:.1f} ms/frame, {time.perf_counter() - t0:.0f} s", file=sys.stderr)
    return 0

