"""Livox SDK 2 (Mid-360, HAP) wire formats (Livox-SDK2 ``livox_lidar_def.h``, ``sdk_core/comm``): decode the
point packets, pack and parse the control frames of discovery. No I/O.

Point packet (``LivoxLidarEthernetPacket``), packed little-endian::

    header 36 B   uint8 version; uint16 length; uint16 time_interval (0.1 us: the packet's time span);
                  uint16 dot_num; uint16 udp_cnt; uint8 frame_cnt; uint8 data_type; uint8 time_type;
                  uint8 rsvd[12]; uint32 crc32; uint64 timestamp (ns; time_type 0 no sync, 1 PTP/gPTP, 2 GPS)
    data          dot_num points of data_type:
                    0  IMU                    24 B  float gyro x, y, z (rad/s), acc x, y, z (g): skipped
                    1  Cartesian, high        14 B  int32 x, y, z (mm); uint8 reflectivity, tag
                    2  Cartesian, low          8 B  int16 x, y, z (cm); uint8 reflectivity, tag
                    3  spherical              10 B  uint32 depth (mm); uint16 theta, phi (0.01 deg); refl, tag

Point ``k`` is ``k * time_interval * 100 / dot_num`` ns after the stamp. The packet's ``crc32`` is not
checked (which bytes it covers is not stated in the public headers).

Control frame (``LivoxLidarCmdPacket``)::

    uint8 sof = 0xAA; uint8 version = 0; uint16 length; uint32 seq_num; uint16 cmd_id; uint8 cmd_type
    (0 request, 1 acknowledge); uint8 sender_type (0 host, 1 LiDAR); uint8 rsvd[6]; uint16 crc16_h
    (CRC-16/CCITT-FALSE of the 18 bytes before it); uint32 crc32_d (CRC-32 of the data, 0 without data);
    data

Discovery: the host broadcasts a search request (cmd_id 0x0000, no data) to port 56000; each LiDAR answers
with ``uint8 ret_code; uint8 dev_type; char sn[16]; uint8 lidar_ip[4]; uint16 cmd_port``.
"""

from __future__ import annotations

import socket
import struct
import zlib
from dataclasses import dataclass

import numpy as np

from perception.errors import ProtocolError
from perception.io.livox.packets import DecodedPoints

__all__ = ["SDK2_HEADER_SIZE", "SDK2_POINT_SIZE", "decode_sdk2_packets", "encode_sdk2_packet", "crc16_ccitt",
           "pack_cmd", "parse_cmd", "Sdk2Cmd", "pack_search", "parse_search_ack", "pack_search_ack",
           "DETECTION_PORT", "CMD_SEARCH"]

SDK2_HEADER_SIZE = 36
SDK2_POINT_SIZE = {0: 24, 1: 14, 2: 8, 3: 10}
DETECTION_PORT = 56000
CMD_SEARCH = 0x0000
_HDR = np.dtype([("version", "u1"), ("length", "<u2"), ("time_interval", "<u2"), ("dot_num", "<u2"),
                 ("udp_cnt", "<u2"), ("frame_cnt", "u1"), ("data_type", "u1"), ("time_type", "u1"),
                 ("rsvd", "u1", (12,)), ("crc32", "<u4"), ("ts", "<u8")])
_REC = {1: np.dtype([("x", "<i4"), ("y", "<i4"), ("z", "<i4"), ("r", "u1"), ("t", "u1")]),
        2: np.dtype([("x", "<i2"), ("y", "<i2"), ("z", "<i2"), ("r", "u1"), ("t", "u1")]),
        3: np.dtype([("d", "<u4"), ("th", "<u2"), ("ph", "<u2"), ("r", "u1"), ("t", "u1")])}
assert _HDR.itemsize == SDK2_HEADER_SIZE and all(_REC[k].itemsize == SDK2_POINT_SIZE[k] for k in _REC)


def _xyz(dt: int, rec: np.ndarray) -> np.ndarray:
    out = np.empty((len(rec), 3), np.float32)
    if dt == 3:
        th = rec["th"].astype(np.float32) * np.float32(np.pi / 18000.0)
        ph = rec["ph"].astype(np.float32) * np.float32(np.pi / 18000.0)
        d = rec["d"].astype(np.float32) * np.float32(1e-3)
        out[:, 0] = d * np.sin(th) * np.cos(ph)
        out[:, 1] = d * np.sin(th) * np.sin(ph)
        out[:, 2] = d * np.cos(th)
    else:
        scale = np.float32(1e-3 if dt == 1 else 1e-2)
        for c, axis in enumerate("xyz"):
            out[:, c] = rec[axis] * scale
    return out


def decode_sdk2_packets(buffer: bytes, offsets: np.ndarray, lengths: np.ndarray) -> DecodedPoints:
    """Decode SDK 2 point packets (see the module docstring) into ``DecodedPoints``.

    A packet shorter than its header, whose ``length`` field or ``dot_num`` disagrees with its size, or of an
    unknown data type is counted in ``errors`` and skipped; IMU packets are counted in ``imu``. Nothing raises.
    """
    raw = np.frombuffer(buffer, np.uint8)
    errors: dict[str, int] = {}
    parts, imu, imu_idx = [], 0, []
    for j, (o, n) in enumerate(zip(np.asarray(offsets).tolist(), np.asarray(lengths).tolist(), strict=True)):
        if n < SDK2_HEADER_SIZE or o < 0 or o + n > len(raw):
            errors["bad_length"] = errors.get("bad_length", 0) + 1
            continue
        hdr = raw[o:o + SDK2_HEADER_SIZE].view(_HDR)[0]
        dt, dots = int(hdr["data_type"]), int(hdr["dot_num"])
        if dt not in SDK2_POINT_SIZE:
            errors["unknown_data_type"] = errors.get("unknown_data_type", 0) + 1
            continue
        if int(hdr["length"]) != n or SDK2_HEADER_SIZE + dots * SDK2_POINT_SIZE[dt] != n:
            errors["bad_length"] = errors.get("bad_length", 0) + 1
            continue
        if dt == 0:
            imu += 1
            imu_idx.append(j)
            continue
        rec = raw[o + SDK2_HEADER_SIZE:o + n].view(_REC[dt])
        step = int(hdr["time_interval"]) * 100 / max(dots, 1)
        t0 = int(hdr["ts"])
        parts.append((j, rec, t0, (t0 + np.arange(dots) * step).astype(np.int64), int(hdr["time_type"])))
    if not parts:
        out = DecodedPoints.empty()
        out.errors, out.imu, out.imu_index = errors, imu, np.asarray(imu_idx, np.int64)
        return out
    dts = {j: int(raw[offsets[j] + 10]) for j, *_ in parts}
    xyz = np.concatenate([_xyz(dts[j], rec) for j, rec, *_ in parts])
    out = DecodedPoints(
        xyz, np.concatenate([rec["r"] for _j, rec, *_ in parts]), np.concatenate([rec["t"] for _j, rec, *_ in parts]),
        np.concatenate([t for *_x, t, _tt in parts]),
        np.concatenate([np.full(len(rec), j, np.int32) for j, rec, *_ in parts]),
        np.array([[j, 0, 0, tt, t0] for j, _rec, t0, _t, tt in parts], np.int64),
        np.zeros(len(parts), np.uint32), errors, imu)
    out.imu_index = np.asarray(imu_idx, np.int64)
    return out


def encode_sdk2_packet(data_type: int, records: np.ndarray, timestamp_ns: int, time_interval: int = 1000,
                       time_type: int = 0, udp_cnt: int = 0, frame_cnt: int = 0) -> bytes:
    """One SDK 2 point packet of ``records`` (a structured array of the data type's layout)."""
    rec = np.asarray(records).astype(_REC[data_type]) if data_type in _REC else np.asarray(records, "<f4")
    body = rec.tobytes()
    hdr = np.zeros(1, _HDR)
    hdr["version"], hdr["length"], hdr["time_interval"] = 0, SDK2_HEADER_SIZE + len(body), time_interval
    hdr["dot_num"] = len(rec) if data_type in _REC else 1
    hdr["udp_cnt"], hdr["frame_cnt"], hdr["data_type"], hdr["time_type"] = udp_cnt, frame_cnt, data_type, time_type
    hdr["crc32"], hdr["ts"] = zlib.crc32(body), timestamp_ns
    return hdr.tobytes() + body


def sdk2_records(data_type: int) -> np.dtype:
    """The numpy dtype of one point of ``data_type`` (1, 2 or 3)."""
    return _REC[data_type]


def crc16_ccitt(data: bytes) -> int:
    """CRC-16/CCITT-FALSE (poly 0x1021, init 0xFFFF, not reflected, no final xor)."""
    c = 0xFFFF
    for b in data:
        c ^= b << 8
        for _ in range(8):
            c = ((c << 1) ^ 0x1021) & 0xFFFF if c & 0x8000 else (c << 1) & 0xFFFF
    return c


@dataclass(frozen=True)
class Sdk2Cmd:
    seq: int
    cmd_id: int
    cmd_type: int  # 0 request, 1 acknowledge
    sender_type: int  # 0 host, 1 LiDAR
    data: bytes


_CMD = struct.Struct("<BBHIHBB6s")


def pack_cmd(seq: int, cmd_id: int, cmd_type: int, sender_type: int, data: bytes = b"") -> bytes:
    """One SDK 2 control frame with both CRCs."""
    head = _CMD.pack(0xAA, 0, _CMD.size + 6 + len(data), seq, cmd_id, cmd_type, sender_type, bytes(6))
    return head + struct.pack("<HI", crc16_ccitt(head), zlib.crc32(data) if data else 0) + data


def parse_cmd(buf: bytes) -> Sdk2Cmd:
    """Parse and check one SDK 2 control frame.

    Raises:
        ProtocolError: too short, a bad start byte, length or CRC.
    """
    if len(buf) < 24:
        raise ProtocolError("livox2.control", f"{len(buf)} bytes: shorter than a control frame (24)")
    sof, _ver, length, seq, cmd_id, cmd_type, sender, _rsvd = _CMD.unpack_from(buf, 0)
    if sof != 0xAA:
        raise ProtocolError("livox2.control.sof", f"start byte 0x{sof:02X}, expected 0xAA")
    if length != len(buf):
        raise ProtocolError("livox2.control.length", f"says {length} bytes, the datagram has {len(buf)}")
    crc16, crc32 = struct.unpack_from("<HI", buf, 18)
    if crc16 != crc16_ccitt(buf[:18]):
        raise ProtocolError("livox2.control.crc16_h", "CRC-16 of the header does not match")
    data = bytes(buf[24:])
    if crc32 != (zlib.crc32(data) if data else 0):
        raise ProtocolError("livox2.control.crc32_d", "CRC-32 of the data does not match")
    return Sdk2Cmd(seq, cmd_id, cmd_type, sender, data)


def pack_search(seq: int = 0) -> bytes:
    """The host's discovery broadcast (to port 56000)."""
    return pack_cmd(seq, CMD_SEARCH, 0, 0)


def pack_search_ack(seq: int, dev_type: int, serial: str, ip: str, cmd_port: int) -> bytes:
    """A LiDAR's answer to the search (what an emulator or a test sends)."""
    data = struct.pack("<BB16s4sH", 0, dev_type, serial.encode("ascii")[:16], socket.inet_aton(ip), cmd_port)
    return pack_cmd(seq, CMD_SEARCH, 1, 1, data)


def parse_search_ack(frame: Sdk2Cmd) -> tuple[int, str, str, int]:
    """(device type, serial, LiDAR IP, command port) of a search acknowledgement.

    Raises:
        ProtocolError: not a search acknowledgement, or its data is short.
    """
    if frame.cmd_id != CMD_SEARCH or frame.cmd_type != 1 or len(frame.data) < 24:
        raise ProtocolError("livox2.search", "not a search acknowledgement of 24 data bytes")
    _ret, dev_type, sn, ip, port = struct.unpack_from("<BB16s4sH", frame.data, 0)
    return dev_type, sn.split(b"\0", 1)[0].decode("ascii", "replace"), socket.inet_ntoa(ip), port
