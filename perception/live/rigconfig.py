"""The ``live:`` section of a rig file: which Livox units and camera streams make up each node.

Schema (beside the rig's ``nodes`` and ``cameras``, see ``perception.io.rigfile``)::

    live:
      bind: 127.0.0.1           # local IPv4 address of every LiDAR socket (the host's NIC on a real rig)
      discovery_port: 55000     # where the devices' broadcasts arrive (55000 on a real network)
      latency_ms: 150           # how long a 100 ms window waits for late data before it is released
      timeout_s: 2.0            # a unit silent this long is lost (and reconnected on its next broadcast)
      units:                    # one entry per Livox device (a Mid-100 is three Mid-40 units)
        - serial: 3GGDJ6K00100101   # broadcast code, up to 15 ASCII characters
          node: node0               # a node id of the rig
          rotation: [[1, 0, 0], [0, 1, 0], [0, 0, 1]]   # optional unit -> node (default identity)
          translation: [0, 0, 0]                         # optional, metres
      cameras:                  # one stream per rig camera id
        - id: cam0
          url: rtsp://10.0.0.21/stream1   # rtsp:// H.264, http(s) MJPEG (or a .ts video), tcp:// MPEG-TS,
                                          # a video file, /dev/videoN or a device index

Every key is checked: an unknown key, a bad address or URL, a node or camera the rig does not have
gives one ``ConfigError`` naming the field.
"""

from __future__ import annotations

import ipaddress
import urllib.parse
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from perception.errors import ConfigError
from perception.io.rigfile import read_rig
from perception.live.assembler import UnitMap
from perception.types import Rig

__all__ = ["LiveConfig", "UnitConfig", "CameraStream", "read_live_rig", "live_from_dict", "live_to_dict"]

_TOP = {"bind", "discovery_port", "latency_ms", "timeout_s", "units", "cameras"}
_UNIT = {"serial", "node", "rotation", "translation"}
_CAM = {"id", "url"}


@dataclass(frozen=True)
class UnitConfig:
    serial: str
    node: str
    rotation: np.ndarray
    translation: np.ndarray

    def unit_map(self) -> UnitMap:
        return UnitMap(self.node, self.rotation, self.translation)


@dataclass(frozen=True)
class CameraStream:
    camera_id: str
    url: str


@dataclass(frozen=True)
class LiveConfig:
    bind: str = "127.0.0.1"
    discovery_port: int = 55000
    latency_ms: float = 150.0
    timeout_s: float = 2.0
    units: tuple[UnitConfig, ...] = ()
    cameras: tuple[CameraStream, ...] = ()


def _keys(where: str, data: Any, allowed: set[str]) -> dict:
    if not isinstance(data, dict):
        raise ConfigError(where, "must be a mapping")
    for key in data:
        if key not in allowed:
            raise ConfigError(f"{where}.{key}", f"unknown key (known: {', '.join(sorted(allowed))})")
    return data


def _number(where: str, value: Any, low: float, high: float) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not low <= value <= high:
        raise ConfigError(where, f"must be a number in [{low:g}, {high:g}], got {value!r}")
    return float(value)


def _address(where: str, value: Any) -> str:
    try:
        ip = ipaddress.ip_address(str(value))
    except ValueError:
        raise ConfigError(where, f"{value!r} is not an IP address") from None
    if ip.version != 4:
        raise ConfigError(where, f"{value!r}: Livox SDK 1 speaks IPv4 only")
    return str(ip)


def _url(where: str, value: Any) -> str:
    url = str(value)
    if url.isdigit() or url.startswith("/dev/video"):
        return url
    u = urllib.parse.urlsplit(url)
    if u.scheme in ("http", "https", "rtsp", "rtsps", "tcp"):
        try:
            port = u.port
        except ValueError:
            raise ConfigError(where, f"{url!r} has a bad port") from None
        if not u.hostname:
            raise ConfigError(where, f"{url!r} has no host")
        if u.scheme == "tcp" and port is None:
            raise ConfigError(where, f"{url!r}: a tcp:// stream needs a port")
        return url
    if u.scheme in ("", "file") and Path(u.path).suffix:
        return url
    raise ConfigError(where, f"{url!r} is not an http(s)/rtsp/tcp URL, a video file, /dev/videoN or a device index")


def _matrix(where: str, value: Any, shape: tuple[int, ...]) -> np.ndarray:
    try:
        arr = np.asarray(value, np.float64).reshape(shape)
    except (TypeError, ValueError):
        raise ConfigError(where, f"must be numbers of shape {shape}") from None
    if not np.all(np.isfinite(arr)):
        raise ConfigError(where, "holds a non-finite value")
    if shape == (3, 3) and (np.abs(arr @ arr.T - np.eye(3)).max() > 1e-4 or np.linalg.det(arr) < 0):
        raise ConfigError(where, "is not a rotation matrix")
    return arr


def live_from_dict(data: Any, rig: Rig, where: str = "live") -> LiveConfig:
    """Check and build the live section against its rig.

    Raises:
        ConfigError: an unknown key, a bad value, address or URL, a node or camera not in the rig, a serial
            or camera given twice.
    """
    d = _keys(where, data, _TOP)
    nodes = {n.node_id for n in rig.nodes}
    cams = {c.camera_id for c in rig.cameras}
    units, seen = [], set()
    for i, u in enumerate(d.get("units") or []):
        w = f"{where}.units[{i}]"
        _keys(w, u, _UNIT)
        serial = str(u.get("serial", ""))
        if not serial or len(serial) > 15 or not serial.isascii():
            raise ConfigError(f"{w}.serial", f"must be a broadcast code of 1..15 ASCII characters, got {serial!r}")
        if serial in seen:
            raise ConfigError(f"{w}.serial", f"{serial} is listed twice")
        seen.add(serial)
        node = str(u.get("node", ""))
        if node not in nodes:
            raise ConfigError(f"{w}.node", f"{node!r} is not a node of the rig (nodes: {', '.join(sorted(nodes))})")
        rot = _matrix(f"{w}.rotation", u.get("rotation", np.eye(3).tolist()), (3, 3))
        trans = _matrix(f"{w}.translation", u.get("translation", [0, 0, 0]), (3,))
        units.append(UnitConfig(serial, node, rot, trans))
    streams, seen = [], set()
    for i, c in enumerate(d.get("cameras") or []):
        w = f"{where}.cameras[{i}]"
        _keys(w, c, _CAM)
        cid = str(c.get("id", ""))
        if cid not in cams:
            raise ConfigError(f"{w}.id", f"{cid!r} is not a camera of the rig (cameras: {', '.join(sorted(cams))})")
        if cid in seen:
            raise ConfigError(f"{w}.id", f"{cid} is listed twice")
        seen.add(cid)
        streams.append(CameraStream(cid, _url(f"{w}.url", c.get("url", ""))))
    port = d.get("discovery_port", 55000)
    if isinstance(port, bool) or not isinstance(port, int) or not 0 <= port <= 65535:
        raise ConfigError(f"{where}.discovery_port", f"must be a UDP port 0..65535, got {port!r}")
    return LiveConfig(bind=_address(f"{where}.bind", d.get("bind", "127.0.0.1")), discovery_port=port,
                      latency_ms=_number(f"{where}.latency_ms", d.get("latency_ms", 150), 0, 10_000),
                      timeout_s=_number(f"{where}.timeout_s", d.get("timeout_s", 2.0), 0.1, 600),
                      units=tuple(units), cameras=tuple(streams))


def read_live_rig(path: str | Path) -> tuple[Rig, LiveConfig]:
    """Read a rig file with a ``live`` section.

    Raises:
        CalibrationError: the rig part is bad (see ``perception.io.rigfile``).
        ConfigError: the live section is missing or bad (the message names the file and field).
    """
    p = Path(path)
    rig = read_rig(p)
    data = yaml.safe_load(p.read_text())
    if "live" not in data:
        raise ConfigError(f"{p}: live", "the rig file has no 'live' section (units and camera streams)")
    try:
        return rig, live_from_dict(data["live"], rig)
    except ConfigError as exc:
        raise ConfigError(f"{p}: {exc.field}", exc.reason) from None


def live_to_dict(cfg: LiveConfig) -> dict:
    """The live section as YAML-able data."""
    return {"bind": cfg.bind, "discovery_port": cfg.discovery_port, "latency_ms": cfg.latency_ms,
            "timeout_s": cfg.timeout_s,
            "units": [{"serial": u.serial, "node": u.node, "rotation": u.rotation.tolist(),
                       "translation": u.translation.tolist()} for u in cfg.units],
            "cameras": [{"id": c.camera_id, "url": c.url} for c in cfg.cameras]}

