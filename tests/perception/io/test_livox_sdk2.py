"""Livox SDK 2 point packets and discovery frames against bytes built with ``struct``."""

from __future__ import annotations

import math
import struct
import zlib

import numpy as np
import pytest

from perception.errors import ProtocolError
from perception.io.livox import sdk2


def _packet(data_type: int, points: bytes, dots: int, ts: int = 5_000_000, interval: int = 960) -> bytes:
    head = struct.pack("<BHHHHBBB12sIQ", 0, 36 + len(points), interval, dots, 7, 1, data_type, 1, bytes(12),
                       zlib.crc32(points), ts)
    assert len(head) == 36
    return head + points


def test_cartesian_high_low_and_spherical():
    hi = b"".join(struct.pack("<3i2B", 1000 * k, -2000, 35, k, 3) for k in range(4))
    lo = b"".join(struct.pack("<3h2B", 100 * k, -5, 7, 9, 0) for k in range(3))
    sp = struct.pack("<I2H2B", 10_000, 9000, 4500, 200, 1)
    imu = _packet(0, struct.pack("<6f", 0, 0, 0, 0, 0, 1), 1)
    pkts = [_packet(1, hi, 4), _packet(2, lo, 3), _packet(3, sp, 1), imu]
    lengths = np.array([len(p) for p in pkts])
    dec = sdk2.decode_sdk2_packets(b"".join(pkts), np.r_[0, np.cumsum(lengths)[:-1]], lengths)
    assert dec.errors == {} and dec.imu == 1 and dec.imu_index.tolist() == [3]
    np.testing.assert_allclose(dec.xyz[:4], [[k, -2.0, 0.035] for k in range(4)], atol=1e-6)
    np.testing.assert_allclose(dec.xyz[4:7], [[k, -0.05, 0.07] for k in range(3)], atol=1e-6)
    th, ph = math.radians(90), math.radians(45)
    np.testing.assert_allclose(dec.xyz[7], [10 * math.sin(th) * math.cos(ph), 10 * math.sin(th) * math.sin(ph),
                                            10 * math.cos(th)], atol=1e-5)
    assert dec.reflectivity.tolist() == [0, 1, 2, 3, 9, 9, 9, 200] and dec.tag[:4].tolist() == [3] * 4
    # time_interval 960 x 0.1 us over 4 points: 24 us apart
    assert dec.t_ns[:4].tolist() == [5_000_000 + 24_000 * k for k in range(4)]
    assert dec.packets[:, 3].tolist() == [1, 1, 1]  # time_type


def test_bad_sdk2_packets_are_counted():
    good = _packet(1, bytes(14 * 2), 2)
    bad = [good[:30], _packet(9, bytes(14), 1), good[:-1], _packet(1, bytes(14 * 2), 3)]  # short, type, cut, dots
    lengths = np.array([len(p) for p in bad])
    dec = sdk2.decode_sdk2_packets(b"".join(bad), np.r_[0, np.cumsum(lengths)[:-1]], lengths)
    assert dec.errors == {"bad_length": 3, "unknown_data_type": 1} and len(dec) == 0


def test_encoder_round_trip():
    rec = np.zeros(5, sdk2.sdk2_records(1))
    rec["x"] = np.arange(5) * 10
    dec = sdk2.decode_sdk2_packets(sdk2.encode_sdk2_packet(1, rec, 99), np.array([0]), np.array([36 + 70]))
    np.testing.assert_allclose(dec.xyz[:, 0], np.arange(5) * 0.01)


def test_discovery_frames():
    assert sdk2.crc16_ccitt(b"123456789") == 0x29B1
    req = sdk2.pack_search(3)
    assert len(req) == 24 and req[0] == 0xAA
    f = sdk2.parse_cmd(req)
    assert (f.seq, f.cmd_id, f.cmd_type, f.sender_type, f.data) == (3, 0, 0, 0, b"")
    ack = sdk2.parse_cmd(sdk2.pack_search_ack(3, 9, "47MDL1234567890", "192.168.1.12", 56100))
    assert sdk2.parse_search_ack(ack) == (9, "47MDL1234567890", "192.168.1.12", 56100)
    with pytest.raises(ProtocolError):
        sdk2.parse_cmd(req[:-1])
    with pytest.raises(ProtocolError):
        sdk2.parse_cmd(req[:5] + b"\x09" + req[6:])
    with pytest.raises(ProtocolError):
        sdk2.parse_search_ack(f)
