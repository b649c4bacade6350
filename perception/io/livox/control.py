"""Livox SDK 1 control frames (Livox-SDK ``sdk_protocol.h`` / ``command_impl.h``): pack and parse, no I/O.

One frame, packed little-endian::

    uint8 sof = 0xAA; uint8 version = 1; uint16 length (whole frame); uint8 packet_type (0 command,
    1 acknowledge, 2 message); uint16 seq_num; uint16 preamble_crc (CRC-16/MCRF4XX, seed 0x4C49, of
    the 7 bytes before it); uint8 cmd_set; uint8 cmd_id; data; uint32 crc (CRC-32, seed 0x564F580A, of
    every byte before it)

The general command set (cmd_set 0) used here:

    id  name            direction                     command data              acknowledge data
    0   broadcast       device -> host :55000 (msg)   char code[16]; uint8 dev_type; uint16 rsvd
    1   handshake       host -> device :65000         uint32 host ip; uint16 data_port, cmd_port,
                                                      sensor_port               uint8 ret_code
    2   device info     host -> device                -                         uint8 ret; uint8 fw[4]
    3   heartbeat       host -> device (1 Hz)         -                         uint8 ret, state, feature;
                                                                                uint32 status
    4   sampling        host -> device                uint8 1 start / 0 stop    uint8 ret_code
    6   disconnect      host -> device                -                         uint8 ret_code
    7   abnormal state  device -> host (msg)          uint32 status

``parse_frame`` raises ``ProtocolError`` (field and reason) for a short frame, a bad start byte,
length or either CRC.
"""

from __future__ import annotations

import socket
import struct
import zlib
from dataclasses import dataclass

from perception.errors import ProtocolError

__all__ = ["ControlFrame", "pack_frame", "parse_frame", "crc16", "crc32", "CMD", "ACK", "MSG",
           "BROADCAST", "HANDSHAKE", "DEVICE_INFO", "HEARTBEAT", "SAMPLING", "DISCONNECT", "ABNORMAL",
           "DISCOVERY_PORT", "COMMAND_PORT", "pack_broadcast", "parse_broadcast", "pack_handshake",
           "parse_handshake", "pack_heartbeat_ack", "parse_heartbeat_ack", "DEVICE_TYPES"]

SOF = 0xAA
VERSION = 1
CRC16_SEED = 0x4C49
CRC32_SEED = 0x564F580A
CMD, ACK, MSG = 0, 1, 2
BROADCAST, HANDSHAKE, DEVICE_INFO, HEARTBEAT, SAMPLING, DISCONNECT, ABNORMAL = 0, 1, 2, 3, 4, 6, 7
DISCOVERY_PORT = 55000
COMMAND_PORT = 65000
DEVICE_TYPES = {0: "hub", 1: "mid40", 2: "tele15", 3: "horizon", 6: "mid70", 7: "avia"}
_PREAMBLE = struct.Struct("<BBHBH")
_WRAP = _PREAMBLE.size + 2 + 2 + 4  # preamble, its crc, cmd_set + cmd_id, crc32


def _crc16_table() -> list[int]:
    table = []
    for b in range(256):
        c = b
        for _ in range(8):
            c = (c >> 1) ^ 0x8408 if c & 1 else c >> 1
        table.append(c)
    return table


_T16 = _crc16_table()


def crc16(data: bytes, seed: int = CRC16_SEED) -> int:
    """CRC-16/MCRF4XX (reflected 0x1021, no final xor) from ``seed``."""
    c = seed
    for b in data:
        c = (c >> 8) ^ _T16[(c ^ b) & 0xFF]
    return c


def crc32(data: bytes, seed: int = CRC32_SEED) -> int:
    """CRC-32 (zlib's) with the SDK's seed as the starting value."""
    return zlib.crc32(data, seed) & 0xFFFFFFFF


@dataclass(frozen=True)
class ControlFrame:
    """One parsed control frame."""

    packet_type: int  # CMD, ACK or MSG
    seq: int
    cmd_set: int
    cmd_id: int
    data: bytes


def pack_frame(packet_type: int, seq: int, cmd_set: int, cmd_id: int, data: bytes = b"") -> bytes:
    """A whole control frame with both CRCs."""
    length = _WRAP + len(data)
    pre = _PREAMBLE.pack(SOF, VERSION, length, packet_type, seq & 0xFFFF)
    body = pre + struct.pack("<H", crc16(pre)) + bytes((cmd_set, cmd_id)) + data
    return body + struct.pack("<I", crc32(body))


def parse_frame(buf: bytes) -> ControlFrame:
    """Parse and check one control frame.

    Raises:
        ProtocolError: too short, wrong start byte, a length that is not the datagram's, a bad CRC.
    """
    if len(buf) < _WRAP:
        raise ProtocolError("livox.control", f"{len(buf)} bytes: shorter than a control frame ({_WRAP})")
    sof, _ver, length, ptype, seq = _PREAMBLE.unpack_from(buf, 0)
    if sof != SOF:
        raise ProtocolError("livox.control.sof", f"start byte 0x{sof:02X}, expected 0xAA")
    if length != len(buf):
        raise ProtocolError("livox.control.length", f"says {length} bytes, the datagram has {len(buf)}")
    if crc16(buf[:_PREAMBLE.size]) != struct.unpack_from("<H", buf, _PREAMBLE.size)[0]:
        raise ProtocolError("livox.control.preamble_crc", "CRC-16 of the preamble does not match")
    if crc32(buf[:-4]) != struct.unpack_from("<I", buf, len(buf) - 4)[0]:
        raise ProtocolError("livox.control.crc", "CRC-32 of the frame does not match")
    return ControlFrame(ptype, seq, buf[9], buf[10], bytes(buf[11:-4]))


def pack_broadcast(code: str, dev_type: int = 1) -> bytes:
    """The data of a broadcast message: the device's broadcast code (serial) and type."""
    return code.encode("ascii")[:15].ljust(16, b"\0") + struct.pack("<BH", dev_type, 0)


def parse_broadcast(data: bytes) -> tuple[str, int]:
    """(broadcast code, device type) of a broadcast message's data.

    Raises:
        ProtocolError: shorter than 17 bytes or a code that is not ASCII.
    """
    if len(data) < 17:
        raise ProtocolError("livox.broadcast", f"{len(data)} bytes of data, expected at least 17")
    try:
        code = data[:16].split(b"\0", 1)[0].decode("ascii")
    except UnicodeDecodeError:
        raise ProtocolError("livox.broadcast.code", "the broadcast code is not ASCII") from None
    return code, data[16]


def pack_handshake(host_ip: str, data_port: int, cmd_port: int, sensor_port: int = 0) -> bytes:
    """Handshake command data: where the host wants point data and acknowledgements."""
    return socket.inet_aton(host_ip) + struct.pack("<HHH", data_port, cmd_port, sensor_port)


def parse_handshake(data: bytes) -> tuple[str, int, int, int]:
    """(host ip, data port, command port, sensor port); the 8-byte form of older firmware has no sensor port.

    Raises:
        ProtocolError: fewer than 8 bytes.
    """
    if len(data) < 8:
        raise ProtocolError("livox.handshake", f"{len(data)} bytes of data, expected 8 or 10")
    data_port, cmd_port = struct.unpack_from("<HH", data, 4)
    sensor = struct.unpack_from("<H", data, 8)[0] if len(data) >= 10 else 0
    return socket.inet_ntoa(data[:4]), data_port, cmd_port, sensor


def pack_heartbeat_ack(state: int, feature: int = 0, status: int = 0, ret: int = 0) -> bytes:
    """Heartbeat acknowledgement data (``HeartbeatResponse``)."""
    return struct.pack("<BBBI", ret, state, feature, status)


def parse_heartbeat_ack(data: bytes) -> tuple[int, int, int, int]:
    """(ret_code, state, feature, status word).

    Raises:
        ProtocolError: fewer than 7 bytes.
    """
    if len(data) < 7:
        raise ProtocolError("livox.heartbeat", f"{len(data)} bytes of data, expected 7")
    return struct.unpack_from("<BBBI", data, 0)
