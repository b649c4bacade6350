"""Per-player training / evaluation samples cut from sequence directories (simulated or recorded).

One sample = one player in one frame: its cropped points, the cube centre, its 2D pose in every view
(zeros where a view has none) and, for evaluation or supervised training, its ground-truth joints.

At training and evaluation time the crop uses the ground-truth box and the 2D poses are picked by the
simulated detector's ground-truth id (``SensorFrame.pose2d_ids``). At run time neither is available:
`perception.pose.estimator` crops around the track box and associates 2D poses to tracks geometrically
(`perception.pose.association`).

The samples of a directory are cached in ``DIR/pose_samples.npz`` (made again when the crop settings change).
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from perception.errors import SensorFileError
from perception.pose.config import PoseConfig
from perception.pose.volume import crop_points, cube_centre
from perception.progress import progress as show_progress
from perception.skeleton import NUM_JOINTS
from perception.types import GroundTruth, Rig, SensorFrame

__all__ = ["SampleSet", "frame_samples", "load_samples", "concat_samples", "group_by_rig", "rig_key"]

log = logging.getLogger(__name__)
CACHE = "pose_samples.npz"


@dataclass
class SampleSet:
    """Players of many frames (S samples, V views of one rig)."""

    rig: Rig
    points: np.ndarray  # (S, M, 3) float32 cropped points, padded
    counts: np.ndarray  # (S,) int64 valid rows of ``points``
    centres: np.ndarray  # (S, 3) float64 cube centres
    pose2d: np.ndarray  # (S, V, 15, 3) float32 x, y, confidence per view (zeros: not seen)
    joints: np.ndarray  # (S, 15, 3) float64 ground truth (NaN when unknown)
    boxes: np.ndarray  # (S, 7) float64 the boxes the crop used
    player_ids: np.ndarray  # (S,) int64
    frame_ids: np.ndarray  # (S,) int64
    source: str = ""
    sequence: np.ndarray | None = None  # (S,) int64 which directory of a concatenation (None: all 0)

    def __post_init__(self) -> None:
        if self.sequence is None:
            self.sequence = np.zeros(len(self.counts), np.int64)

    def __len__(self) -> int:
        return int(self.counts.shape[0])

    def subset(self, idx: np.ndarray) -> SampleSet:
        return SampleSet(self.rig, self.points[idx], self.counts[idx], self.centres[idx], self.pose2d[idx],
                         self.joints[idx], self.boxes[idx], self.player_ids[idx], self.frame_ids[idx], self.source,
                         self.sequence[idx])

    def player_keys(self) -> np.ndarray:
        """(S,) one id per player per sequence (player ids repeat across concatenated directories)."""
        return self.sequence * 1_000_000 + self.player_ids

    def player_points(self, i: int) -> np.ndarray:
        return self.points[i, : self.counts[i]]


def frame_samples(frame: SensorFrame, gt: GroundTruth, cfg: PoseConfig, on_court_only: bool = True) -> list[dict]:
    """Cut one frame into per-player samples using its ground truth (training / evaluation only)."""
    cloud = frame.merged_cloud()
    cams = [c.camera_id for c in frame.rig.cameras]
    out = []
    for k, pid in enumerate(np.asarray(gt.player_ids)):
        if on_court_only and gt.on_court is not None and len(gt.on_court) and not bool(gt.on_court[k]):
            continue
        box = np.asarray(gt.boxes[k], np.float64)
        pts = crop_points(cloud, box, cfg.crop_margin_m, cfg.floor_clear_m, cfg.max_points,
                          np.random.default_rng([int(gt.frame_id), int(pid)]))
        p2d = np.zeros((len(cams), NUM_JOINTS, 3), np.float32)
        for v, cid in enumerate(cams):
            ids = frame.pose2d_ids.get(cid)
            if ids is None:
                continue
            rows = np.nonzero(np.asarray(ids) == pid)[0]
            if len(rows):
                p2d[v] = frame.pose2d[cid][rows[0]]
        out.append({"points": pts, "centre": cube_centre(pts, box), "pose2d": p2d,
                    "joints": np.asarray(gt.joints[k], np.float64), "box": box, "player_id": int(pid),
                    "frame_id": int(gt.frame_id)})
    return out


def _stack(rig: Rig, rows: list[dict], max_points: int, source: str) -> SampleSet:
    S, V = len(rows), len(rig.cameras)
    points = np.zeros((S, max_points, 3), np.float32)
    counts = np.zeros(S, np.int64)
    for i, r in enumerate(rows):
        n = min(len(r["points"]), max_points)
        points[i, :n] = r["points"][:n]
        counts[i] = n
    def col(key, shape, dtype):
        return np.stack([r[key] for r in rows]).astype(dtype) if rows else np.zeros((0,) + shape, dtype)
    return SampleSet(rig, points, counts, col("centre", (3,), np.float64), col("pose2d", (V, NUM_JOINTS, 3), np.float32),
                     col("joints", (NUM_JOINTS, 3), np.float64), col("box", (7,), np.float64),
                     np.array([r["player_id"] for r in rows], np.int64),
                     np.array([r["frame_id"] for r in rows], np.int64), source)


def load_samples(path: str | Path, cfg: PoseConfig | None = None, use_cache: bool = True,
                 progress: bool = True) -> SampleSet:
    """The per-player samples of a sequence directory (``courtside simulate --out DIR`` or a dataset).

    Args:
        path: a directory ``perception.io.open_dataset`` reads (with ground truth for boxes and ids).
        cfg: crop settings.
        use_cache: read / write ``DIR/pose_samples.npz``.
        progress: frame progress on stderr.

    Returns:
        A ``SampleSet``.

    Raises:
        SensorFileError: the directory is not a dataset or has no ground truth.
    """
    from perception.io.dataset import open_dataset

    cfg = cfg or PoseConfig()
    path = Path(path)
    key = np.array([cfg.crop_margin_m, cfg.floor_clear_m, cfg.max_points], np.float64)
    cache = path / CACHE
    ds = open_dataset(path)
    if use_cache and cache.exists():
        with np.load(cache) as z:
            if np.array_equal(z["key"], key):
                return SampleSet(ds.rig, z["points"], z["counts"], z["centres"], z["pose2d"], z["joints"], z["boxes"],
                                 z["player_ids"], z["frame_ids"], str(path))
    rows: list[dict] = []
    n = len(ds)
    bar = show_progress(total=n, desc=f"samples {path.name}", unit="frame", quiet=not progress)
    for i, (frame, gt) in enumerate(ds.iter_frames()):
        if gt is None:
            raise SensorFileError(path, f"frame {i} has no ground truth (boxes and ids are needed for samples)")
        rows.extend(frame_samples(frame, gt, cfg))
        bar.update(1)
    bar.close()
    out = _stack(ds.rig, rows, cfg.max_points, str(path))
    if use_cache:
        try:
            np.savez(cache, key=key, points=out.points, counts=out.counts, centres=out.centres, pose2d=out.pose2d,
                     joints=out.joints, boxes=out.boxes, player_ids=out.player_ids, frame_ids=out.frame_ids)
        except OSError as exc:  # a read-only dataset: no cache
            log.info("no sample cache in %s: %s", path, exc)
    return out


def concat_samples(sets: list[SampleSet]) -> SampleSet:
    """Concatenate sample sets of the same rig layout (same camera count)."""
    if len(sets) == 1:
        return sets[0]
    views = {len(s.rig.cameras) for s in sets}
    if len(views) != 1:
        raise SensorFileError(sets[1].source, f"camera counts differ between data directories: {sorted(views)}")
    m = max(s.points.shape[1] for s in sets)
    pts = np.concatenate([np.pad(s.points, ((0, 0), (0, m - s.points.shape[1]), (0, 0))) for s in sets])
    return SampleSet(sets[0].rig, pts, np.concatenate([s.counts for s in sets]),
                     np.concatenate([s.centres for s in sets]), np.concatenate([s.pose2d for s in sets]),
                     np.concatenate([s.joints for s in sets]), np.concatenate([s.boxes for s in sets]),
                     np.concatenate([s.player_ids for s in sets]), np.concatenate([s.frame_ids for s in sets]),
                     ",".join(s.source for s in sets), _sequences(sets))


def _sequences(sets: list[SampleSet]) -> np.ndarray:
    """Sequence indices of a concatenation, distinct across the sets (each set may already hold several)."""
    out, base = [], 0
    for s in sets:
        out.append(s.sequence + base)
        base += int(s.sequence.max()) + 1 if len(s) else 1
    return np.concatenate(out) if out else np.zeros(0, np.int64)


def rig_key(rig: Rig) -> bytes:
    """A fingerprint of a rig's camera layout (count, intrinsics, extrinsics, distortion, image sizes)."""
    parts = [np.array([len(rig.cameras)], np.float64)]
    for c in rig.cameras:
        parts += [np.round(np.asarray(a, np.float64).ravel(), 6) for a in (c.K, c.R, c.T, c.dist)]
        parts.append(np.array([c.width, c.height], np.float64))
    return np.concatenate(parts).tobytes()


def group_by_rig(sets: list[SampleSet]) -> list[SampleSet]:
    """Concatenate the sample sets that share a camera layout (``rig_key``); one set per layout, in the
    order each layout first appears. A batch of the network may only mix samples of one layout."""
    groups: dict[bytes, list[SampleSet]] = {}
    for s in sets:
        groups.setdefault(rig_key(s.rig), []).append(s)
    return [concat_samples(g) for g in groups.values()]
