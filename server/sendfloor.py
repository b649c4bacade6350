"""The machine's floor for a one-thread fan-out: bare ``socket.send`` of one frame to N loopback sockets.

``courtside bench stream --floor`` runs this: N TCP connections on loopback to a reader process (which
reads everything, as viewers do), then, at the stream's rate, one frame-sized ``send`` per socket in a
plain loop on non-blocking sockets: no asyncio, no WebSocket framing, no protobuf. Whatever a server
does per viewer, a single thread cannot fan a frame out faster than this loop, so its time for N
sockets is the lower bound of the last viewer's added latency on this machine. With numba the same sockets
also get the frame from the fan-out's compiled loop (``server.sendloop``), in alternate rounds, so the two
loops' CPU per send compare under the same load.
"""

from __future__ import annotations

import multiprocessing as mp
import selectors
import socket
import time

import numpy as np

from server.sendloop import HAVE_COMPILED, send_all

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
        ``{"clients", "bytes", "rounds", "loop_ms_p50", "loop_ms_p99", "us_per_send_p50", "cpu_ms_p50",
        "cpu_us_per_send_p50", "compiled_cpu_us_per_send_p50"}`` (the last None without numba).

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
        walls, cpus, cpus_c = _time_rounds(conns, b"\x82" * size, rounds, 1.0 / rate_hz)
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
            "cpu_ms_p50": round(float(np.percentile(cpus, 50)), 3),
            "cpu_us_per_send_p50": round(float(np.percentile(cpus, 50)) * 1e3 / n, 2),
            "compiled_cpu_us_per_send_p50": round(float(np.percentile(cpus_c, 50)) * 1e3 / n, 2) if cpus_c else None}


def _time_rounds(conns: list, data: bytes, rounds: int, period: float) -> tuple:
    """Wall and CPU ms of each Python-loop round, and CPU ms of the compiled-loop rounds between them."""
    fds = np.array([c.fileno() for c in conns], dtype=np.int32)
    walls, cpus, cpus_c = [], [], []
    for k in range(rounds + 2):
        t0, c0 = time.perf_counter(), time.thread_time()
        for c in conns:
            try:
                c.send(data)
            except BlockingIOError:
                pass
        walls.append(time.perf_counter() - t0)
        cpus.append(time.thread_time() - c0)
        time.sleep(max(0.0, period - walls[-1]))
        if HAVE_COMPILED:
            c0 = time.thread_time()
            send_all(fds, data)
            if k >= 2:
                cpus_c.append((time.thread_time() - c0) * 1e3)
            time.sleep(period)
    return np.asarray(walls[2:]) * 1e3, np.asarray(cpus[2:]) * 1e3, cpus_c
