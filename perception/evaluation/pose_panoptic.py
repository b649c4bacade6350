"""3D pose on real CMU Panoptic motion and real calibrations — the ``courtside eval panoptic`` command.

Input: Panoptic sequence directories in the layout of the CMU Panoptic Studio toolbox (as in
``open-mmlab/mmpose`` ``tests/data/panoptic_body3d``): ``calibration_<seq>.json`` (every camera's K,
distCoef, R, t in centimetres) and ``hdPose3d_stage1_coco19/body3DScene_<frame>.json`` (the studio's
own 3D reconstruction of each person, 19 joints with a confidence each; the first 15 are body-15).

What is scored, exactly: the ground-truth joints of every person whose 15 body joints all have
confidence >= ``--min-joint-confidence`` are projected into the chosen real HD cameras (default the
five VoxelPose uses: 00_03, 00_06, 00_12, 00_13, 00_23) with their real distortion; a joint outside an
image gets 2D confidence 0. Gaussian pixel noise (``--noise-px``, one row set per value) is added; the
2D confidence is 1. Each row (triangulation, and every heatmaps-only checkpoint: there are no LiDAR
points) estimates the 3D pose from those 2D poses, with the player box taken from the ground truth
(the joints' bounding box on the floor). So the motion, the people's bodies and the camera geometry are
real; the 2D poses are the projected truth, not a real detector's (the mmpose subset has no images for
the frames that have ground truth, see docs/bench/history/pose.md).

Court frame: Panoptic's y axis points down and its unit is the centimetre; the court frame is
``(x, z, -y) / 100`` (metres, z up, floor at 0).

    courtside eval panoptic tests/data/panoptic_tiny/160906_band1 --json
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from perception.errors import ConfigError, SensorFileError
from perception.geometry.camera import Camera
from perception.skeleton import NUM_JOINTS

__all__ = ["PANOPTIC_TO_COURT", "read_panoptic_cameras", "read_panoptic_bodies", "project_bodies",
           "boxes_of", "add_arguments", "run"]

VOXELPOSE_VIEWS = ("00_03", "00_06", "00_12", "00_13", "00_23")
# court = PANOPTIC_TO_COURT @ panoptic / 100
PANOPTIC_TO_COURT = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]])


def _calibration_file(seq: Path) -> Path:
    files = sorted(seq.glob("calibration_*.json"))
    if not files:
        raise SensorFileError(seq, "no calibration_<sequence>.json (a CMU Panoptic sequence directory)")
    return files[0]


def read_panoptic_cameras(path: Path, names: tuple[str, ...]) -> list[Camera]:
    """The named cameras of a Panoptic calibration file, in the court frame (metres).

    Raises:
        SensorFileError: unreadable JSON, a camera missing, or a camera without K/distCoef/R/t.
    """
    try:
        cams = {c["name"]: c for c in json.loads(path.read_text())["cameras"]}
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise SensorFileError(path, f"not a Panoptic calibration (needs 'cameras' with names: {exc})") from None
    out = []
    for name in names:
        if name not in cams:
            raise SensorFileError(path, f"has no camera '{name}' (--views)")
        c = cams[name]
        try:
            R = np.asarray(c["R"], np.float64) @ PANOPTIC_TO_COURT.T
            T = np.asarray(c["t"], np.float64).reshape(3) / 100.0
            w, h = (int(v) for v in c["resolution"])
            out.append(Camera(name, np.asarray(c["K"], np.float64), R, T, w, h, np.asarray(c["distCoef"], np.float64)))
        except (KeyError, TypeError, ValueError) as exc:
            raise SensorFileError(path, f"camera '{name}': needs K, distCoef, R, t, resolution ({exc})") from None
    return out


def read_panoptic_bodies(path: Path, min_conf: float) -> tuple[np.ndarray, np.ndarray]:
    """(B, 15, 3) court-frame joints (m) and (B,) ids of the people in one body3DScene file whose 15 body
    joints all have confidence >= ``min_conf`` (others are left out).

    Raises:
        SensorFileError: unreadable JSON or a body without 19 x 4 joint values.
    """
    try:
        bodies = json.loads(path.read_text())["bodies"]
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise SensorFileError(path, f"not a Panoptic body3DScene file (needs 'bodies': {exc})") from None
    out, ids = [], []
    for k, b in enumerate(bodies):
        try:
            j = np.asarray(b["joints19"], np.float64).reshape(19, 4)[:NUM_JOINTS]
        except (KeyError, TypeError, ValueError):
            raise SensorFileError(path, f"body {k}: 'joints19' must hold 19 x 4 numbers") from None
        if (j[:, 3] >= min_conf).all():
            out.append(j[:, :3] @ PANOPTIC_TO_COURT.T / 100.0)
            ids.append(int(b.get("id", k)))
    return np.asarray(out, np.float64).reshape(-1, NUM_JOINTS, 3), np.asarray(ids, np.int64)


def project_bodies(joints: np.ndarray, cams: list[Camera], noise_px: float, rng: np.random.Generator
                   ) -> np.ndarray:
    """(B, V, 15, 3) 2D poses (u, v, confidence) of the joints in each camera, with Gaussian noise; a
    joint behind the camera or outside the image has confidence 0."""
    B = len(joints)
    out = np.zeros((B, len(cams), NUM_JOINTS, 3), np.float32)
    for v, cam in enumerate(cams):
        uv, z = cam.project(joints.reshape(-1, 3), return_depth=True)
        uv = uv + rng.normal(0.0, noise_px, uv.shape) if noise_px > 0 else uv
        ok = cam.in_image(uv, z)
        out[:, v, :, :2] = uv.reshape(B, NUM_JOINTS, 2)
        out[:, v, :, 2] = ok.reshape(B, NUM_JOINTS)
    return out


def boxes_of(joints: np.ndarray, margin: float = 0.15) -> np.ndarray:
    """(B, 7) upright boxes on the floor around each body's joints (cx, cy, cz, l, w, h, yaw)."""
    lo, hi = joints.min(axis=1), joints.max(axis=1)
    top = hi[:, 2] + margin
    return np.stack([0.5 * (lo[:, 0] + hi[:, 0]), 0.5 * (lo[:, 1] + hi[:, 1]), 0.5 * top,
                     hi[:, 0] - lo[:, 0] + 2 * margin, hi[:, 1] - lo[:, 1] + 2 * margin, top,
                     np.zeros(len(joints))], axis=1)


def load_sequences(dirs: list[str], views: tuple[str, ...], min_conf: float, max_frames: int):
    """Per sequence: (name, cameras, joints (B, 15, 3), frame ids (B,), person ids (B,)) of its scored
    people."""
    seqs = []
    for d in dirs:
        seq = Path(d)
        if not seq.is_dir():
            raise SensorFileError(seq, "not a directory")
        cams = read_panoptic_cameras(_calibration_file(seq), views)
        files = sorted((seq / "hdPose3d_stage1_coco19").glob("body3DScene_*.json"))
        if not files:
            raise SensorFileError(seq, "no hdPose3d_stage1_coco19/body3DScene_*.json ground truth")
        files = files[:max_frames] if max_frames else files
        joints, frames, ids = [], [], []
        for f in files:
            j, i = read_panoptic_bodies(f, min_conf)
            joints.append(j)
            ids.append(i)
            try:
                frames += [int(f.stem.rsplit("_", 1)[-1])] * len(j)
            except ValueError:
                raise SensorFileError(f, "file name must end in _<frame number>.json") from None
        if not sum(len(j) for j in joints):
            raise SensorFileError(seq, f"no person has all 15 body joints at confidence >= {min_conf} "
                                  "(--min-joint-confidence)")
        seqs.append((seq.name, cams, np.concatenate(joints), np.asarray(frames), np.concatenate(ids)))
    return seqs


def score_row(model, seq, noise_px: float, bone_fit: bool, seed: int) -> dict:
    """One row (``model`` None: triangulation) on one sequence at one 2D noise level."""
    from perception.evaluation.pose import pose_metrics
    from perception.pose.calibration import calibration_metrics
    from perception.pose.config import PoseConfig
    from perception.pose.estimator import PoseEstimator
    from perception.types import Rig

    name, cams, joints, frames, ids = seq
    rig = Rig(f"panoptic-{name}", "basketball", (), tuple(cams))
    cfg = PoseConfig(bone_fit=bone_fit)
    est = PoseEstimator(cfg, rig, model)
    pose2d = project_bodies(joints, cams, noise_px, np.random.default_rng(seed))
    boxes = boxes_of(joints)
    points = [np.zeros((0, 3), np.float32) for _ in range(len(joints))]
    raw, conf = est.estimate(points, boxes[:, :3].copy(), pose2d, boxes)
    pred = est.fit_samples(raw, conf, ids, frames) if bone_fit else raw
    calib = calibration_metrics(est, pred, conf, joints, boxes)
    calib.pop("reliability")
    unplaced = ~np.isfinite(pred).all(-1)
    pred = np.where(unplaced[..., None], boxes[:, None, :3], pred)
    return {"sequence": name, "noise_px": noise_px, **pose_metrics(pred, joints),
            "unplaced_joint_rate": round(float(unplaced.mean()), 4), "calibration": calib,
            "views_per_joint": round(float((pose2d[..., 2] > 0).sum(1).mean()), 2)}


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("data", nargs="+", help="CMU Panoptic sequence directories (calibration_<seq>.json and "
                        "hdPose3d_stage1_coco19/)")
    parser.add_argument("--views", default=",".join(VOXELPOSE_VIEWS),
                        help="comma-separated HD camera names (default: the five VoxelPose uses)")
    parser.add_argument("--noise-px", type=float, nargs="+", default=[0.0, 4.0],
                        help="Gaussian 2D noise (pixels, std) added to the projected truth; one set of rows each")
    parser.add_argument("--model", action="append", default=[],
                        help="NAME=CKPT (repeatable) of a heatmaps-only checkpoint (default: every shipped one)")
    parser.add_argument("--min-joint-confidence", type=float, default=0.1,
                        help="score only people whose 15 body joints all have at least this Panoptic confidence")
    parser.add_argument("--max-frames", type=int, default=0, help="first N frames of each sequence (0: all)")
    parser.add_argument("--no-bone-fit", action="store_true", help="score the raw estimates")
    parser.add_argument("--json", action="store_true", help="print the rows as JSON on stdout")


def _specs(args: argparse.Namespace) -> list[tuple[str, object]]:
    from perception.pose.model import WEIGHTS_DIR, PoseModel

    specs: list[tuple[str, object]] = [("triangulation", None)]
    paths = [(m.rpartition("=")[0] or Path(m.rpartition("=")[2]).stem, m.rpartition("=")[2]) for m in args.model]
    if not args.model:
        paths = [(p.stem, str(p)) for p in sorted(WEIGHTS_DIR.glob("*.pt"))]
    for name, path in paths:
        model = PoseModel.load(path)
        if model.cfg.mode == "heatmaps":
            specs.append((name, model))
        elif args.model:
            raise ConfigError("--model", f"{path} has input mode '{model.cfg.mode}'; Panoptic has no LiDAR "
                              "points, so only heatmaps-only checkpoints can run")
    return specs


def run(args: argparse.Namespace) -> int:
    import torch

    torch.set_num_threads(1)
    views = tuple(v for v in args.views.split(",") if v)
    if not views or any(n < 0 for n in args.noise_px):
        raise ConfigError("--views/--noise-px", "needs at least one view and noise >= 0")
    seqs = load_sequences(args.data, views, args.min_joint_confidence, args.max_frames)
    rows = []
    for name, model in _specs(args):
        for noise in args.noise_px:
            for s, seq in enumerate(seqs):
                row = {"row": name, **score_row(model, seq, noise, not args.no_bone_fit, 1000 * s + int(noise * 10))}
                rows.append(row)
                print(f"eval panoptic: {name} on {row['sequence']}, 2D noise {noise:g} px: MPJPE "
                      f"{row['mpjpe_mm']:.1f} mm, PCP {row['pcp']:.3f}, ECE {row['calibration']['ece']:.3f} "
                      f"({row['samples']} people)", file=sys.stderr)
    if args.json:
        print(json.dumps({"data": args.data, "views": list(views), "rows": rows}))
    return 0
