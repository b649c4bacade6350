"""Rig files: every LiDAR extrinsic and camera calibration of a venue, as YAML or JSON.

Schema (``rig.yaml``)::

    name: basketball-4
    court: basketball            # a name known to perception.geometry.courts
    rate_hz: 10.0
    nodes:                       # LiDARs: sensor -> court, p_court = rotation @ p_sensor + translation
      - id: node0
        model: mid100
        units: 3
        rotation: [[...], [...], [...]]
        translation: [x, y, z]
    cameras:                     # OpenCV: world(court) -> camera X_c = R @ X + T
      - id: cam0
        width: 2048
        height: 1536
        K: [[fx, s, cx], [0, fy, cy], [0, 0, 1]]
        dist: [k1, k2, p1, p2, k3]
        R: [[...], [...], [...]]
        T: [x, y, z]
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from perception.errors import CalibrationError
from perception.geometry.camera import Camera
from perception.types import LidarNode, Rig

__all__ = ["read_rig", "write_rig", "rig_to_dict", "rig_from_dict"]


def _list(a: np.ndarray) -> list:
    return np.asarray(a, dtype=np.float64).tolist()


def rig_to_dict(rig: Rig) -> dict:
    """A Rig as plain YAML/JSON-able data (the schema in this module's docstring)."""
    return {
        "name": rig.name,
        "court": rig.court,
        "rate_hz": float(rig.rate_hz),
        "nodes": [{"id": n.node_id, "model": n.model, "units": int(n.units), "rotation": _list(n.rotation),
                   "translation": _list(n.translation)} for n in rig.nodes],
        "cameras": [{"id": c.camera_id, "width": int(c.width), "height": int(c.height), "K": _list(c.K),
                     "dist": _list(c.dist), "R": _list(c.R), "T": _list(c.T)} for c in rig.cameras],
    }


def _matrix(source: str, where: str, value: Any, shape: tuple[int, ...]) -> np.ndarray:
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise CalibrationError(source, f"field '{where}' is not a numeric array") from None
    if arr.size != int(np.prod(shape)):
        raise CalibrationError(source, f"field '{where}' has {arr.size} values, expected shape {shape}")
    arr = arr.reshape(shape)
    if not np.all(np.isfinite(arr)):
        raise CalibrationError(source, f"field '{where}' holds a non-finite value")
    return arr


def _rotation(source: str, where: str, value: Any) -> np.ndarray:
    r = _matrix(source, where, value, (3, 3))
    if np.abs(r @ r.T - np.eye(3)).max() > 1e-4 or np.linalg.det(r) < 0:
        raise CalibrationError(source, f"field '{where}' is not a rotation matrix (R R^T != I or det < 0)")
    return r


def _get(source: str, data: dict, key: str, where: str) -> Any:
    if not isinstance(data, dict):
        raise CalibrationError(source, f"field '{where}' must be a mapping")
    if key not in data:
        raise CalibrationError(source, f"field '{where}.{key}' is missing" if where else f"field '{key}' is missing")
    return data[key]


def _positive_int(source: str, where: str, value: Any) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value <= 0:
        raise CalibrationError(source, f"field '{where}' must be a positive integer, got {value!r}")
    return value


def rig_from_dict(data: dict, source: str = "<rig>") -> Rig:
    """Build a Rig from the schema's data, checking every field.

    Args:
        data: the parsed file.
        source: the file name used in error messages.

    Raises:
        CalibrationError: a field is missing, has the wrong shape, is not finite, or a rotation is not one.
    """
    if not isinstance(data, dict):
        raise CalibrationError(source, "the rig file's top level must be a mapping")
    name = str(_get(source, data, "name", ""))
    court = _get(source, data, "court", "")
    if not isinstance(court, str):
        raise CalibrationError(source, "field 'court' must be a court name")
    rate = data.get("rate_hz", 10.0)
    if isinstance(rate, bool) or not isinstance(rate, (int, float)) or not math.isfinite(rate) or rate <= 0:
        raise CalibrationError(source, f"field 'rate_hz' must be a positive finite number, got {rate!r}")
    nodes = []
    raw_nodes = data.get("nodes", []) or []
    if not isinstance(raw_nodes, list):
        raise CalibrationError(source, "field 'nodes' must be a list")
    for i, nd in enumerate(raw_nodes):
        w = f"nodes[{i}]"
        nid = str(_get(source, nd, "id", w))
        rot = _rotation(source, f"{w}.rotation", _get(source, nd, "rotation", w))
        trans = _matrix(source, f"{w}.translation", _get(source, nd, "translation", w), (3,))
        units = nd.get("units", 3)
        if isinstance(units, bool) or not isinstance(units, int) or units < 0:
            raise CalibrationError(source, f"field '{w}.units' must be an integer >= 0, got {units!r}")
        nodes.append(LidarNode(nid, rot, trans, str(nd.get("model", "mid100")), units))
    cams = []
    raw_cams = data.get("cameras", []) or []
    if not isinstance(raw_cams, list):
        raise CalibrationError(source, "field 'cameras' must be a list")
    for i, cd in enumerate(raw_cams):
        w = f"cameras[{i}]"
        cid = str(_get(source, cd, "id", w))
        K = _matrix(source, f"{w}.K", _get(source, cd, "K", w), (3, 3))
        if K[0, 0] <= 0 or K[1, 1] <= 0 or abs(K[2, 2] - 1) > 1e-9 or K[1, 0] or K[2, 0] or K[2, 1]:
            raise CalibrationError(source, f"field '{w}.K' is not an intrinsic matrix (fx, fy > 0, last row 0 0 1)")
        dist = _matrix(source, f"{w}.dist", cd.get("dist", [0.0] * 5), (5,))
        R = _rotation(source, f"{w}.R", _get(source, cd, "R", w))
        T = _matrix(source, f"{w}.T", _get(source, cd, "T", w), (3,))
        width = _positive_int(source, f"{w}.width", _get(source, cd, "width", w))
        height = _positive_int(source, f"{w}.height", _get(source, cd, "height", w))
        cams.append(Camera(cid, K, R, T, width, height, dist))
    ids = [n.node_id for n in nodes]
    if len(set(ids)) != len(ids):
        raise CalibrationError(source, "field 'nodes': node ids are not unique")
    ids = [c.camera_id for c in cams]
    if len(set(ids)) != len(ids):
        raise CalibrationError(source, "field 'cameras': camera ids are not unique")
    return Rig(name, court, tuple(nodes), tuple(cams), float(rate))


def read_rig(path: str | Path) -> Rig:
    """Read a rig file (.yaml / .yml / .json).

    Raises:
        CalibrationError: missing file, unparsable text, or a bad field (named in the message).
    """
    p = Path(path)
    try:
        text = p.read_text()
    except FileNotFoundError:
        raise CalibrationError(p, "no such rig file") from None
    except IsADirectoryError:
        raise CalibrationError(p, "is a directory, not a rig file") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise CalibrationError(p, f"cannot read: {exc}") from None
    try:
        data = json.loads(text) if p.suffix.lower() == ".json" else yaml.safe_load(text)
    except (json.JSONDecodeError, yaml.YAMLError) as exc:
        raise CalibrationError(p, f"not valid {'JSON' if p.suffix.lower() == '.json' else 'YAML'}: {exc}") from None
    except RecursionError:
        raise CalibrationError(p, "nested too deeply to be a rig file") from None
    return rig_from_dict(data, str(p))


def write_rig(path: str | Path, rig: Rig) -> None:
    """Write a rig file; JSON for a .json suffix, YAML otherwise."""
    p = Path(path)
    data = rig_to_dict(rig)
    if p.suffix.lower() == ".json":
        p.write_text(json.dumps(data, indent=1))
    else:
        p.write_text(yaml.safe_dump(data, sort_keys=False, default_flow_style=None, width=200))
