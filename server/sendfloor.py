"""The machine's floor for a one-thread fan-out: bare ``socket.send`` of one frame to N loopback sockets.

``courtside bench stream --floor`` runs this: N TCP connections on loopback to a reader process (which
reads everything, as viewers do), then, at the stream's rate, one frame-sized ``send`` per socket in a
plain loop on non-blocking sockets: no asyncio, no WebSocket framing, no protobuf. Whatever a server
does per viewer, a single thread cannot fan a frame out faster than this loop, so its time for N
sockets is the lower bound of the last viewer's added latency on this machine.
"""

from __future__ import annotations

import multiprocessing as mp
import selectors
import socket
import time

import numpy as np

__all__ = ["send_floor"]


def _reader(port: int, n: int, ready, stop) -> None:
    sel = selectors.DefaultSelector()
    socks = []
    for _ in range(n):
        s = socket.create_connection(("127.0.0.1", port))
        s.setblocking(False)
        sel.register(s, selectors.EVENT_READ)
        socks.append(s)
    ready.set()
    while not stop.is_set():
        for key, _ in sel.select(0.2):
            try:
                key.fileobj.recv(1 << 16)
            except BlockingIOError:
                pass


def send_floor(n: int, size: int = 1200, rounds: int = 50, rate_hz: float = 10.0) -> dict:
    """Time ``rounds`` loops of one ``size``-byte send to each of ``n`` loopback sockets.

    Returns:
        ``{"clients", "bytes", "rounds", "loop_ms_p50", "loop_ms_p99", "us_per_send_p50", "cpu_ms_p50"}``.

    Raises:
        RuntimeError: the reader process could not open the connections in 120 s.
    """
    ls = socket.socket()
    ls.bind(("127.0.0.1", 0))
    ls.listen(min(n, 4096))
    port = ls.getsockname()[1]
    ctx = mp.get_context("fork")
    ready, stop = ctx.Event(), ctx.Event()
    proc = ctx.Process(target=_reader, args=(port, n, ready, stop), daemon=True)
    proc.start()
    conns = []
    try:
        for _ in range(n):
            c, _ = ls.accept()
            c.setblocking(False)
            c.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
            conns.append(c)
        if not ready.wait(120):
            raise RuntimeError(f"send floor: the reader did not open {n} connections in 120 s")
        data = b"\x82" * size
        walls, cpus = [], []
        period = 1.0 / rate_hz
        for _ in range(rounds + 2):
            t0, c0 = time.perf_counter(), time.process_time()
            for c in conns:
                try:
                    c.send(data)
                except BlockingIOError:
                    pass
            walls.append(time.perf_counter() - t0)
            cpus.append(time.process_time() - c0)
            time.sleep(max(0.0, period - walls[-1]))
        walls, cpus = np.asarray(walls[2:]) * 1e3, np.asarray(cpus[2:]) * 1e3
    finally:
        stop.set()
        for c in conns:
            c.close()
        ls.close()
        proc.join(5)
        if proc.is_alive():
            proc.kill()
    return {"clients": n, "bytes": size, "rounds": rounds,
            "loop_ms_p50": round(float(np.percentile(walls, 50)), 3),
            "loop_ms_p99": round(float(np.percentile(walls, 99)), 3),
            "us_per_send_p50": round(float(np.percentile(walls, 50)) * 1e3 / n, 2),
            "cpu_ms_p50": round(float(np.percentile(cpus, 50)), 3)}
