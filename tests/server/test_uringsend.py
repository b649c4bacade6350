"""The fan-out's sends through one io_uring submission (``server.uringsend``): the same results as the
per-socket loop, over real sockets."""

from __future__ import annotations

import socket

import numpy as np
import pytest

from server import sendloop, uringsend
from server.sendloop import HAVE_COMPILED, send_all
from tests.server.test_fanout import _drain

needs_uring = pytest.mark.skipif(
    not (HAVE_COMPILED and uringsend.available()), reason="numba or io_uring is not available here"
)


def _full_socket(raw: bytes):
    """A socket pair whose writing end takes nothing more."""
    full, peer = socket.socketpair()
    full.setsockopt(socket.SOL_SOCKET, socket.SO_SNDBUF, 4096)
    full.setblocking(False)
    try:
        while True:
            full.send(raw)
    except BlockingIOError:
        pass
    return full, peer


@needs_uring
@pytest.mark.parametrize("entries", [4096, 2])  # one submission; several (more sockets than ring entries)
def test_ring_reports_each_socket_as_the_loop_does(entries):
    ring = uringsend.UringSender(entries)
    raw = bytes(range(256)) * 40
    ok, ok_peer = socket.socketpair()
    full, full_peer = _full_socket(raw)
    gone, gone_peer = socket.socketpair()
    gone_peer.close()  # EPIPE: -1, and no SIGPIPE takes the process down
    try:
        fds = np.array([ok.fileno(), full.fileno(), gone.fileno(), 1 << 20, ok.fileno()], np.int32)
        out = np.full(len(fds), 7, np.intp)
        assert ring.send_all(fds, raw, out)
        # sent; would block (not waited for); broken pipe; not a descriptor; sent
        assert out.tolist() == [len(raw), -1, -1, -1, len(raw)]
        assert _drain(ok_peer) == raw + raw
    finally:
        ring.close()
        for s in (ok, ok_peer, full, full_peer, gone):
            s.close()


@needs_uring
def test_ring_reports_a_partial_send():
    ring = uringsend.UringSender(8)
    a, b = socket.socketpair()
    a.setsockopt(socket.SOL_SOCKET, socket.SO_SNDBUF, 4096)
    a.setblocking(False)
    raw = bytes(range(256)) * 4000  # more than the socket takes at once
    try:
        out = np.empty(1, np.intp)
        ring.send_all(np.array([a.fileno()], np.int32), raw, out)
        assert 0 < out[0] < len(raw)
        assert _drain(b) == raw[: out[0]]
    finally:
        ring.close()
        a.close()
        b.close()


@needs_uring
def test_many_frames_arrive_whole_and_in_order(monkeypatch):
    monkeypatch.setenv(sendloop.URING_ENV, "1")
    pairs = [socket.socketpair() for _ in range(40)]
    frames = [bytes([i]) * (300 + 7 * i) for i in range(30)]
    try:
        fds = np.array([a.fileno() for a, _ in pairs], np.int32)
        for f in frames:
            assert (send_all(fds, f) == len(f)).all()
        for _, b in pairs:
            assert _drain(b) == b"".join(frames)
    finally:
        for a, b in pairs:
            a.close()
            b.close()



@pytest.mark.skipif(not HAVE_COMPILED, reason="numba is not installed")
def test_the_loop_is_used_when_off_or_refused(monkeypatch):
    monkeypatch.setenv(sendloop.URING_ENV, "0")
    assert not sendloop.uring_enabled() and sendloop._ring() is None
    monkeypatch.setenv(sendloop.URING_ENV, "1")

    def refuse(*_a, **_k):
        raise OSError(1, "io_uring_setup: Operation not permitted")

    monkeypatch.setattr(uringsend, "_sender", None)
    monkeypatch.setattr(uringsend, "_failed_pid", -1)
    monkeypatch.setattr(uringsend, "UringSender", refuse)
    assert sendloop._ring() is None and not uringsend.available()
    a, b = socket.socketpair()
    try:
        assert send_all(np.array([a.fileno()], np.int32), b"frame").tolist() == [5]  # the per-socket loop
        assert b.recv(16) == b"frame"
    finally:
        a.close()
        b.close()


@needs_uring
def test_warm_compiles_the_ring_loops(monkeypatch):
    monkeypatch.setenv(sendloop.URING_ENV, "1")
    monkeypatch.setattr(sendloop, "_warm", False)
    sendloop.warm()
    loaded = len(uringsend._fill.signatures), len(uringsend._reap.signatures)
    assert loaded[0] >= 1 and loaded[1] >= 1
    a, b = socket.socketpair()
    try:
        assert send_all(np.array([a.fileno()], np.int32), b"frame").tolist() == [5]
        now = len(uringsend._fill.signatures), len(uringsend._reap.signatures)
        assert now == loaded  # no compile at the first frame
    finally:
        a.close()
        b.close()


@needs_uring
def test_a_refused_submission_falls_back_to_the_loop(monkeypatch):
    monkeypatch.setenv(sendloop.URING_ENV, "1")
    ring = uringsend.UringSender(8)
    monkeypatch.setattr(uringsend, "_sender", ring)
    monkeypatch.setattr(uringsend, "_failed_pid", -1)
    monkeypatch.setattr(ring, "_enter", lambda to_submit, wait: -1)  # EPERM, as a seccomp filter answers
    pairs = [socket.socketpair() for _ in range(3)]
    try:
        fds = np.array([a.fileno() for a, _ in pairs], np.int32)
        assert send_all(fds, b"frame").tolist() == [5, 5, 5]  # sent once each, by the per-socket loop
        assert ring.broken and uringsend.sender() is None and sendloop._ring() is None
        for _, b in pairs:
            assert b.recv(16) == b"frame"
            b.setblocking(False)
            with pytest.raises(BlockingIOError):
                b.recv(16)  # nothing twice
    finally:
        ring.close()
        for a, b in pairs:
            a.close()
            b.close()


@pytest.mark.skipif(not HAVE_COMPILED, reason="numba is not installed")
def test_completions_are_read_across_the_u32_wrap():
    cqes = np.zeros(4 * 16, np.uint8)
    cq64, cq32 = cqes.view(np.uint64), cqes.view(np.uint32)
    for slot, index, res in [(3, 5, 1187), (0, 2, -11), (1, 0, 9)]:  # (ring slot, viewer index, result)
        cq64[slot * 2], cq32[slot * 4 + 2] = index, np.uint32(res & 0xFFFFFFFF)
    head, tail = np.array([(1 << 32) - 1], np.uint32), np.array([2], np.uint32)  # 3 completions past the wrap
    out = np.full(6, 7, np.intp)
    assert uringsend._reap(cq64, cq32, head, tail, 3, out) == 3
    assert head[0] == 2 and out.tolist() == [9, 7, -1, 7, 7, 1187]
    sq = np.zeros(4 * 64, np.uint8)
    sq_tail = np.array([(1 << 32) - 2], np.uint32)
    uringsend._fill(
        sq.view(np.uint32), sq.view(np.uint64), sq_tail, 3, np.arange(10, 13, dtype=np.int32), 0, 3, 4096, 100
    )
    assert sq_tail[0] == 1  # wrapped
    assert [int(sq.view(np.uint32)[slot * 16 + 1]) for slot in (2, 3, 0)] == [10, 11, 12]  # fds in ring order
    assert int(sq.view(np.uint64)[2 * 8 + 4]) == 0 and int(sq.view(np.uint64)[0 * 8 + 4]) == 2  # user_data
