"""Emulated SDK 1 devices <-> the Livox host on loopback: discovery, sampling, faults, bad datagrams."""

from __future__ import annotations

import socket
import time

import numpy as np
import pytest

from perception.io.livox import control as ctl
from perception.live.assembler import FrameAssembler, UnitMap
from perception.live.clock import ClockSync
from perception.live.emulator import EmulatedLivox, Faults
from perception.live.livox_host import LivoxHost

PERIOD = 100_000_000


def test_control_frame_crcs_and_errors():
    # CRC-16/MCRF4XX and CRC-32 check values (init 0xFFFF / the standard CRC-32)
    assert ctl.crc16(b"123456789", 0xFFFF) == 0x6F91
    assert ctl.crc32(b"123456789", 0) == 0xCBF43926
    fr = ctl.pack_frame(ctl.CMD, 7, 0, ctl.HANDSHAKE, ctl.pack_handshake("127.0.0.1", 56001, 56501, 0))
    assert fr[0] == 0xAA and len(fr) == 15 + 10 and ctl.crc16(fr[:9]) == 0  # the preamble checks to zero
    got = ctl.parse_frame(fr)
    assert (got.packet_type, got.seq, got.cmd_id) == (ctl.CMD, 7, ctl.HANDSHAKE)
    assert ctl.parse_handshake(got.data) == ("127.0.0.1", 56001, 56501, 0)
    for bad, field in ((fr[:-1], "length"), (b"\x55" + fr[1:], "sof"), (fr[:11] + b"\x7e" + fr[12:], "crc")):
        with pytest.raises(ctl.ProtocolError) as exc:
            ctl.parse_frame(bad)
        assert field in exc.value.field


def test_clock_sync_offset_and_jumps():
    c = ClockSync(confirm=3, confirm_ns=0)
    rng = np.random.default_rng(0)
    for k in range(100):
        assert c.map(k * 1000, 5_000_000 + k * 1000 + int(rng.integers(0, 300))) is not None
    assert 5_000_000 <= c.offset_ns < 5_000_010
    assert c.map(10**9 + 2_000_000_000, 10**9 + 5_000_000) == 10**9 + 5_000_000  # forward jump: at once
    assert c.jumps == 1
    base = c.offset_ns
    results = [c.map(k, k + base + 2_000_000_000) for k in range(5)]  # backward jump: after 3 in a row
    assert results[:2] == [None, None] and results[2] is not None and c.jumps == 2 and c.doubtful == 2
    # a host stall (samples late by > jump_ns for less than confirm_ns of device time) is not a jump
    s = ClockSync()
    for k in range(50):
        s.map(k * 1_000_000, k * 1_000_000 + 1000)
    stalled = [s.map(k * 1_000_000, 900_000_000 + k) for k in range(50, 60)]  # a burst of late packets
    assert stalled == [None] * 10 and s.jumps == 0 and s.map(61_000_000, 61_001_000) == 61_001_000
    # many samples in one call: the vectorised path agrees with the one-by-one one
    a, b = ClockSync(), ClockSync()
    d = np.arange(0, 10**9, 10**6, dtype=np.int64)
    r = d + 7_000_000 + np.random.default_rng(2).integers(0, 500_000, len(d))
    one = [a.map(int(x), int(y)) for x, y in zip(d[:10], r[:10], strict=True)]
    assert b.map_many(d[:10], r[:10]).tolist() == one
    np.testing.assert_array_equal(b.map_many(d[10:], r[10:]) - d[10:], b.offset_ns)
    assert 7_000_000 <= b.offset_ns <= 7_010_000


def _run(host, devs, asm, frames, points=2000, on_frame=None):
    rng = np.random.default_rng(1)
    t0 = (time.time_ns() // PERIOD + 1) * PERIOD
    out = []
    for i in range(frames):
        due = t0 + i * PERIOD
        for d in devs:
            d.schedule(np.c_[rng.uniform(-5, 5, (points, 3)), rng.integers(0, 255, points)], due, PERIOD)
        while time.time_ns() < due + PERIOD:
            now = time.time()
            for d in devs:
                d.poll(now)
                d.pump(now)
            time.sleep(0.004)
        if on_frame:
            on_frame(i)
        out += asm.pop_ready(time.time_ns() // 1000)
    time.sleep(0.3)
    out += asm.pop_ready(time.time_ns() // 1000)
    return t0 // 1000, out


@pytest.fixture
def rig():
    units = {"U1": UnitMap("n0"), "U2": UnitMap("n0"), "U3": UnitMap("n1")}
    asm = FrameAssembler(units, ["n0", "n1"], [], latency_us=150_000)
    host = LivoxHost(list(units), asm.add_block, discovery_port=0, timeout_s=0.5)
    host.start()
    yield host, asm
    host.stop()


def test_devices_stream_with_faults_and_a_clock_jump(rig):
    host, asm = rig
    faults = Faults(loss=0.05, reorder=0.05, duplicate=0.05, seed=3)
    jump = Faults(clock_jump_s=2.0, clock_jump_at_s=1.0, seed=4)
    devs = [EmulatedLivox("U1", ("127.0.0.1", host.discovery_port), faults=faults),
            EmulatedLivox("U2", ("127.0.0.1", host.discovery_port), timestamp_type=1),
            EmulatedLivox("U3", ("127.0.0.1", host.discovery_port), faults=jump),
            EmulatedLivox("STRANGER", ("127.0.0.1", host.discovery_port))]
    junk = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)

    def inject(i):
        if i == 8:  # malformed datagrams onto U1's data socket: counted, never a crash
            port = host.units["U1"].data.getsockname()[1]
            for g in (b"\x05" * 7, b"\x05" * 700, bytes(9) + b"\x0b" + bytes(1308)):
                junk.sendto(g, ("127.0.0.1", port))
            junk.sendto(b"not a frame", ("127.0.0.1", host.discovery_port))
    try:
        t0_us, out = _run(host, devs, asm, 25, on_frame=inject)
    finally:
        junk.close()
        for d in devs:
            d.close()
    h1, h2, h3 = (host.units[s].health for s in ("U1", "U2", "U3"))
    assert h1.connected and h2.connected and h3.connected
    assert host.unknown_serials.get("STRANGER", 0) >= 1 and host.bad_control >= 1
    assert h1.bad_packets == 3 and h1.duplicates > 0
    assert 0 < h1.lost_packets < 0.2 * h1.packets
    assert h3.clock_jumps == 1
    assert abs(h2.offset_ns) < 50_000_000  # PTP time: the offset is just the latency
    full = [w for w in out if w.t_start_us >= t0_us + 200_000][:20]
    assert len(full) == 20
    for w in full:  # every window has both nodes, about one frame of points each (none mixed in twice)
        assert set(w.clouds) == {"n0", "n1"}
        assert 2 * 2000 * 0.85 <= len(w.clouds["n0"]) <= 2 * 2000 * 1.0 + 1
        assert 2000 * 0.9 <= len(w.clouds["n1"]) <= 2000


def test_unit_unplugged_and_back(rig):
    host, asm = rig
    faults = Faults(unplug_at_s=1.0, unplug_for_s=1.0)
    devs = [EmulatedLivox("U1", ("127.0.0.1", host.discovery_port), faults=faults),
            EmulatedLivox("U3", ("127.0.0.1", host.discovery_port))]
    try:
        t0_us, out = _run(host, devs, asm, 35, points=500)
    finally:
        for d in devs:
            d.close()
    h1 = host.units["U1"].health
    assert h1.disconnects == 1 and h1.connects == 2 and h1.connected
    start = devs[0].start_s * 1e6
    n0 = [(w.t_start_us - start) / 1e6 for w in out if "n0" in w.clouds]
    n1 = [w for w in out if "n1" in w.clouds]
    back = min(t for t in n0 if t > 2.0)
    assert back < 2.0 + 1.0 + 0.2  # points again within about a second of the plug going back in
    assert not [t for t in n0 if 1.1 < t < 1.9]  # silent while unplugged
    assert len(n1) >= 30  # the other unit never stopped
    assert asm.missing_node["n0"] >= 8
