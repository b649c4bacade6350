"""Livox ``.lvx`` v1.1 files (Livox-SDK ``sample/lidar_lvx_file/lvx_file.h``): read and write.

Layout, packed little-endian::

    public header   24 B  char signature[16] = "livox_tech" NUL-padded; uint8 version[4] = 1,1,0,0;
                          uint32 magic = 0xAC0EA767
    private header   5 B  uint32 frame_duration (ms, default 50); uint8 device_count
    device info     59 B  x device_count: uint8 lidar_broadcast_code[16], hub_broadcast_code[16];
                          uint8 device_index, device_type (Mid-40 = 1), extrinsic_enable;
                          float roll, pitch, yaw (deg); float x, y, z (m)
    frames               frame header 24 B: uint64 current_offset, next_offset, frame_index (absolute file
                          offsets), then packages up to next_offset:
                          package header 19 B: uint8 device_index, version, port_id, lidar_index, rsvd;
                          uint32 error_code; uint8 timestamp_type, data_type; uint8 timestamp[8]
                          then the points of data_type: the package after its device_index byte is
                          one SDK 1 point packet, decoded by ``perception.io.livox.packets`` (every
                          data type: Cartesian / spherical, single / dual / triple return; IMU skipped)

The writer emits data_type 0 packages of 100 points (a last partial package is padded with (0, 0, 0)
points, which the reader drops by default: Livox marks "no return" with zeros too).
"""

from __future__ import annotations

import logging
import struct
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from perception.errors import SensorFileError, TruncatedFileError
from perception.io.livox.packets import POINT_LAYOUT, decode_packets, packet_size

__all__ = ["LvxDevice", "LvxFrame", "LvxFile", "LvxWriter", "read_lvx", "write_lvx", "LVX_MAGIC", "DEVICE_TYPE_MID40"]

log = logging.getLogger(__name__)

LVX_MAGIC = 0xAC0EA767
DEVICE_TYPE_MID40 = 1
_SIGNATURE = b"livox_tech"
_PUBLIC = struct.Struct("<16s4BI")
_PRIVATE = struct.Struct("<IB")
_DEVICE = struct.Struct("<16s16s3B6f")
_FRAME = struct.Struct("<3Q")
_PACKAGE = struct.Struct("<5BI2B8s")
# data_type -> (points per package, bytes per point)
_CART0 = np.dtype([("x", "<i4"), ("y", "<i4"), ("z", "<i4"), ("r", "u1")])


@dataclass(frozen=True)
class LvxDevice:
    """One device-info block: a LiDAR and its extrinsic."""

    device_index: int
    lidar_code: str = ""  # broadcast code (serial), up to 15 characters
    hub_code: str = ""
    device_type: int = DEVICE_TYPE_MID40
    extrinsic_enable: bool = False
    rpy_deg: tuple[float, float, float] = (0.0, 0.0, 0.0)  # roll, pitch, yaw
    xyz_m: tuple[float, float, float] = (0.0, 0.0, 0.0)


@dataclass
class LvxFrame:
    """One frame: per device index the points (N, 4) float32 x, y, z (m), reflectivity (0..255)."""

    frame_index: int
    points: dict[int, np.ndarray] = field(default_factory=dict)
    timestamp_ns: int = 0  # timestamp of the frame's first package (timestamp_type 0: ns)


@dataclass
class LvxFile:
    """A whole .lvx file."""

    frame_duration_ms: int
    devices: tuple[LvxDevice, ...]
    frames: list[LvxFrame]


def _code(raw: bytes) -> str:
    return raw.split(b"\0", 1)[0].decode("ascii", errors="replace")


def read_lvx(path: str | Path, drop_zeros: bool = True) -> LvxFile:
    """Read a Livox .lvx v1.1 file.

    Args:
        path: the .lvx file.
        drop_zeros: drop (0, 0, 0) points (no return / padding).

    Returns:
        The devices and every frame's points (metres, signed, in each device's own frame).

    Raises:
        SensorFileError: wrong signature, magic or version, a bad offset or an unknown data type.
        TruncatedFileError: the file ends inside a header, a frame or a package.
    """
    p = Path(path)
    try:
        blob = p.read_bytes()
    except FileNotFoundError:
        raise SensorFileError(p, "no such file") from None
    except OSError as exc:
        raise SensorFileError(p, f"cannot read: {exc.strerror}") from None
    duration, devices, pos = _read_headers(p, blob)
    frames, skipped = _read_frames(p, blob, pos, drop_zeros)
    if skipped:
        log.info("%s: skipped %d IMU or undecodable packages", p, skipped)
    return LvxFile(int(duration), tuple(devices), frames)


def _read_headers(p: Path, blob: bytes) -> tuple[int, list[LvxDevice], int]:
    """(duration, devices, offset of the first frame) from the public and private headers."""
    size = len(blob)
    if size < _PUBLIC.size:
        raise TruncatedFileError(p, f"{size} bytes: shorter than the 24-byte public header")
    sig, v0, v1, v2, v3, magic = _PUBLIC.unpack_from(blob, 0)
    if not sig.startswith(_SIGNATURE):
        raise SensorFileError(p, f"not an .lvx file (signature {sig.rstrip(bytes(1))!r}, expected 'livox_tech')")
    if magic != LVX_MAGIC:
        raise SensorFileError(p, f"bad magic 0x{magic:08X} (expected 0x{LVX_MAGIC:08X})")
    if (v0, v1) != (1, 1):
        raise SensorFileError(p, f"lvx version {v0}.{v1}.{v2}.{v3} is not supported (only 1.1)")
    pos = _PUBLIC.size
    if size < pos + _PRIVATE.size:
        raise TruncatedFileError(p, "the file ends inside the private header")
    duration, count = _PRIVATE.unpack_from(blob, pos)
    pos += _PRIVATE.size
    if size < pos + count * _DEVICE.size:
        raise TruncatedFileError(p, f"the file ends inside the {count} device-info blocks")
    devices = []
    for _ in range(count):
        lc, hc, idx, dtype, ext, roll, pitch, yaw, x, y, z = _DEVICE.unpack_from(blob, pos)
        pos += _DEVICE.size
        devices.append(LvxDevice(idx, _code(lc), _code(hc), dtype, bool(ext), (roll, pitch, yaw), (x, y, z)))
    return duration, devices, pos


def _read_frames(p: Path, blob: bytes, pos: int, drop_zeros: bool) -> tuple[list[LvxFrame], int]:
    """Every frame from ``pos`` to the end, and the number of packages skipped."""
    size = len(blob)
    frames = []
    skipped = 0
    while pos < size:
        if size < pos + _FRAME.size:
            raise TruncatedFileError(p, f"the file ends inside the header of frame {len(frames)} at byte {pos}")
        cur, nxt, fidx = _FRAME.unpack_from(blob, pos)
        if cur != pos:
            raise SensorFileError(p, f"frame {len(frames)} says it starts at byte {cur}, found at {pos}")
        if nxt <= cur:
            raise SensorFileError(p, f"frame {fidx} has next_offset {nxt} <= its own offset {cur}")
        if nxt > size:
            raise TruncatedFileError(p, f"frame {fidx} ends at byte {nxt}, the file has {size}")
        frame, n_skip = _read_frame(p, blob, pos + _FRAME.size, nxt, fidx, drop_zeros)
        skipped += n_skip
        frames.append(frame)
        pos = nxt
    return frames, skipped


def _read_frame(path: Path, blob: bytes, start: int, end: int, fidx: int,
                drop_zeros: bool) -> tuple[LvxFrame, int]:
    """One frame's packages through the shared SDK 1 packet decoder (``perception.io.livox.packets``)."""
    offsets, devs = [], []
    pos = start
    while pos < end:
        if end < pos + _PACKAGE.size:
            raise TruncatedFileError(path, f"frame {fidx} ends inside a package header at byte {pos}")
        dtype = blob[pos + 10]
        if dtype not in POINT_LAYOUT:
            raise SensorFileError(path, f"frame {fidx}, byte {pos}: unknown package data_type {dtype}")
        size = packet_size(dtype)
        if end < pos + 1 + size:
            raise TruncatedFileError(path, f"frame {fidx} ends inside a data_type {dtype} package at byte {pos}")
        offsets.append(pos + 1)
        devs.append(blob[pos])
        pos += 1 + size
    if not offsets:
        return LvxFrame(int(fidx), {}, 0), 0
    off = np.asarray(offsets, np.int64)
    lengths = np.array([packet_size(blob[o + 9]) for o in offsets], np.int64)
    dec = decode_packets(blob, off, lengths)
    if drop_zeros:
        dec = dec.nonzero()
    dev = np.asarray(devs, np.int64)[dec.packet]
    points = {}
    for d in np.unique(dev).tolist():
        keep = dev == d
        out = np.empty((int(keep.sum()), 4), np.float32)
        out[:, :3] = dec.xyz[keep]
        out[:, 3] = dec.reflectivity[keep]
        points[int(d)] = out
    ts = int.from_bytes(blob[start + 11:start + 19], "little")
    bad = sum(dec.errors.values())
    return LvxFrame(int(fidx), points, ts), dec.imu + bad


def _header(devices, frame_duration_ms: int) -> bytes:
    out = bytearray()
    out += _PUBLIC.pack(_SIGNATURE.ljust(16, b"\0"), 1, 1, 0, 0, LVX_MAGIC)
    out += _PRIVATE.pack(int(frame_duration_ms), len(devices))
    for d in devices:
        out += _DEVICE.pack(d.lidar_code.encode("ascii")[:15].ljust(16, b"\0"),
                            d.hub_code.encode("ascii")[:15].ljust(16, b"\0"), d.device_index, d.device_type,
                            int(d.extrinsic_enable), *map(float, d.rpy_deg), *map(float, d.xyz_m))
    return bytes(out)


def _frame_body(fi: int, frame: LvxFrame, known: set[int]) -> bytes:
    period_ns = 10_000  # 100 points at 100,000 pts/s: one package every 1 ms; stamp packages 10 us apart
    body = bytearray()
    stamp = int(frame.timestamp_ns)
    for dev, pts in sorted(frame.points.items()):
        if dev not in known:
            raise ValueError(f"frame {fi} has points for device {dev}, which is not in the device list")
        pts = np.asarray(pts, dtype=np.float64)
        mm = np.round(pts[:, :3] * 1000.0)
        if mm.size and (mm.max() > 2**31 - 1 or mm.min() < -(2**31)):
            raise ValueError(f"frame {fi}, device {dev}: a coordinate does not fit int32 millimetres")
        n = len(pts)
        npk = -(-n // 100)
        arr = np.zeros((npk * 100,), _CART0)
        arr["x"][:n], arr["y"][:n], arr["z"][:n] = mm[:, 0], mm[:, 1], mm[:, 2]
        if pts.shape[1] > 3:
            arr["r"][:n] = np.clip(np.round(pts[:, 3]), 0, 255)
        arr = arr.reshape(npk, 100)
        for k in range(npk):
            body += _PACKAGE.pack(dev, 5, 0, 0, 0, 0, 0, 0, (stamp + k * period_ns).to_bytes(8, "little"))
            body += arr[k].tobytes()
    return bytes(body)


class LvxWriter:
    """An .lvx v1.1 file written frame by frame (a live recording): ``write(frame)``, then ``close()``.

    Raises (from ``write``):
        ValueError: a frame names a device index that is not in ``devices``, or a coordinate does not fit
            int32 millimetres.
    """

    def __init__(self, path: str | Path, devices, frame_duration_ms: int = 50):
        self._known = {d.device_index for d in devices}
        self._f = open(path, "wb")  # noqa: SIM115 - kept open across writes, closed by close()
        self._f.write(_header(devices, frame_duration_ms))
        self.frames = 0

    def write(self, frame: LvxFrame) -> None:
        body = _frame_body(self.frames, frame, self._known)
        cur = self._f.tell()
        self._f.write(_FRAME.pack(cur, cur + _FRAME.size + len(body), frame.frame_index) + body)
        self.frames += 1

    def close(self) -> None:
        self._f.close()

    def __enter__(self) -> LvxWriter:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def write_lvx(path: str | Path, devices: tuple[LvxDevice, ...] | list[LvxDevice], frames: list[LvxFrame],
              frame_duration_ms: int = 50) -> None:
    """Write a Livox .lvx v1.1 file with data_type 0 (Cartesian mm) packages of 100 points.

    Args:
        path: the output file.
        devices: the device-info blocks (their device_index values key ``LvxFrame.points``).
        frames: frames to write; points (N, >=3) metres (column 3 = reflectivity 0..255, else 0).
        frame_duration_ms: the private header's frame duration.

    Raises:
        ValueError: a frame names a device index that is not in ``devices``, or a coordinate does not fit
            int32 millimetres.
    """
    with LvxWriter(path, devices, frame_duration_ms) as w:
        for frame in frames:
            w.write(frame)
