"""The batched receive (recvmmsg into a DatagramArena), the host's array de-duplication and the block sink."""

from __future__ import annotations

import socket
import time

import numpy as np
import pytest

from perception.live.assembler import FrameAssembler, UnitMap
from perception.live.livox_host import LivoxHost
from perception.live.udp_batch import SLOT, SO_TIMESTAMPNS, DatagramArena


def _pair():
    rx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    rx.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 20)
    rx.bind(("127.0.0.1", 0))
    rx.setblocking(False)
    if SO_TIMESTAMPNS is not None:
        rx.setsockopt(socket.SOL_SOCKET, SO_TIMESTAMPNS, 1)
    tx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    return rx, tx


@pytest.mark.parametrize("batched", [True, False])
def test_arena_receives_every_datagram_with_kernel_times(batched):
    rx, tx = _pair()
    grams = [bytes([k % 251]) * (20 + 37 * k) for k in range(40)] + [b"\x07" * (SLOT + 100)]  # the last is cut
    try:
        t0 = time.time_ns()
        for g in grams:
            tx.sendto(g, rx.getsockname())
        time.sleep(0.05)
        arena = DatagramArena(capacity=64, batched=batched)
        assert arena.receive(rx, owner=3, max_batch=16) == 16  # at most max_batch
        assert arena.receive(rx, owner=5) == len(grams) - 16
        assert arena.receive(rx, owner=5) == 0  # nothing waiting: no block, no error
        n = arena.n
        assert n == len(grams)
        for k, g in enumerate(grams):
            m = min(len(g), SLOT)
            assert arena.lengths[k] == m and arena.buf[k, :m].tobytes() == g[:m]
        assert arena.owner[:16].tolist() == [3] * 16 and set(arena.owner[16:n].tolist()) == {5}
        st = arena.stamps[:n]
        assert np.all(st >= t0 - 10**9) and np.all(st <= time.time_ns()) and np.all(np.diff(st) >= 0)
    finally:
        rx.close()
        tx.close()


def _packet(stamp: int, first: int) -> bytes:
    from perception.io.livox.packets import encode_packet

    pts = np.zeros((100, 4))
    pts[:, 0] = first + np.arange(100)
    return encode_packet(0, pts, stamp)


def test_host_dedupes_arrays_and_hands_one_block():
    blocks = []
    host = LivoxHost(["A", "B"], lambda *a: blocks.append(a), discovery_port=0)
    try:
        a, b = _packet(1_000_000, 1), _packet(2_000_000, 5)
        host.arena.put([a, a, b], [5_000_000, 5_000_001, 6_000_000], 0)  # A: one duplicate in the flush
        host.arena.put([a], [5_000_000], 1)  # the same bytes from another unit are not a duplicate
        host._flush()
        host.arena.put([b, _packet(3_000_000, 9)], [6_100_000, 7_000_000], 0)  # b again, one flush later
        host._flush()
    finally:
        host.stop()
    ua, ub = host.units["A"].health, host.units["B"].health
    assert (ua.duplicates, ub.duplicates, ua.packets, ub.packets) == (2, 0, 3, 1)
    serials, counts, t_ns, xyz, _refl, per, keep = blocks[0]
    assert serials == ["A", "B"] and counts.tolist() == [2, 1] and per.tolist() == [100] * 3
    assert xyz.shape == (300, 3) and keep.all() and len(t_ns) == 3
    assert blocks[1][0] == ["A"] and blocks[1][1].tolist() == [1]


def test_add_block_matches_add_points_per_unit():
    units = {"A": UnitMap("n1"), "B": UnitMap("n2"), "C": UnitMap("n1")}
    rng = np.random.default_rng(3)
    period_ns = 100_000_000
    # packets of three units and an unknown one over three windows, one window released already
    t_ns = np.r_[np.sort(rng.integers(1, 3, 6)), rng.integers(0, 3, 5), np.full(3, 2), np.full(2, 1)] * period_ns
    t_ns = t_ns + rng.integers(0, period_ns, len(t_ns))
    counts = np.array([6, 5, 3, 2])
    per = rng.integers(1, 5, len(t_ns))
    xyz = rng.normal(size=(per.sum(), 3)).astype(np.float32)
    refl = rng.integers(0, 255, per.sum()).astype(np.uint8)
    keep = rng.random(per.sum()) > 0.1
    serials = ["A", "B", "X", "C"]
    one, many = (FrameAssembler(units, ["n1", "n2"], [], 100_000, 0) for _ in range(2))
    for asm in (one, many):
        asm.start(period_ns // 1000 * 1)  # window 0 released
    many.add_block(serials, counts, t_ns, xyz, refl, per, keep)
    p0 = np.r_[0, np.cumsum(counts)]
    q = np.r_[0, np.cumsum(per)]
    for j, s in enumerate(serials):
        a, b = p0[j], p0[j + 1]
        one.add_points(s, t_ns[a:b], xyz[q[a]:q[b]], refl[q[a]:q[b]], per[a:b], keep[q[a]:q[b]])
    assert (many.late_packets, many.unknown_units) == (one.late_packets, one.unknown_units)
    assert many.late_packets == int(np.sum(t_ns[np.r_[0:11, 14:16]] < period_ns)) and many.unknown_units == 1
    wa, wb = one.pop_ready(10**9), many.pop_ready(10**9)
    assert [w.index for w in wa] == [w.index for w in wb] and len(wa) >= 2
    for x, y in zip(wa, wb, strict=True):
        assert x.clouds.keys() == y.clouds.keys()
        for node in x.clouds:  # the same points (each unit's run order may differ)
            ax, ay = x.clouds[node], y.clouds[node]
            np.testing.assert_array_equal(ax[np.lexsort(ax.T)], ay[np.lexsort(ay.T)])
