"""Thread CPU of the one-process server's publish per frame, by pass, in a `bench stream` window.

    python scripts/stream_passes.py --clients 1000 --seconds 8 --json

Runs one ``server.bench.bench_once`` (shared writer, no fan-out workers) of the tree on ``PYTHONPATH`` with
the hub's passes wrapped in thread-CPU timers: ``Hub.publish`` (everything the loop thread does for a
frame), ``Hub._group`` (gathering the viewers due), ``fan_out`` (checking them and sending) and, where the
tree has it, ``_send_direct`` (the compiled send loop alone; ``fan_out`` less it is the Python check pass),
``ReadyViewers.send`` (the ready array's one compiled send, ``server.ready``) and ``ReadyViewers.settle``,
plus the interpreter's garbage collections and each thread's CPU (user + system, from /proc, by thread name).
Only the measured window is counted. The figures are thread CPU
(``time.thread_time_ns``), so a preemption on a loaded machine does not count in them.
"""

from __future__ import annotations

import argparse
import asyncio
import collections
import gc
import json
import sys
import time

KEYS = ("cores_per_1000_at_10hz", "server_cpu_user", "server_cpu_system", "frames_published", "added_ms_p99")


def _install(acc: collections.Counter) -> None:
    """Wrap the hub's passes and the garbage collector in thread-CPU counters of ``acc``."""
    from server import fanwrite
    from server import hub as hubmod

    def timed(name, f):
        def wrapped(*a, **kw):
            t0 = time.thread_time_ns()
            try:
                return f(*a, **kw)
            finally:
                acc[name] += time.thread_time_ns() - t0
                acc[name + "_n"] += 1
        return wrapped

    if hasattr(fanwrite, "_send_direct"):
        fanwrite._send_direct = timed("send_pass", fanwrite._send_direct)
    hubmod.fan_out = timed("fan_out", hubmod.fan_out)
    try:
        from server import ready
    except ImportError:  # a tree without the ready array
        ready = None
    if ready is not None:
        ready.ReadyViewers.send = timed("ready_send", ready.ReadyViewers.send)
        ready.ReadyViewers.settle = timed("settle", ready.ReadyViewers.settle)
    hubmod.Hub._group = timed("group", hubmod.Hub._group)
    hubmod.Hub.publish = timed("publish", hubmod.Hub.publish)
    started: dict = {}

    def on_gc(phase, info):
        if phase == "start":
            started["t"] = time.thread_time_ns()
        elif "t" in started:
            acc["gc"] += time.thread_time_ns() - started.pop("t")
            acc["gc_n"] += 1

    gc.callbacks.append(on_gc)


def measure(clients: int, seconds: float) -> dict:
    """One window of ``clients`` viewers: the bench's figures and ms of thread CPU per frame by pass."""
    from server import bench

    acc: collections.Counter = collections.Counter()
    _install(acc)
    window, snap = bench._window, {}

    async def keep(*a, **kw):
        snap["a"], snap["ta"] = collections.Counter(acc), _thread_cpu()
        w = await window(*a, **kw)
        snap["b"], snap["tb"] = collections.Counter(acc), _thread_cpu()
        return w

    bench._window = keep
    r = asyncio.run(bench.bench_once(clients, "shared", rate=10.0, players=10, seconds=seconds, procs=2,
                                     probes=min(200, clients), workers=0, poll=0.5))
    d = snap["b"] - snap["a"]
    n = max(1, d["publish_n"])
    per = {f"{k}_ms_per_frame": round(d[k] / n / 1e6, 3)
           for k in ("publish", "group", "fan_out", "send_pass", "ready_send", "settle", "gc") if k + "_n" in d}
    if "send_pass_n" in d:
        per["check_pass_ms_per_frame"] = round((d["fan_out"] - d["send_pass"]) / n / 1e6, 3)
    threads = {name: round((cpu - snap["ta"].get(name, 0.0)) / n * 1e3, 3) for name, cpu in snap["tb"].items()}
    return {**{k: r.get(k) for k in KEYS}, "frames_in_window": d["publish_n"], **per,
            "thread_cpu_ms_per_frame": {k: v for k, v in threads.items() if v > 0}}


def _thread_cpu() -> dict[str, float]:
    """CPU seconds (user + system) of each of this process's threads, by thread name (/proc)."""
    import os
    import threading

    names = {t.native_id: t.name for t in threading.enumerate()}
    tick = os.sysconf("SC_CLK_TCK")
    out: dict[str, float] = collections.defaultdict(float)
    for tid in os.listdir("/proc/self/task"):
        try:
            with open(f"/proc/self/task/{tid}/stat") as f:
                fields = f.read().rsplit(")", 1)[1].split()
        except OSError:
            continue
        out[names.get(int(tid), "other")] += (int(fields[11]) + int(fields[12])) / tick
    return dict(out)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--clients", type=int, default=1000, help="viewers (default 1000)")
    ap.add_argument("--seconds", type=float, default=8.0, help="measured seconds (default 8)")
    ap.add_argument("--json", action="store_true", help="print the figures as JSON")
    args = ap.parse_args()
    if args.clients < 1 or not 1 <= args.seconds <= 600:
        print("stream_passes: --clients must be >= 1 and --seconds within [1, 600]", file=sys.stderr)
        return 2
    r = measure(args.clients, args.seconds)
    print(json.dumps(r) if args.json else "  ".join(f"{k} {v}" for k, v in r.items()))
    return 0


if __name__ == "__main__":
    sys.exit(main())
