"""Real 2D detections from files: OpenPose BODY25 JSON and COCO-17 keypoints, mapped to body-15.

Layout: one folder per camera, named by the rig's camera id, holding one JSON file per frame whose name
ends in the frame number (OpenPose's ``<name>_000000000042_keypoints.json``, or ``000042.json``):

    DIR/<camera_id>/<...><frame number>[_keypoints].json

Formats (``fmt``):

- ``openpose``: ``{"people": [{"pose_keypoints_2d": [x, y, c] * 25}, ...]}`` (BODY25; 18-keypoint COCO
  models are refused). Body-15 takes BODY25's neck, nose, mid-hip, shoulders, elbows, wrists, hips,
  knees, ankles directly.
- ``coco``: COCO-17 keypoints as MMPose / RTMPose / ViTPose write them: a COCO results list
  ``[{"keypoints": [x, y, score] * 17, ...}]``, or MMPose's ``{"instance_info": [{"keypoints": [[x, y]]
  * 17, "keypoint_scores": [...]}]}`` (a list of such frames is read as this one frame's instances).
  Neck and mid-hip are the midpoints of the shoulders and hips (`perception.skeleton.coco17_to_body15`).

A keypoint with confidence 0 is missing (x = y = confidence = 0, the project's convention). Use it as the
pose stage's 2D input with ``pose.pose2d_source: openpose:DIR`` / ``coco:DIR`` (`Pose2DFileSource`), or
``Pose2DFiles(DIR, rig, fmt).apply(frame)``.

Raises ``SensorFileError`` (one line naming the file or folder): a folder for a camera the rig lacks,
a file that is not JSON of the format, keypoints of the wrong count.
"""

from __future__ import annotations

import dataclasses
import json
import re
from pathlib import Path

import numpy as np

from perception.errors import SensorFileError
from perception.skeleton import NUM_JOINTS, coco17_to_body15
from perception.types import Rig, SensorFrame

__all__ = ["BODY25_TO_BODY15", "body25_to_body15", "read_openpose_json", "read_coco_json", "Pose2DFiles",
           "Pose2DFileSource", "FORMATS"]

# BODY25 index of each body-15 joint (neck, nose, mid-hip, l-sho, l-elb, l-wri, l-hip, l-knee, l-ank,
# r-sho, r-elb, r-wri, r-hip, r-knee, r-ank)
BODY25_TO_BODY15 = (1, 0, 8, 5, 6, 7, 12, 13, 14, 2, 3, 4, 9, 10, 11)
FORMATS = ("openpose", "coco")
_FRAME = re.compile(r"(\d+)(?:_keypoints)?\.json$")


def body25_to_body15(kp: np.ndarray) -> np.ndarray:
    """(..., 25, 3) BODY25 keypoints -> (..., 15, 3) body-15; missing (confidence 0) joints are zeros."""
    out = np.asarray(kp, np.float64)[..., list(BODY25_TO_BODY15), :].copy()
    out[out[..., 2] <= 0] = 0.0
    return out


def _load(path: Path):
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise SensorFileError(path, f"not readable JSON: {exc}") from None


def read_openpose_json(path: str | Path) -> np.ndarray:
    """(P, 15, 3) body-15 poses of an OpenPose BODY25 file. Raises SensorFileError."""
    path = Path(path)
    data = _load(path)
    people = data.get("people") if isinstance(data, dict) else None
    if not isinstance(people, list):
        raise SensorFileError(path, "not an OpenPose file (no 'people' list)")
    rows = []
    for k, person in enumerate(people):
        kp = np.asarray(person.get("pose_keypoints_2d", []) if isinstance(person, dict) else [], np.float64)
        if kp.size != 75:
            raise SensorFileError(path, f"people[{k}].pose_keypoints_2d has {kp.size} values, expected 75 "
                                  "(BODY25: 25 x [x, y, confidence])")
        rows.append(body25_to_body15(kp.reshape(25, 3)))
    return np.stack(rows) if rows else np.zeros((0, NUM_JOINTS, 3))


def _coco_instances(data, path: Path) -> list[np.ndarray]:
    if isinstance(data, dict) and "instance_info" in data:
        out = []
        for k, inst in enumerate(data["instance_info"]):
            xy = np.asarray(inst.get("keypoints", []), np.float64)
            sc = np.asarray(inst.get("keypoint_scores", []), np.float64).reshape(-1)
            if xy.shape != (17, 2) or sc.size != 17:
                raise SensorFileError(path, f"instance_info[{k}] needs 17 keypoints and 17 keypoint_scores")
            out.append(np.c_[xy, sc])
        return out
    if isinstance(data, list):
        out = []
        for k, inst in enumerate(data):
            if isinstance(inst, dict) and "instance_info" in inst:
                out += _coco_instances(inst, path)
                continue
            kp = np.asarray(inst.get("keypoints", []) if isinstance(inst, dict) else [], np.float64).reshape(-1)
            if kp.size != 51:
                raise SensorFileError(path, f"[{k}].keypoints has {kp.size} values, expected 51 (COCO-17 x 3)")
            out.append(kp.reshape(17, 3))
        return out
    raise SensorFileError(path, "not COCO keypoints (a results list or MMPose instance_info)")


def read_coco_json(path: str | Path) -> np.ndarray:
    """(P, 15, 3) body-15 poses of a COCO-17 keypoint file (results list or MMPose). Raises SensorFileError."""
    path = Path(path)
    inst = _coco_instances(_load(path), path)
    if not inst:
        return np.zeros((0, NUM_JOINTS, 3))
    coco = np.stack(inst)
    missing = coco[..., 2] <= 0
    out = coco17_to_body15(coco)
    for a, b, j in ((5, 6, 0), (11, 12, 2)):  # a midpoint needs both of its keypoints
        gone = missing[:, a] | missing[:, b]
        out[gone, j] = 0.0
    out[out[..., 2] <= 0] = 0.0
    return out


class Pose2DFiles:
    """Per-frame 2D poses of every camera, read from ``DIR/<camera_id>/`` (module docstring).

    Raises:
        SensorFileError: ``root`` is not a folder, a sub-folder names a camera the rig lacks, an unknown
            format.
    """

    def __init__(self, root: str | Path, rig: Rig, fmt: str = "openpose"):
        self.root = Path(root)
        if fmt not in FORMATS:
            raise SensorFileError(self.root, f"unknown 2D format '{fmt}'; known: {', '.join(FORMATS)}")
        if not self.root.is_dir():
            raise SensorFileError(self.root, "no such folder of 2D poses")
        self.fmt = fmt
        self.rig = rig
        cams = {c.camera_id for c in rig.cameras}
        self.files: dict[str, dict[int, Path]] = {}
        for d in sorted(p for p in self.root.iterdir() if p.is_dir()):
            if d.name not in cams:
                raise SensorFileError(d, f"2D poses of camera '{d.name}', which rig '{rig.name}' does not have "
                                      f"(its cameras: {', '.join(sorted(cams))})")
            frames = {}
            for f in d.glob("*.json"):
                m = _FRAME.search(f.name)
                if m:
                    frames[int(m.group(1))] = f
            self.files[d.name] = frames

    def pose2d(self, frame_number: int) -> dict[str, np.ndarray]:
        """camera_id -> (P, 15, 3) poses of one frame (cameras without a file for it are left out)."""
        read = read_openpose_json if self.fmt == "openpose" else read_coco_json
        return {cid: read(files[frame_number]).astype(np.float32) for cid, files in self.files.items()
                if frame_number in files}

    def apply(self, frame: SensorFrame) -> SensorFrame:
        """The frame with its 2D poses replaced by the files' for its ``frame_id`` (ids unknown: -1)."""
        p = self.pose2d(int(frame.frame_id))
        return dataclasses.replace(frame, pose2d=p, pose2d_ids={c: np.full(len(v), -1, np.int64) for c, v in p.items()})


class Pose2DFileSource:
    """A `perception.pose.pose2d_source.Pose2DSource` reading files (``openpose:DIR`` / ``coco:DIR``)."""

    def __init__(self, spec: str, rig: Rig):
        fmt, _, root = spec.partition(":")
        self.name = spec
        self.files = Pose2DFiles(root, rig, fmt)

    def detect(self, frame: SensorFrame, boxes: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
        """The files' poses of ``frame.frame_id`` (their own rows, not one per box)."""
        return self.files.pose2d(int(frame.frame_id))

    def close(self) -> None:
        """Nothing to release."""
