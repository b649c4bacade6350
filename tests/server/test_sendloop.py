"""The compiled send loop (``server.sendloop``) and the fan-out's two passes over real sockets."""

from __future__ import annotations

import socket

import numpy as np
import pytest

from server import fanwrite, sendloop
from server.fanwrite import binary_frame, fan_out
from server.hub import Client
from server.sendloop import HAVE_COMPILED, send_all
from tests.server.test_fanout import _conn, _drain, _SocketTransport

needs_numba = pytest.mark.skipif(not HAVE_COMPILED, reason="numba is not installed")


@needs_numba
def test_send_all_reports_each_socket():
    ok, ok_peer = socket.socketpair()
    full, full_peer = socket.socketpair()
    full.setsockopt(socket.SOL_SOCKET, socket.SO_SNDBUF, 4096)
    gone, gone_peer = socket.socketpair()
    gone_peer.close()  # writing to it fails (EPIPE): -1, and no SIGPIPE takes the process down
    raw = bytes(range(256)) * 40
    try:
        while True:  # fill ``full`` until the kernel takes nothing more
            if send_all(np.array([full.fileno()], np.int32), raw)[0] < 0:
                break
        res = send_all(np.array([ok.fileno(), full.fileno(), gone.fileno(), 1 << 20], np.int32), raw)
        assert res.tolist() == [len(raw), -1, -1, -1]  # sent; would block; broken pipe; not a descriptor
        assert _drain(ok_peer) == raw
        assert len(send_all(np.array([], np.int32), raw)) == 0
    finally:
        for s in (ok, ok_peer, full, full_peer, gone):
            s.close()


def _viewers(n: int, broken: int):
    """``n`` viewers on socket pairs (non-blocking, as asyncio's are); the peer of viewer ``broken`` is closed."""
    pairs, clients = [], []
    for i in range(n):
        a, b = socket.socketpair()
        a.setblocking(False)
        conn = _conn()
        conn.transport = _SocketTransport(a)
        clients.append(Client(conn, f"v{i}"))
        pairs.append((a, b))
        if i == broken:
            b.close()
    return pairs, clients


@pytest.mark.parametrize("path", ["io_uring", "send", "python"])
def test_fan_out_sends_every_viewer_the_same_bytes(monkeypatch, path):
    """Each send path (the ring, the compiled per-socket loop, per socket from Python) gives the same bytes."""
    if path != "python" and not HAVE_COMPILED:
        pytest.skip("numba is not installed")
    monkeypatch.setattr(fanwrite, "HAVE_COMPILED", path != "python")
    monkeypatch.setenv(sendloop.URING_ENV, "1" if path == "io_uring" else "0")
    if path == "io_uring" and sendloop.send_path() != "io_uring":
        pytest.skip("io_uring is not available here")
    pairs, clients = _viewers(6, broken=2)
    msgs = [bytes([i]) * 900 for i in range(5)]
    try:
        for i, m in enumerate(msgs):
            assert fan_out(clients, m, limit=1 << 30, t_us=i) == (6, 0)
        want = b"".join(binary_frame(m) for m in msgs)
        for k, (_a, b) in enumerate(pairs):
            if k == 2:  # the failed sends went to its transport, which reports the error its own way
                assert bytes(clients[k].conn.transport.buffer) == want
                continue
            assert _drain(b) == want and not clients[k].conn.transport.buffer
    finally:
        for a, b in pairs:
            a.close()
            b.close()


@needs_numba
def test_warm_loads_the_loop_send_all_calls():
    from server import sendloop

    sendloop.warm()
    loaded = len(sendloop._send_loop.signatures)
    a, b = socket.socketpair()
    try:
        assert send_all(np.array([a.fileno()], np.int32), b"frame").tolist() == [5]
        assert len(sendloop._send_loop.signatures) == loaded  # no new compile at the first frame
    finally:
        a.close()
        b.close()
