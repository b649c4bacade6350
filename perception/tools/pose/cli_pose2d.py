"""``courtside pose2d``: a real 2D-pose estimator on the player crops of a dataset -> ``pose_2d_ped`` JSON.

    courtside pose2d DIR --estimator mediapipe --out OUT [--boxes auto|points|detector|truth|pose2d] [--json]

Player boxes per view are 3D boxes projected into each camera (``--boxes``): ``points`` from the dataset's
annotated per-person points (the paper's ``points_ped``; ids kept), ``detector`` from the geometric detector
on the frame's cloud, ``truth`` from a simulated sequence's ground truth, or ``pose2d`` (an oracle: the
keypoint boxes of the dataset's own 2D poses); ``auto`` is ``points`` when the dataset has person points,
else ``truth`` when it has ground truth, else ``detector``. Each pose goes to
``OUT/pose_2d_ped/<camera_id>/<frame:06d>_<id:03d>.json`` (15 x [x, y, confidence], the layout the
BasketBall reader reads). For the BasketBall layout the other entries of DIR are linked into OUT, so
``OUT`` is a dataset whose 2D poses are MediaPipe's.

The result is compared with a reference (``--reference``): the dataset's own 2D poses, or for a simulated
sequence the ground-truth joints projected into each view (players on court and at least ``--min-visible``
visible; the frame's own simulated-detector poses are then scored the same way, as a second row, and both
are triangulated per player (``perception.pose.triangulation``, defaults) against the 3D ground truth):
PCK@0.1 / 0.2 (a joint is correct when
within that fraction of the reference person's height: the keypoint box height grown by 10 % at top and
bottom, as in ``perception.pose.association``), mean / median pixel error, and the mean error per joint.
A reference pose that got no MediaPipe pose counts as wrong in PCK and is left out of the pixel errors.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from scipy.optimize import linear_sum_assignment

from perception.errors import SensorFileError
from perception.io.dataset import Dataset, open_dataset
from perception.pose.association import affinity, keypoint_boxes
from perception.pose.pose2d_source import MediaPipePose2D, resolve_left_right_by_id, track_rects
from perception.skeleton import JOINT_NAMES, NUM_JOINTS

__all__ = ["add_arguments", "run", "auto_box_mode", "person_boxes", "agreement", "write_pose_json",
           "BOX_SOURCES"]

BOX_SOURCES = ("auto", "points", "detector", "truth", "pose2d")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("dir", help="a dataset directory (the paper's BasketBall layout or a Courtside "
                        "sequence)")
    parser.add_argument("--estimator", choices=["mediapipe"], default="mediapipe",
                        help="the 2D-pose estimator (mediapipe: in its own venv, see docs/pose2d.md)")
    parser.add_argument("--out", required=True, help="output directory (gets pose_2d_ped/)")
    parser.add_argument("--boxes", choices=BOX_SOURCES, default="auto",
                        help="where the player boxes come from")
    parser.add_argument("--reference", choices=["auto", "dataset", "truth", "none"], default="auto",
                        help="what to compare with: the dataset's own 2D poses, the projected ground-truth "
                        "joints (simulated sequences; players >= --min-visible seen), or nothing; auto: "
                        "truth when the dataset has ground truth, else the dataset's poses")
    parser.add_argument("--min-visible", type=float, default=0.5,
                        help="--reference truth: the least visible fraction of a player in a view")
    parser.add_argument("--frames", type=int, default=0, help="at most this many frames (0: all)")
    parser.add_argument("--margin", type=float, default=0.15,
                        help="crop margin on each side, fraction of the box's longer side")
    parser.add_argument("--crop-px", type=int, default=256, help="crop edge sent to MediaPipe")
    parser.add_argument("--no-mask", action="store_true", help="do not black out the crop outside the box")
    parser.add_argument("--no-flip-fix", action="store_true",
                        help="do not undo left/right swaps across views (perception.pose.pose2d_source."
                        "resolve_left_right)")
    parser.add_argument("--facing-check", choices=["body", "nose", "none"], default="body",
                        help="how the flip fix tells a whole-body mirror: the triangulated knees, elbows and "
                        "nose (body) or the nose alone (nose)")
    parser.add_argument("--no-link", action="store_true", help="do not link DIR's other entries into OUT")
    parser.add_argument("--force", action="store_true", help="replace an existing OUT/pose_2d_ped")
    parser.add_argument("--repeat", type=int, default=1,
                        help="run MediaPipe this many times per frame (timing only; files come from the "
                        "first)")
    parser.add_argument("--python", default=None, help="the mediapipe venv's interpreter "
                        "(default: $COURTSIDE_MEDIAPIPE_PYTHON or .venv-mediapipe/bin/python)")
    parser.add_argument("--json", action="store_true", help="print the result as JSON")


def _points_box(pts: np.ndarray) -> np.ndarray:
    """An upright box (7,) around court-frame points (axis-aligned, yaw 0)."""
    lo, hi = pts[:, :3].min(0), pts[:, :3].max(0)
    c = 0.5 * (lo + hi)
    return np.array([c[0], c[1], c[2], hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2], 0.0])


def auto_box_mode(ds: Dataset) -> str:
    """``points`` with per-person points (``points_ped/``), else ``truth`` with ground truth, else
    ``detector``."""
    if hasattr(ds, "person_points") and (Path(ds.root) / "points_ped").is_dir():
        return "points"
    return "truth" if ds.has_ground_truth else "detector"


def person_boxes(ds: Dataset, i: int, frame, mode: str, detector=None) -> tuple[str, np.ndarray, np.ndarray]:
    """The 3D boxes of frame ``i``: (mode used, (P, 7) boxes, (P,) ids); ``pose2d`` mode returns no 3D boxes.

    Raises:
        SensorFileError: the mode needs data the dataset does not have.
    """
    mode = auto_box_mode(ds) if mode == "auto" else mode
    if mode == "points":
        if not hasattr(ds, "person_points"):
            raise SensorFileError(ds.root, "--boxes points needs per-person points (the paper's points_ped/)")
        pp = {pid: p for pid, p in ds.person_points(i).items() if len(p) >= 3}
        ids = np.array(sorted(pp), np.int64)
        boxes = np.array([_points_box(pp[k]) for k in ids]).reshape(-1, 7)
        return mode, boxes, ids
    if mode == "truth":
        gt = ds.ground_truth(i)
        if gt is None:
            raise SensorFileError(ds.root, f"--boxes truth: frame {i} has no ground truth")
        keep = np.asarray(gt.on_court, bool)
        return mode, np.asarray(gt.boxes)[keep], np.asarray(gt.player_ids, np.int64)[keep]
    if mode == "detector":
        dets = detector.step(frame)
        return mode, np.asarray(dets.boxes).reshape(-1, 7), np.arange(1, len(dets) + 1, dtype=np.int64)
    return mode, np.zeros((0, 7)), np.zeros(0, np.int64)


def write_pose_json(path: Path, pose: np.ndarray) -> None:
    """One (15, 3) pose as the paper's JSON: 15 x [x, y, confidence]."""
    rows = [[round(float(x), 2), round(float(y), 2), round(float(c), 4)] for x, y, c in np.asarray(pose)]
    path.write_text(json.dumps(rows))


def agreement(pred: list[np.ndarray], ref: list[np.ndarray]) -> dict:
    """Agreement of predicted and reference 2D poses, paired row by row.

    Args:
        pred: per reference pose, the predicted (15, 3) pose, or None when it got none.
        ref: reference poses (15, 3) x, y, confidence.

    Returns:
        ``{"poses", "matched", "joints", "pck@0.1", "pck@0.2", "pck@0.2_matched", "median_height_px",
        "mean_px", "median_px", "per_joint_px"}`` (joints: reference joints with confidence > 0; PCK counts an
        unmatched pose's joints as wrong, ``pck@0.2_matched`` only the matched poses' joints).
    """
    hits = {0.1: [], 0.2: []}
    hits_matched = []
    heights = []
    errs = [[] for _ in range(NUM_JOINTS)]
    matched = 0
    for p, r in zip(pred, ref, strict=True):
        r = np.asarray(r, np.float64)
        kb, _ = keypoint_boxes(r)
        height = float(kb[0, 3] - kb[0, 1])
        valid = r[:, 2] > 0
        heights.append(height)
        if p is None:
            for t in hits:
                hits[t].extend([False] * int(valid.sum()))
            continue
        matched += 1
        e = np.linalg.norm(np.asarray(p, np.float64)[:, :2] - r[:, :2], axis=1)
        ok = valid & (np.asarray(p)[:, 2] > 0)
        for t in hits:
            hits[t].extend((ok & (e <= t * height))[valid].tolist())
        hits_matched.extend((ok & (e <= 0.2 * height))[valid].tolist())
        for j in np.flatnonzero(ok):
            errs[j].append(float(e[j]))
    flat = [v for e in errs for v in e]
    n = len(hits[0.2])
    return {
        "poses": len(ref),
        "matched": matched,
        "joints": n,
        "pck@0.1": round(float(np.mean(hits[0.1])), 4) if n else None,
        "pck@0.2": round(float(np.mean(hits[0.2])), 4) if n else None,
        "pck@0.2_matched": round(float(np.mean(hits_matched)), 4) if hits_matched else None,
        "median_height_px": round(float(np.median(heights)), 1) if heights else None,
        "mean_px": round(float(np.mean(flat)), 2) if flat else None,
        "median_px": round(float(np.median(flat)), 2) if flat else None,
        "per_joint_px": {JOINT_NAMES[j]: round(float(np.mean(e)), 2) for j, e in enumerate(errs) if e},
    }


def _pair(pred: np.ndarray, pred_ids: np.ndarray, ref: np.ndarray, ref_ids: np.ndarray | None,
          by_id: bool) -> list[np.ndarray | None]:
    """For each reference row its predicted pose (by id, else by keypoint-box affinity >= 0.3), or None."""
    found = pred[..., 2].max(axis=1) > 0 if len(pred) else np.zeros(0, bool)
    out: list[np.ndarray | None] = [None] * len(ref)
    if by_id and ref_ids is not None:
        for k, rid in enumerate(ref_ids):
            hit = np.flatnonzero((pred_ids == rid) & found)
            if len(hit):
                out[k] = pred[hit[0]]
        return out
    cand = np.flatnonzero(found)
    if not len(cand) or not len(ref):
        return out
    aff = affinity(keypoint_boxes(ref)[0], keypoint_boxes(pred[cand])[0])
    rows, cols = linear_sum_assignment(-aff)
    for r, c in zip(rows, cols, strict=True):
        if aff[r, c] >= 0.3:
            out[r] = pred[cand[c]]
    return out


def _references(frame, gt, cam, mode: str, min_visible: float) -> tuple[np.ndarray, np.ndarray | None]:
    """Reference poses (R, 15, 3) of one view and their ids (None: unknown)."""
    if mode == "dataset":
        ref = frame.pose2d.get(cam.camera_id)
        if ref is None or not len(ref):
            return np.zeros((0, NUM_JOINTS, 3)), None
        ids = frame.pose2d_ids.get(cam.camera_id)
        return np.asarray(ref, np.float64), None if ids is None else np.asarray(ids, np.int64)
    vis = gt.visibility.get(cam.camera_id, np.ones(len(gt.player_ids)))
    keep = np.flatnonzero(np.asarray(gt.on_court, bool) & (np.asarray(vis) >= min_visible))
    ref = np.zeros((len(keep), NUM_JOINTS, 3))
    for k, p in enumerate(keep):
        uv, z = cam.project(gt.joints[p], return_depth=True)
        ref[k, :, :2] = uv
        ref[k, :, 2] = (z > 0.1) & cam.in_image(uv)
    return ref, np.asarray(gt.player_ids, np.int64)[keep]


def _triangulated(cameras, gt, poses: dict, row_ids: dict, frame, tri: dict) -> None:
    """Triangulate each on-court player from MediaPipe's and the frame's own 2D poses; keep the errors."""
    from perception.pose.triangulation import triangulate_pose

    for k in np.flatnonzero(np.asarray(gt.on_court, bool)):
        pid = int(gt.player_ids[k])
        views = {k: np.zeros((len(cameras), NUM_JOINTS, 3)) for k in ("mediapipe", "frame")}
        for v, cam in enumerate(cameras):
            cid = cam.camera_id
            hit = np.flatnonzero(row_ids.get(cid, np.zeros(0, np.int64)) == pid)
            if len(hit):
                views["mediapipe"][v] = poses[cid][hit[0]]
            own = np.flatnonzero(np.asarray(frame.pose2d_ids.get(cid, []), np.int64) == pid)
            if len(own):
                views["frame"][v] = frame.pose2d[cid][own[0]]
        tri["players"] += 1
        for key, p2d in views.items():
            r = triangulate_pose(p2d, cameras)
            err = np.linalg.norm(r.joints - gt.joints[k], axis=1)
            tri[key].extend(err[np.isfinite(err)].tolist())


def _mpjpe(errors: list[float], players: int) -> dict:
    return {"joints_placed": round(len(errors) / (players * NUM_JOINTS), 4),
            "mpjpe_mm": round(1e3 * float(np.mean(errors)), 1) if errors else None,
            "median_mm": round(1e3 * float(np.median(errors)), 1) if errors else None}


def _median(values: list[float]) -> float | None:
    return round(float(np.median(values)), 1) if values else None


def _prepare_out(src: Path, out: Path, link: bool, force: bool, basketball: bool) -> Path:
    if out.resolve() == src.resolve():
        raise SensorFileError(out, "--out is the dataset itself: its published 2D poses would be overwritten")
    ped = out / "pose_2d_ped"
    if ped.exists() and any(ped.rglob("*.json")):
        if not force:
            raise SensorFileError(ped, "already holds poses: pass --force to replace them")
        for f in ped.rglob("*.json"):
            f.unlink()
    ped.mkdir(parents=True, exist_ok=True)
    if link and basketball:
        for entry in src.iterdir():
            dst = out / entry.name
            if entry.name == "pose_2d_ped" or dst.exists() or dst.is_symlink():
                continue
            dst.symlink_to(entry.resolve(), target_is_directory=entry.is_dir())
    return ped


@dataclass
class _Tally:
    """What ``run`` gathers over the frames: counts, and pairs of poses against their references."""

    pairs_pred: list = field(default_factory=list)
    pairs_ref: list = field(default_factory=list)
    per_view: dict = field(default_factory=dict)
    # --reference truth: triangulated 3D joint errors (m)
    tri: dict = field(default_factory=lambda: {"mediapipe": [], "frame": [], "players": 0})
    own_pred: list = field(default_factory=list)  # --reference truth: the frame's own 2D poses vs truth
    own_ref: list = field(default_factory=list)
    crops: int = 0
    found: int = 0
    written: int = 0
    flips: int = 0


def _frame_rects(frame, ds, mode_used: str, boxes3d, ids) -> tuple[dict, dict]:
    """Per camera with an image: the crop rectangles and the row ids of the people in them."""
    rects: dict[str, np.ndarray] = {}
    row_ids: dict[str, np.ndarray] = {}
    if mode_used == "pose2d":
        for cid, poses in frame.pose2d.items():
            kb, ok = keypoint_boxes(poses)
            rid = frame.pose2d_ids.get(cid, np.arange(1, len(poses) + 1))
            rects[cid], row_ids[cid] = kb[ok], np.asarray(rid, np.int64)[ok]
    else:
        for cid, (rect, ok) in track_rects(ds.rig.cameras, boxes3d).items():
            rects[cid], row_ids[cid] = rect[ok], ids[ok]
    return {c: r for c, r in rects.items() if c in frame.images}, row_ids


def _view(t: _Tally, args, ds, frame, gt, cid: str, p: np.ndarray, rids: np.ndarray, ped: Path, reference: str,
          mode_used: str) -> None:
    """One view's poses: written as files, then paired with their references."""
    hit = p[..., 2].max(axis=1) > 0 if len(p) else np.zeros(0, bool)
    t.crops += len(p)
    t.found += int(hit.sum())
    (ped / cid).mkdir(exist_ok=True)
    for row in np.flatnonzero(hit):
        write_pose_json(ped / cid / f"{frame.frame_id:06d}_{int(rids[row]):03d}.json", p[row])
        t.written += 1
    if reference == "none":
        return
    ref, ref_ids = _references(frame, gt, ds.rig.camera(cid), reference, args.min_visible)
    if not len(ref):
        return
    ids_known = (mode_used == "truth") if reference == "truth" else (mode_used in ("points", "pose2d"))
    pr = _pair(p, rids, ref, ref_ids, ids_known and ref_ids is not None)
    t.pairs_pred.extend(pr)
    t.pairs_ref.extend(ref)
    t.per_view.setdefault(cid, {"pred": [], "ref": []})
    t.per_view[cid]["pred"].extend(pr)
    t.per_view[cid]["ref"].extend(ref)
    if reference == "truth" and cid in frame.pose2d and cid in frame.pose2d_ids:
        own = np.asarray(frame.pose2d[cid], np.float64)
        t.own_pred.extend(_pair(own, frame.pose2d_ids[cid], ref, ref_ids, True))
        t.own_ref.extend(ref)


def _frames(t: _Tally, args, ds, n: int, est, detector, ped: Path, reference: str) -> str:
    """Pose every frame's crops into ``t``; returns the box mode used."""
    mode_used = args.boxes
    for i in range(n):
        frame = ds.frame(i)
        gt = ds.ground_truth(i) if reference == "truth" else None
        if reference == "truth" and gt is None:
            raise SensorFileError(ds.root, f"--reference truth: frame {i} has no ground truth")
        mode_used, boxes3d, ids = person_boxes(ds, i, frame, args.boxes, detector)
        rects, row_ids = _frame_rects(frame, ds, mode_used, boxes3d, ids)
        poses = est.detect(frame, rects)
        for _ in range(max(args.repeat, 1) - 1):
            est.detect(frame, rects)
        if not args.no_flip_fix:
            poses, n_flip = resolve_left_right_by_id(poses, row_ids, ds.rig.cameras, args.facing_check)
            t.flips += n_flip
        for cid, p in poses.items():
            _view(t, args, ds, frame, gt, cid, p, row_ids[cid], ped, reference, mode_used)
        if reference == "truth" and mode_used == "truth":
            _triangulated(ds.rig.cameras, gt, poses, row_ids, frame, t.tri)
        n_crops = sum(len(r) for r in rects.values())
        print(f"pose2d: frame {i + 1}/{n} ({frame.frame_id}): {n_crops} crops, "
              f"{t.found} poses so far", file=sys.stderr)
    return mode_used


def _timings(est) -> dict:
    warm = est.crop_ms[1:] if len(est.crop_ms) > 1 else est.crop_ms
    warm_found = list(zip(est.crop_ms[1:], est.crop_found[1:], strict=True))
    return {
        "startup_ms": round(est.startup_ms, 1),
        "mediapipe_ms_per_crop_first": round(est.crop_ms[0], 1) if est.crop_ms else None,
        "mediapipe_ms_per_crop_mean": round(float(np.mean(warm)), 1) if warm else None,
        "mediapipe_ms_per_crop_median": round(float(np.median(warm)), 1) if warm else None,
        "timed_crops": len(est.crop_ms),
        "mediapipe_ms_per_crop_median_found": _median([m for m, f in warm_found if f]),
        "mediapipe_ms_per_crop_median_not_found": _median([m for m, f in warm_found if not f]),
        "ms_per_crop_with_transfer": round(float(np.sum(est.request_ms)) / len(est.crop_ms), 1) if est.crop_ms
        else None,
    }


def _scores(t: _Tally) -> dict:
    out = {}
    if t.pairs_ref:
        out["agreement"] = agreement(t.pairs_pred, t.pairs_ref)
        out["agreement_per_view"] = {c: {k: v for k, v in agreement(d["pred"], d["ref"]).items()
                                         if k != "per_joint_px"} for c, d in t.per_view.items()}
        if t.own_ref:
            out["frame_pose2d_agreement"] = agreement(t.own_pred, t.own_ref)
    if t.tri["players"]:
        out["triangulated"] = {k: _mpjpe(t.tri[k], t.tri["players"]) for k in ("mediapipe", "frame")}
    return out


def run(args: argparse.Namespace) -> int:
    t_start = time.perf_counter()
    ds = open_dataset(args.dir)
    n = len(ds) if args.frames <= 0 else min(args.frames, len(ds))
    ped = _prepare_out(Path(args.dir), Path(args.out), not args.no_link, args.force,
                       ds.format == "basketball")
    detector = None
    if (auto_box_mode(ds) if args.boxes == "auto" else args.boxes) == "detector":
        from perception.detection import make_detector
        from perception.detection.config import DetectionConfig
        from perception.geometry.courts import get_court

        detector = make_detector("geometric", ds.rig, get_court(ds.rig.court), DetectionConfig())
    est = MediaPipePose2D(python=args.python, margin=args.margin, crop_px=args.crop_px, mask=not args.no_mask)
    reference = args.reference
    if reference == "auto":
        reference = "truth" if ds.has_ground_truth else "dataset"
    t = _Tally()
    try:
        est.start()
        mode_used = _frames(t, args, ds, n, est, detector, ped, reference)
    finally:
        est.close()
    result = {"estimator": est.version or "mediapipe", "dataset": str(args.dir), "out": str(ped), "frames": n,
              "boxes": mode_used, "margin": args.margin, "crop_px": args.crop_px, "mask": not args.no_mask,
              "repeat": max(args.repeat, 1), "crops": t.crops, "found": t.found, "written": t.written,
              "rejected_by_fit": est.rejected, "flip_fix": not args.no_flip_fix,
              "facing_check": args.facing_check, "views_flipped": t.flips,
              **_timings(est), "wall_s": round(time.perf_counter() - t_start, 2), "reference": reference,
              **_scores(t)}
    if args.json:
        print(json.dumps(result, indent=2))
    a = result.get("agreement")
    summary = (f"pose2d: {t.found}/{t.crops} crops posed by {result['estimator']} in {result['wall_s']} s, "
               f"{t.written} files in {ped}")
    if a:
        what = "the ground truth" if reference == "truth" else "the dataset's 2D poses"
        summary += f"; vs {what}: PCK@0.2 {a['pck@0.2']}, mean {a['mean_px']} px ({a['poses']} poses)"
    print(summary, file=sys.stderr)
    return 0
