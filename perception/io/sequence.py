"""Courtside's own sequence format: a directory of sensor data and ground truth (docs/FORMAT.md).

::

    DIR/rig.yaml                         the rig (perception.io.rigfile schema)
    DIR/meta.json                        {"format": "courtside-sequence", "version": 1, "frames": n,
                                          "rate_hz", "image_ext", ... plus the writer's meta (seed, motion, ...)}
    DIR/frames.jsonl                     one JSON line per frame: index, frame_id, t_capture_us,
                                          clouds {node_id: points}, images [camera ids], gt, pose2d,
                                          clouds_in_court_frame
    DIR/clouds/<node_id>/<i:06d>.pcd     binary PCD, fields x y z intensity (float32), sensor frame
    DIR/images/<camera_id>/<i:06d>.jpg   JPEG (or .png), BGR
    DIR/gt/<i:06d>.npz                   ground truth arrays (keys below)
    DIR/pose2d/<i:06d>.npz               2D-pose input: "pose2d/<camera_id>" (P, 15, 3), "ids/<camera_id>" (P,)

Ground-truth keys: player_ids (P,) int64, boxes (P, 7), joints (P, 15, 3), on_court (P,) bool,
teams (P,) int64 (optional), boxes2d/<camera_id> (P, 4), visibility/<camera_id> (P,),
point_labels/<node_id> (N,) int32 (aligned with that node's PCD rows).

``frames.jsonl`` is appended and flushed after every frame, so a sequence whose writer was killed is still
readable up to its last whole frame.
"""

from __future__ import annotations

import json
import logging
import re
import zipfile
from pathlib import Path

import numpy as np

from perception.errors import SensorFileError
from perception.io.dataset import Dataset
from perception.io.images import read_image, write_image
from perception.io.pcd import read_pcd, write_pcd
from perception.io.rigfile import read_rig, write_rig
from perception.types import GroundTruth, Rig, SensorFrame

__all__ = ["SequenceWriter", "SequenceDataset", "FORMAT_NAME", "FORMAT_VERSION"]

log = logging.getLogger(__name__)

FORMAT_NAME = "courtside-sequence"
FORMAT_VERSION = 1
_SAFE_ID = re.compile(r"^[A-Za-z0-9_.-]+$")


def _check_id(kind: str, value: str, out_dir: Path) -> None:
    if not _SAFE_ID.match(value) or value in (".", ".."):
        raise SensorFileError(out_dir, f"{kind} id '{value}' cannot be a directory name (use letters, digits, "
                              "'_', '-', '.')")


class SequenceWriter:
    """Writes a sequence directory frame by frame (a context manager).

    Usage::

        with SequenceWriter(out_dir, rig, meta={"seed": 7, "motion": "procedural"}) as writer:
            for frame, gt in frames:
                writer.write(frame, gt)
    """

    def __init__(self, out_dir: str | Path, rig: Rig, meta: dict | None = None, image_ext: str = ".jpg",
                 jpeg_quality: int = 90):
        """Create (or reuse an empty) directory and write rig.yaml and a first meta.json.

        Args:
            out_dir: the sequence directory (created; must not already hold a sequence).
            rig: the rig every frame was captured with.
            meta: extra keys for meta.json (seed, motion, players, ...), JSON-serialisable.
            image_ext: ".jpg" (default, small) or ".png" (lossless).
            jpeg_quality: JPEG quality 1..100.

        Raises:
            SensorFileError: the directory already holds a sequence, or an id is not a safe file name.
            ValueError: an unknown image_ext.
        """
        if image_ext not in (".jpg", ".jpeg", ".png"):
            raise ValueError(f"image_ext must be .jpg, .jpeg or .png, not {image_ext!r}")
        self.out_dir = Path(out_dir)
        if (self.out_dir / "frames.jsonl").exists():
            raise SensorFileError(self.out_dir, "already holds a sequence (frames.jsonl exists); choose a new "
                                  "directory")
        for node in rig.nodes:
            _check_id("node", node.node_id, self.out_dir)
        for cam in rig.cameras:
            _check_id("camera", cam.camera_id, self.out_dir)
        self.out_dir.mkdir(parents=True, exist_ok=True)
        self.rig = rig
        self.image_ext = image_ext
        self.jpeg_quality = int(jpeg_quality)
        self.meta = dict(meta or {})
        self.count = 0
        self.has_gt = False
        self._t0: int | None = None
        self._t1: int | None = None
        write_rig(self.out_dir / "rig.yaml", rig)
        self._write_meta()
        self._index = (self.out_dir / "frames.jsonl").open("w")

    def _write_meta(self) -> None:
        meta = {k: v for k, v in self.meta.items()}
        meta.update({"format": FORMAT_NAME, "version": FORMAT_VERSION, "frames": self.count,
                     "rate_hz": float(self.meta.get("rate_hz", self.rig.rate_hz)), "image_ext": self.image_ext,
                     "cloud_format": "pcd-binary", "nodes": [n.node_id for n in self.rig.nodes],
                     "cameras": [c.camera_id for c in self.rig.cameras], "ground_truth": self.has_gt,
                     "t_first_us": self._t0, "t_last_us": self._t1})
        tmp = self.out_dir / "meta.json.tmp"
        tmp.write_text(json.dumps(meta, indent=1))
        tmp.replace(self.out_dir / "meta.json")

    def write(self, frame: SensorFrame, gt: GroundTruth | None = None) -> None:
        """Append one frame (and its ground truth).

        Raises:
            SensorFileError: a cloud or image belongs to a node / camera that is not in the rig, or a
                ground-truth array has the wrong shape.
        """
        if self._index.closed:
            raise SensorFileError(self.out_dir, "the writer is closed")
        i = self.count
        self._check_frame(frame)  # check everything before writing anything
        counts = {nid: int(len(pts)) for nid, pts in frame.clouds.items()}
        if gt is not None:
            for nid, lab in gt.point_labels.items():
                if nid in counts and np.size(lab) != counts[nid]:
                    raise SensorFileError(self.out_dir, f"frame {gt.frame_id}: point_labels['{nid}'] has "
                                          f"{np.size(lab)} labels for {counts[nid]} points")
        gt_arrays = self._gt_arrays(gt) if gt is not None else None
        self._write_sensors(i, frame)
        if gt_arrays is not None:
            (self.out_dir / "gt").mkdir(exist_ok=True)
            np.savez_compressed(self.out_dir / "gt" / f"{i:06d}.npz", **gt_arrays)
            self.has_gt = True
        entry = {"index": i, "frame_id": int(frame.frame_id), "t_capture_us": int(frame.t_capture_us),
                 "clouds": counts, "images": sorted(frame.images), "gt": gt is not None,
                 "pose2d": bool(frame.pose2d), "clouds_in_court_frame": bool(frame.clouds_in_court_frame)}
        self._index.write(json.dumps(entry) + "\n")
        self._index.flush()
        self._t0 = int(frame.t_capture_us) if self._t0 is None else self._t0
        self._t1 = int(frame.t_capture_us)
        self.count += 1
        if self.count == 1 or self.count % 50 == 0:
            self._write_meta()

    def _check_frame(self, frame: SensorFrame) -> None:
        """Every cloud and image of ``frame`` belongs to the rig, every cloud is (N, >=3)."""
        node_ids = {n.node_id for n in self.rig.nodes}
        cam_ids = {c.camera_id for c in self.rig.cameras}
        for nid, pts in frame.clouds.items():
            if nid not in node_ids:
                raise SensorFileError(self.out_dir, f"frame {frame.frame_id}: cloud of node '{nid}', which the rig "
                                      "does not have")
            shape = np.shape(pts)
            if len(shape) != 2 or shape[1] < 3:
                raise SensorFileError(self.out_dir, f"frame {frame.frame_id}: cloud '{nid}' has shape {shape}, "
                                      "expected (N, 4)")
        for cid in frame.images:
            if cid not in cam_ids:
                raise SensorFileError(self.out_dir, f"frame {frame.frame_id}: image of camera '{cid}', which the "
                                      "rig does not have")

    def _write_sensors(self, i: int, frame: SensorFrame) -> None:
        """Frame ``i``'s clouds, images and 2D poses."""
        for nid, pts in frame.clouds.items():
            d = self.out_dir / "clouds" / nid
            d.mkdir(parents=True, exist_ok=True)
            write_pcd(d / f"{i:06d}.pcd", np.asarray(pts))
        for cid, img in frame.images.items():
            d = self.out_dir / "images" / cid
            d.mkdir(parents=True, exist_ok=True)
            write_image(d / f"{i:06d}{self.image_ext}", img, self.jpeg_quality)
        if frame.pose2d:
            arrays = {}
            for cid, arr in frame.pose2d.items():
                arrays[f"pose2d/{cid}"] = np.asarray(arr, dtype=np.float32).reshape(-1, 15, 3)
                ids = frame.pose2d_ids.get(cid)
                arrays[f"ids/{cid}"] = (np.asarray(ids, dtype=np.int64) if ids is not None
                                        else np.full(len(arrays[f"pose2d/{cid}"]), -1, np.int64))
            (self.out_dir / "pose2d").mkdir(exist_ok=True)
            np.savez(self.out_dir / "pose2d" / f"{i:06d}.npz", **arrays)

    def _gt_arrays(self, gt: GroundTruth) -> dict[str, np.ndarray]:
        try:
            return self._gt_arrays_unchecked(gt)
        except ValueError as exc:
            raise SensorFileError(self.out_dir, f"frame {gt.frame_id}: a ground-truth array has the wrong "
                                  f"shape: {exc}") from None

    @staticmethod
    def _gt_arrays_unchecked(gt: GroundTruth) -> dict[str, np.ndarray]:
        p = len(gt.player_ids)
        arrays = {"player_ids": np.asarray(gt.player_ids, np.int64).reshape(p),
                  "boxes": np.asarray(gt.boxes, np.float64).reshape(p, 7),
                  "joints": np.asarray(gt.joints, np.float64).reshape(p, 15, 3),
                  "on_court": np.asarray(gt.on_court, bool).reshape(p),
                  "frame_id": np.int64(gt.frame_id), "t_capture_us": np.int64(gt.t_capture_us)}
        if gt.teams is not None:
            arrays["teams"] = np.asarray(gt.teams, np.int64).reshape(p)
        for cid, b in gt.boxes2d.items():
            arrays[f"boxes2d/{cid}"] = np.asarray(b, np.float64).reshape(p, 4)
        for cid, v in gt.visibility.items():
            arrays[f"visibility/{cid}"] = np.asarray(v, np.float64).reshape(p)
        for nid, lab in gt.point_labels.items():
            lab = np.asarray(lab, np.int32).reshape(-1)
            arrays[f"point_labels/{nid}"] = lab
        return arrays

    def close(self) -> None:
        """Finish meta.json (frame count, times) and close the index."""
        if not self._index.closed:
            self._index.close()
            self._write_meta()

    def __enter__(self) -> SequenceWriter:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def _load_npz(path: Path) -> dict[str, np.ndarray]:
    try:
        with np.load(path, allow_pickle=False) as z:
            return {k: z[k] for k in z.files}
    except FileNotFoundError:
        raise SensorFileError(path, "no such file") from None
    except (zipfile.BadZipFile, EOFError, ValueError, OSError, KeyError) as exc:
        raise SensorFileError(path, f"not a readable .npz file (truncated or corrupt): {exc}") from None


class SequenceDataset(Dataset):
    """Reads a Courtside sequence directory written by ``SequenceWriter``."""

    format = "courtside"

    def __init__(self, root: str | Path):
        """Open a sequence (reads rig.yaml, meta.json and frames.jsonl).

        Raises:
            CalibrationError: a bad rig.yaml; SensorFileError: a bad meta.json or frames.jsonl.
        """
        root = Path(root)
        rig_path = root / "rig.yaml" if (root / "rig.yaml").is_file() else root / "rig.json"
        super().__init__(root, read_rig(rig_path))
        meta_path = root / "meta.json"
        try:
            self.meta = json.loads(meta_path.read_text())
        except FileNotFoundError:
            raise SensorFileError(meta_path, "no such file") from None
        except (json.JSONDecodeError, UnicodeDecodeError, RecursionError) as exc:
            raise SensorFileError(meta_path, f"not valid JSON: {type(exc).__name__}: {exc}") from None
        if not isinstance(self.meta, dict) or self.meta.get("format") != FORMAT_NAME:
            raise SensorFileError(meta_path, f"field 'format' must be '{FORMAT_NAME}'")
        if int(self.meta.get("version", 0)) > FORMAT_VERSION:
            raise SensorFileError(meta_path, f"format version {self.meta.get('version')} is newer than this "
                                  f"reader ({FORMAT_VERSION})")
        self.image_ext = str(self.meta.get("image_ext", ".jpg"))
        self.entries = self._read_index(root / "frames.jsonl")

    @staticmethod
    def _read_index(path: Path) -> list[dict]:
        try:
            lines = path.read_text().splitlines()
        except FileNotFoundError:
            raise SensorFileError(path, "no such file") from None
        entries = []
        for k, line in enumerate(lines):
            if not line.strip():
                continue
            try:
                entry = json.loads(line)
                _ = int(entry["index"]), int(entry["t_capture_us"]), dict(entry["clouds"])
            except (json.JSONDecodeError, KeyError, TypeError, ValueError, RecursionError) as exc:
                if k == len(lines) - 1:  # a writer killed mid-line: keep the whole frames before it
                    log.warning("%s: ignoring a partial last line", path)
                    break
                raise SensorFileError(path, f"line {k + 1} is not a frame entry: {exc}") from None
            entries.append(entry)
        return entries

    def __len__(self) -> int:
        return len(self.entries)

    @property
    def has_ground_truth(self) -> bool:
        return any(e.get("gt") for e in self.entries)

    def frame_time_us(self, i: int) -> int:
        return int(self.entries[self._check_index(i)]["t_capture_us"])

    def point_counts(self, i: int) -> dict[str, int]:
        return {k: int(v) for k, v in self.entries[self._check_index(i)]["clouds"].items()}

    def frame(self, i: int) -> SensorFrame:
        i = self._check_index(i)
        e = self.entries[i]
        idx = int(e["index"])
        clouds = {}
        for nid, count in e["clouds"].items():
            path = self.root / "clouds" / nid / f"{idx:06d}.pcd"
            pts = read_pcd(path).xyzi()
            if len(pts) != int(count):
                raise SensorFileError(path, f"holds {len(pts)} points, frames.jsonl says {count}")
            bad = int((~np.isfinite(pts)).any(axis=1).sum())
            if bad:
                raise SensorFileError(path, f"{bad} of {len(pts)} points have a non-finite value")
            clouds[nid] = pts
        images = {cid: read_image(self.root / "images" / cid / f"{idx:06d}{self.image_ext}")
                  for cid in e.get("images", [])}
        pose2d, pose2d_ids = {}, {}
        if e.get("pose2d"):
            path = self.root / "pose2d" / f"{idx:06d}.npz"
            arrays = _load_npz(path)
            for key, arr in arrays.items():
                kind, _, cid = key.partition("/")
                if kind == "pose2d":
                    if arr.ndim != 3 or arr.shape[1:] != (15, 3):
                        raise SensorFileError(path, f"field '{key}' has shape {arr.shape}, expected (P, 15, 3)")
                    pose2d[cid] = arr.astype(np.float64)
                elif kind == "ids":
                    pose2d_ids[cid] = arr.astype(np.int64)
        return SensorFrame(frame_id=int(e.get("frame_id", idx)), t_capture_us=int(e["t_capture_us"]),
                           clouds=clouds, images=images, rig=self.rig, pose2d=pose2d, pose2d_ids=pose2d_ids,
                           clouds_in_court_frame=bool(e.get("clouds_in_court_frame", False)))

    def ground_truth(self, i: int) -> GroundTruth | None:
        i = self._check_index(i)
        e = self.entries[i]
        if not e.get("gt"):
            return None
        path = self.root / "gt" / f"{int(e['index']):06d}.npz"
        a = _load_npz(path)
        for key in ("player_ids", "boxes", "joints", "on_court"):
            if key not in a:
                raise SensorFileError(path, f"field '{key}' is missing")
        p = len(a["player_ids"])
        for key, shape in (("boxes", (p, 7)), ("joints", (p, 15, 3)), ("on_court", (p,))):
            if a[key].shape != shape:
                raise SensorFileError(path, f"field '{key}' has shape {a[key].shape}, expected {shape}")
        gt = GroundTruth(frame_id=int(a.get("frame_id", e.get("frame_id", i))),
                         t_capture_us=int(a.get("t_capture_us", e["t_capture_us"])),
                         player_ids=a["player_ids"].astype(np.int64), boxes=a["boxes"].astype(np.float64),
                         joints=a["joints"].astype(np.float64), on_court=a["on_court"].astype(bool),
                         teams=a["teams"].astype(np.int64) if "teams" in a else None)
        for key, arr in a.items():
            kind, _, name = key.partition("/")
            if kind == "boxes2d":
                gt.boxes2d[name] = arr
            elif kind == "visibility":
                gt.visibility[name] = arr
            elif kind == "point_labels":
                gt.point_labels[name] = arr.astype(np.int32)
        return gt

    def player_ids(self) -> np.ndarray:
        """Distinct ground-truth player ids over the whole sequence (reads only that array per frame)."""
        ids: set[int] = set()
        for e in self.entries:
            if not e.get("gt"):
                continue
            path = self.root / "gt" / f"{int(e['index']):06d}.npz"
            try:
                with np.load(path, allow_pickle=False) as z:
                    ids.update(int(v) for v in z["player_ids"])
            except (OSError, zipfile.BadZipFile, KeyError, ValueError, EOFError) as exc:
                self.errors.append(SensorFileError(path, f"cannot read player_ids: {exc}"))
        return np.array(sorted(ids), dtype=np.int64)
