"""One frame to N loopback TCP sockets: the compiled per-socket ``send`` loop against io_uring, side by side.

    python scripts/stream_send_ab.py --clients 1000 --frames 100 --entries 256 --json

No server, no WebSocket: ``server.sendloop``'s numba loop (one ``send`` system call per socket) and
``server.uringsend`` (one ``io_uring_enter`` per ``--entries`` sockets) send the same ``--bytes`` to the
same sockets, the two taking turns frame by frame (which goes first alternates), ``--pause`` seconds apart.
The receivers are a child process, as the bench's load generators read: every fifth socket on an epoll
loop, the others swept every 0.5 s. Reported per send: the sending thread's CPU in the call (median over
frames), and between one frame's start and the next the whole sending process's CPU, the kernel's
``ksoftirqd`` threads' (receive work the kernel deferred) and the receiver process's.
"""

from __future__ import annotations

import argparse
import json
import os
import selectors
import socket
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))


def _receiver(port: int, n: int) -> None:  # pragma: no cover - the child process
    """Connect ``n`` sockets and read them as the bench's load generators do, until killed."""
    sel, keep, sinks = selectors.DefaultSelector(), [], []
    for i in range(n):
        s = socket.create_connection(("127.0.0.1", port))
        s.setblocking(False)
        keep.append(s)
        if i % 5 == 0:
            sel.register(s, selectors.EVENT_READ)
        else:
            sinks.append(s.fileno())
    last = time.monotonic()
    while True:
        for key, _ in sel.select(0.05):
            _drain(key.fileobj.fileno())
        if time.monotonic() - last >= 0.5:
            last = time.monotonic()
            for fd in sinks:
                _drain(fd)


def _drain(fd: int) -> None:
    try:
        while len(os.read(fd, 65536)) == 65536:
            pass
    except BlockingIOError:
        pass


def _connect(n: int) -> tuple[list[socket.socket], int]:
    """``n`` accepted loopback connections (non-blocking, TCP_NODELAY as asyncio sets) and the receiver's pid."""
    lst = socket.socket()
    lst.bind(("127.0.0.1", 0))
    lst.listen(4096)
    port = lst.getsockname()[1]
    pid = os.fork()
    if pid == 0:  # pragma: no cover
        lst.close()
        _receiver(port, n)
        os._exit(0)
    conns = []
    for _ in range(n):
        c, _ = lst.accept()
        c.setblocking(False)
        c.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        conns.append(c)
    lst.close()
    return conns, pid


def _ns(pid: str) -> float:
    return int(Path(f"/proc/{pid}/schedstat").read_text().split()[0]) * 1e-9


def _counters(pid: int, ksoftirqd: list[str]) -> dict:
    return {
        "process": time.process_time_ns() * 1e-9,
        "ksoftirqd": sum(_ns(p) for p in ksoftirqd),
        "receiver": _ns(str(pid)),
    }


def measure(n: int, frames: int, pause: float, entries: int, size: int) -> dict:
    from server.sendloop import _send_loop, warm
    from server.uringsend import UringSender

    conns, pid = _connect(n)
    try:
        fds = np.array([c.fileno() for c in conns], np.int32)
        raw = os.urandom(size)
        buf = np.frombuffer(raw, dtype=np.uint8)
        warm()
        ring = UringSender(entries)
        out = np.empty(n, np.intp)
        ring.send_all(fds[:1], raw, out)
        ks = [p for p in os.listdir("/proc") if p.isdigit() and _comm(p).startswith("ksoftirqd")]
        thread = {"send": [], "io_uring": []}
        between = {"send": {}, "io_uring": {}}

        def one(name: str) -> int:
            t = time.thread_time_ns()
            if name == "send":
                _send_loop(fds, buf, out)
            else:
                ring.send_all(fds, raw, out)
            d = time.thread_time_ns() - t
            if not (out == size).all():
                raise RuntimeError(f"{name}: {int((out != size).sum())} sockets did not take the whole frame")
            return d

        for f in range(frames + 4):
            for name in ("send", "io_uring") if f % 2 == 0 else ("io_uring", "send"):
                c0 = _counters(pid, ks)
                d = one(name)
                time.sleep(pause / 2)
                c1 = _counters(pid, ks)
                if f >= 4:  # the first frames warm the sockets and caches
                    thread[name].append(d)
                    for k, v in c1.items():
                        between[name][k] = between[name].get(k, 0.0) + v - c0[k]
        ring.close()
    finally:
        os.kill(pid, 9)
        os.waitpid(pid, 0)
        for c in conns:
            c.close()
    med = {k: round(float(np.median(v)) / n / 1000, 3) for k, v in thread.items()}
    per = {k: {q: round(v / frames / n * 1e6, 3) for q, v in d.items()} for k, d in between.items()}
    return {
        "clients": n,
        "frames": frames,
        "pause_s": pause,
        "entries": entries,
        "bytes": size,
        "thread_us_per_send": med,
        "thread_ratio": round(med["io_uring"] / med["send"], 3),
        "between_frames_us_per_send": per,
        "process_ratio": round(per["io_uring"]["process"] / per["send"]["process"], 3),
        "load": [round(x, 2) for x in os.getloadavg()[:2]],
    }


def _comm(pid: str) -> str:
    try:
        return Path(f"/proc/{pid}/comm").read_text()
    except OSError:
        return ""


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--clients", type=int, default=1000, help="sockets (default 1000)")
    ap.add_argument("--frames", type=int, default=100, help="frames measured per path (default 100)")
    ap.add_argument(
        "--pause", type=float, default=0.1, help="seconds between frames of one path (default 0.1)"
    )
    ap.add_argument("--entries", type=int, default=256, help="io_uring sends per submission (default 256)")
    ap.add_argument("--bytes", type=int, default=1187, help="frame size (default 1187: bench stream's frame)")
    ap.add_argument("--json", action="store_true", help="print the figures as one line of JSON")
    args = ap.parse_args(argv)
    for name, v, lo, hi in (
        ("--clients", args.clients, 1, 20000),
        ("--frames", args.frames, 1, 100000),
        ("--entries", args.entries, 1, 32768),
        ("--bytes", args.bytes, 1, 65536),
    ):
        if not lo <= v <= hi:
            print(f"stream_send_ab: {name} must be in {lo}..{hi}, got {v}", file=sys.stderr)
            return 2
    if not 0 <= args.pause <= 10:
        print(f"stream_send_ab: --pause must be in 0..10 s, got {args.pause}", file=sys.stderr)
        return 2
    from server.sendloop import HAVE_COMPILED
    from server.uringsend import available

    if not (HAVE_COMPILED and available()):
        print("stream_send_ab: needs numba and a kernel that allows io_uring", file=sys.stderr)
        return 2
    r = measure(args.clients, args.frames, args.pause, args.entries, args.bytes)
    if args.json:
        print(json.dumps(r))
    else:
        print(
            f"{r['clients']} sockets, {r['frames']} frames: send {r['thread_us_per_send']['send']} us, io_uring "
            f"{r['thread_us_per_send']['io_uring']} us a send (x{r['thread_ratio']}); process x{r['process_ratio']}"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
