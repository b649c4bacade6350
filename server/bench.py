"""``courtside bench stream``: fan-out cost and latency for N viewers on loopback.

For each viewer count, each ``--workers`` count and each writer mode the bench runs a real server (a
simulated game, source -> runner -> hub -> WebSocket server, so capture time is stamped where a sensor
would stamp it): in this process (``--workers 0``), or this process (source, encoding) feeding N
``server.pool`` worker processes that share the port. It opens the viewers in ``--procs`` separate
load-generator processes (``server.loadgen``) and reports, over the measured window:

- ``added_ms`` p50 / p99: viewer receive time - the envelope's send time (the fan-out and the network),
  and ``added_arrival_ms``: the same to the kernel's arrival time stamp of the bytes in the viewer's socket
  (``SO_TIMESTAMPNS``), which leaves out the load generator's own wake-up and scheduling delay,
- ``sensor_to_client_ms`` p50 / p99: viewer receive time - capture time (also encode and hand-off),
- ``server_cpu``: CPU time of every server process (this one and each worker, user + system, from
  ``os.times`` and /proc) / wall time (1.0 = one core), split into user / system / workers;
  ``cpu_per_1000_viewers`` and ``viewers_per_core`` from it; ``loadgen_cpu``: the load generators' own;
  ``gc_collections`` / ``gc_full`` / ``gc_cpu_ms``: this process's garbage collections in the window (part of
  ``server_cpu``; a full one adds ~0.01 cores to a 10-s window, ``server.gctime``),
- ``bytes_per_frame`` and ``bytes_per_player``, delivered / expected messages and skipped sends.

Modes: ``shared`` (the server's default: one pre-built frame written to every transport),
``broadcast`` (``websockets.broadcast``) and ``naive`` (``await ws.send`` per viewer in turn); the
workers always use ``shared``. The load generators share the machine's cores with the server: on a
2-core machine their own scheduling delay is part of every latency figure, so their non-measuring
viewers are read in one sweep every ``--poll`` seconds rather than woken per frame, and they run as
``SCHED_BATCH`` (``--loadgen-sched``) so their wake-ups do not preempt the server. Keepalive pings
are off during the bench (the sink viewers do not parse frames, so they could not answer them).
"""

from __future__ import annotations

import argparse
import asyncio
import json
import os
import sys
import time
from dataclasses import dataclass

import numpy as np

from perception.argtypes import int_in, nonnegative_float, positive_float, positive_int
from server import codec
from server.app import StreamServer
from server.gctime import GcTimer
from server.hub import Hub
from server.loadgen import SCHEDULERS
from server.metrics import Metrics
from server.pool import PoolHub, WorkerPool, proc_cpu_seconds
from server.runner import SourceRunner
from server.sendloop import send_path
from server.source import SimulatedSource

__all__ = ["add_arguments", "run", "bench_once"]


def _counts(text: str) -> list[int]:
    """argparse type of --clients: comma-separated viewer counts, each 1..100000."""
    try:
        counts = [int(c) for c in text.split(",") if c.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a comma-separated list of integers") from None
    if not counts or any(not 1 <= c <= 100_000 for c in counts):
        raise argparse.ArgumentTypeError(f"{text!r}: each count must be in [1, 100000]")
    return counts


def _workers(text: str) -> list[int]:
    """argparse type of --workers: comma-separated worker counts, each 0..64."""
    try:
        counts = [int(c) for c in text.split(",") if c.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a comma-separated list of integers") from None
    if not counts or any(not 0 <= c <= 64 for c in counts):
        raise argparse.ArgumentTypeError(f"{text!r}: each count must be in [0, 64]")
    return counts


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--clients", type=_counts, default=[1000, 3000],
                        help="comma-separated viewer counts (default 1000,3000)")
    parser.add_argument("--rate", type=positive_float, default=10.0, help="frames per second (default 10)")
    parser.add_argument("--players", type=int_in(0, 64), default=10, help="players per frame, 0..64 (default 10)")
    parser.add_argument("--seconds", type=positive_float, default=None,
                        help="measured seconds per run (default 10; 600 with --soak)")
    parser.add_argument("--modes", default="shared,naive",
                        help="comma-separated writer modes: shared, broadcast, naive (default shared,naive)")
    parser.add_argument("--procs", type=positive_int, default=2, help="load-generator processes (default 2)")
    parser.add_argument("--workers", type=_workers, default=[0],
                        help="comma-separated fan-out worker process counts to run (0 = the one-process server; "
                             "default 0), e.g. 0,1,2; soak and stalled runs use the first")
    parser.add_argument("--poll", type=nonnegative_float, default=0.5, metavar="S",
                        help="the load generators read their non-measuring viewers in one sweep every S seconds "
                             "instead of on every frame, so they take less of the machine (default 0.5; 0 = read "
                             "every frame, the load generator before 2026-12-23)")
    parser.add_argument("--loadgen-sched", choices=SCHEDULERS, default="batch",
                        help="the load generators' CPU scheduling policy: batch (default: SCHED_BATCH, their wake-ups "
                             "do not preempt the server, which shares their cores) or normal")
    parser.add_argument("--probes", type=int_in(0, 100_000), default=200,
                        help="viewers that measure latency (default 200)")
    parser.add_argument("--stalled", type=int_in(0, 100_000), default=0, metavar="K",
                        help="fault run: each count twice, without and with K extra viewers that stop reading, "
                             "and the p99 ratio of the others")
    parser.add_argument("--soak", action="store_true",
                        help="soak run: the first --clients count, shared mode, --seconds (default 600) with the "
                             "server's memory (RSS) sampled every 10 s")
    parser.add_argument("--fuzz", type=int_in(0, 10**8), default=0, metavar="N",
                        help="instead: send N random / mutated client messages to a streaming server while a "
                             "well-behaved viewer watches (the fault test at full size: --fuzz 100000)")
    parser.add_argument("--floor", action="store_true",
                        help="instead: time a bare socket.send of one frame to each of N loopback sockets (no "
                             "asyncio, no WebSocket): this machine's lower bound for a one-thread fan-out")
    parser.add_argument("--out", default=None, metavar="FILE", help="also append each run's JSON to FILE as it ends")
    parser.add_argument("--json", action="store_true", help="print the results as JSON")


def _pct(values: list[int], q: float) -> float | None:
    return round(float(np.percentile(np.asarray(values) / 1000.0, q)), 3) if values else None


def _rss_mb() -> float:
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024.0
    return float("nan")


async def _sample_rss(out: list, period: float) -> None:
    t0 = time.monotonic()
    while True:
        out.append((round(time.monotonic() - t0, 1), round(_rss_mb(), 1)))
        await asyncio.sleep(period)


@dataclass
class _Served:
    """The server under test: in this process (``workers == 0``) or this process + a WorkerPool."""

    hub: Hub
    metrics: Metrics
    runner: SourceRunner
    server: object  # StreamServer or WorkerPool
    pool: WorkerPool | None = None

    def cpu_seconds(self) -> tuple[float, float, float]:
        """(user, system, of which workers) CPU seconds of every server process: this one (source, encoding,
        hub) and each worker."""
        t = os.times()
        user, system, workers = t.user, t.system, 0.0
        for pid in self.pool.pids() if self.pool else ():
            u, s = proc_cpu_seconds(pid)
            user, system, workers = user + u, system + s, workers + u + s
        return user, system, workers

    def dropped(self) -> float:
        if self.pool is not None:
            return self.pool.report_total("frames_dropped_total")
        return self.metrics.counter("frames_dropped_total")

    def viewers(self) -> int:
        return self.hub.viewer_count()

    def fanout_ms(self) -> float | None:
        if self.pool is not None:
            n = self.pool.report_total("fanout_n")
            return round(self.pool.report_total("fanout_s") / n * 1000, 3) if n else None
        fan = self.metrics.histograms.get("fanout")
        return round(fan.total / fan.n * 1000, 3) if fan and fan.n else None


async def _serve(mode: str, *, rate: float, players: int, max_conns: int, workers: int) -> _Served:
    src = SimulatedSource(players=players, seconds=1e6, backend="walkers", rate_hz=rate)
    metrics = Metrics()
    loop = asyncio.get_running_loop()
    if workers:
        hub = PoolHub(src.info, metrics)
        server = WorkerPool(hub, workers, "127.0.0.1", 0, {"max_per_address": max_conns, "ping_interval": None,
                                                          "ping_timeout": None})
    else:
        hub = Hub(src.info, metrics, naive=(mode == "naive"), write="shared" if mode == "naive" else mode)
        server = StreamServer(hub, "127.0.0.1", 0, max_per_address=max_conns, ping_interval=None, ping_timeout=None)
    runner = SourceRunner(src, hub, loop, stats_period_s=1e9)  # Stats once, before the window: count frames only
    await server.start()
    runner.start()
    return _Served(hub, metrics, runner, server, server if workers else None)


async def _load(url: str, n: int, *, procs: int, probes: int, seconds: float, stalled: int, poll: float,
                sched: str) -> list:
    """Start the load generators and wait until their viewers are connected."""
    gens = []
    for k in range(procs):
        count = n // procs + (1 if k < n % procs else 0)
        gens.append(await asyncio.create_subprocess_exec(
            sys.executable, "-m", "server.loadgen", url, str(count + (stalled if k == 0 else 0)),
            str(probes // procs), str(seconds), str(stalled if k == 0 else 0), str(poll), sched,
            stdin=asyncio.subprocess.PIPE, stdout=asyncio.subprocess.PIPE, limit=1 << 28))
    for g in gens:
        line = await asyncio.wait_for(g.stdout.readline(), 300)
        if line.strip() != b"ready":
            raise RuntimeError(f"load generator failed: {line!r}")
    return gens


async def _window(srv: _Served, gens: list, rss_period: float | None) -> dict:
    """Start the load generators' window, and take the server's CPU and counters over it."""
    for g in gens:
        g.stdin.write(b"go\n")
        await g.stdin.drain()
    await asyncio.sleep(1.0)  # the load generators' warm-up
    collector = GcTimer()
    collector.start()
    try:
        cpu0, wall0 = srv.cpu_seconds(), time.monotonic()
        drops0, frames0 = srv.dropped(), srv.hub.frames_published
        rss: list = []
        sampler = asyncio.get_running_loop().create_task(_sample_rss(rss, rss_period)) if rss_period else None
        outs = [json.loads((await g.stdout.readline()).decode()) for g in gens]
        cpu1, wall1 = srv.cpu_seconds(), time.monotonic()
    finally:
        collected = collector.stop()
    if sampler is not None:
        sampler.cancel()
    frames1 = srv.hub.frames_published
    if srv.pool is not None:
        await asyncio.sleep(1.2)  # the workers' next report (their counters arrive once a second)
    wall = max(wall1 - wall0, 1e-9)
    user, system, workers = ((b - a) / wall for a, b in zip(cpu0, cpu1, strict=True))
    return {"outs": outs, "rss": rss, "cpu": user + system, "wall": wall, "cpu_user": user, "cpu_system": system,
            "worker_cpu": workers,
            "frames": frames1 - frames0, "dropped": int(srv.dropped() - drops0), "gc": collected}


def _figures(srv: _Served, w: dict, *, n: int, mode: str, workers: int, rate: float, seconds: float,
             stalled: int, poll: float) -> dict:
    outs, rss, hub = w["outs"], w["rss"], srv.hub
    lat = [x for o in outs for x in o["latencies_us"]]
    added = [x for o in outs for x in o["added_us"]]
    arrival = [x for o in outs for x in o.get("arrival_us", ())]
    viewers = sum(o["viewers"] - o.get("stalled", 0) for o in outs)
    frame_bytes = len(hub.latest.frame_bytes) if hub.latest else 0
    players_now = len(hub.latest.frame.players) if hub.latest else 0
    expected = viewers * rate * seconds
    wire_bytes = 4 + len(codec.pack_bytes("frame", hub.latest.frame_bytes if hub.latest else b"",
                                          sequence=hub.sequence, capture_time_us=codec.now_us()))
    cpu = w["cpu"]
    return {
        "mode": mode, "workers": workers, "clients": n, "connected": viewers, "stalled": stalled,
        "failed": sum(o["failed"] for o in outs), "rate_hz": rate, "players": players_now, "seconds": seconds,
        "sink_poll_s": poll,
        "added_ms_p50": _pct(added, 50), "added_ms_p99": _pct(added, 99),
        # the same to the kernel's arrival time stamp in the viewer's socket: without the load generator's own
        # wake-up and scheduling delay (on a 2-core machine it shares the server's cores)
        "added_arrival_ms_p50": _pct(arrival, 50), "added_arrival_ms_p99": _pct(arrival, 99),
        "sensor_to_client_ms_p50": _pct(lat, 50), "sensor_to_client_ms_p99": _pct(lat, 99),
        "latency_samples": len(lat),
        "server_cpu": round(cpu, 3), "server_cpu_user": round(w["cpu_user"], 3),
        "server_cpu_system": round(w["cpu_system"], 3), "server_cpu_workers": round(w["worker_cpu"], 3),
        "cpu_per_1000_viewers": round(cpu * 1000 / max(viewers, 1), 4),
        # the same normalised by the frames the source actually released (a loaded machine releases fewer):
        # server CPU seconds per frame x 10 frames/s x 1000 / viewers = cores for 1,000 viewers at 10 Hz
        "cores_per_1000_at_10hz": round(cpu * w["wall"] / w["frames"] * 10 * 1000 / max(viewers, 1), 4)
        if w["frames"] else None,
        "loadgen_cpu": round(sum(o.get("cpu_s", 0.0) for o in outs) / seconds, 3),
        **w["gc"],  # this process's garbage collections in the window (inside server_cpu; server.gctime)
        "viewers_per_core": round(viewers / cpu) if cpu > 0 else None,
        "fanout_ms_mean": srv.fanout_ms(),
        "bytes_per_frame": wire_bytes,  # the whole WebSocket message: frame, envelope and WebSocket headers
        "bytes_per_player": round(frame_bytes / max(players_now, 1), 1),
        # probes count messages exactly; every viewer's bytes give the delivered share of the rest
        "delivered_ratio": round(sum(o["messages"] for o in outs)
                                 / max(sum(o["probes"] for o in outs) * rate * seconds, 1), 3),
        "delivered_bytes_ratio": round(sum(o["window_bytes"] for o in outs)
                                       / max(expected * wire_bytes, 1), 3),
        "frames_published": w["frames"], "skipped_sends": w["dropped"],
        "open_at_end": sum(o["open_at_end"] for o in outs),
        **({"rss_mb": rss, "rss_first_mb": rss[0][1], "rss_last_mb": rss[-1][1],
            "rss_max_mb": max(r[1] for r in rss)} if rss else {}),
    }


async def bench_once(n: int, mode: str, *, rate: float, players: int, seconds: float, procs: int,
                     probes: int, rss_period: float | None = None, stalled: int = 0, workers: int = 0,
                     poll: float = 0.0, sched: str = "normal") -> dict:
    """One run: ``n`` viewers, writer ``mode``, ``workers`` fan-out processes (0: one process); returns the
    figures (see the module docstring). With ``rss_period`` the server's RSS is sampled that often (soak).
    """
    srv = await _serve(mode, rate=rate, players=players, max_conns=n + stalled + 10, workers=workers)
    gens = []
    try:
        gens = await _load(srv.server.url, n, procs=procs, probes=probes, seconds=seconds, stalled=stalled,
                           poll=poll, sched=sched)
        if workers:
            await asyncio.sleep(1.2)  # the workers' reports of their viewers
        print(f"bench stream: {mode}, {workers or 'no'} workers: {srv.viewers()} viewers connected, measuring "
              f"{seconds:.0f} s ...", file=sys.stderr)
        w = await _window(srv, gens, rss_period)
        for g in gens:
            await g.wait()
    finally:
        for g in gens:
            if g.returncode is None:
                g.kill()
        await asyncio.to_thread(srv.runner.stop)
        await srv.server.stop()
    out = _figures(srv, w, n=n, mode=mode, workers=workers, rate=rate, seconds=seconds, stalled=stalled, poll=poll)
    out["loadgen_sched"] = sched
    out["send_path"] = send_path()  # how the compiled fan-out reaches the kernel (server.sendloop)
    return out


def _run_fuzz(args: argparse.Namespace) -> dict:
    from server.fuzz import fuzz_server

    print(f"bench stream: fuzzing with {args.fuzz} client messages ...", file=sys.stderr)
    r = asyncio.run(fuzz_server(args.fuzz, connections=8))
    print(f"bench stream: fuzz {r['sent']} messages in {r['seconds']} s: server parsed {r['server_received']}, "
          f"closed {r['server_bad']} bad connections {r['close_codes']}; the good viewer got "
          f"{r['viewer_frames']} frames, longest gap {r['viewer_max_gap_s']} s; source alive "
          f"{r['source_alive']}", file=sys.stderr)
    return {"bench": "stream-fuzz", "results": [r]}


def _run_floor(args: argparse.Namespace) -> dict:
    from server.sendfloor import send_floor

    out = []
    for n in args.clients:
        print(f"bench stream: send floor, {n} sockets ...", file=sys.stderr)
        r = send_floor(n, rate_hz=args.rate)
        out.append(r)
        print(f"bench stream: send floor {n} sockets: one send loop p50 {r['loop_ms_p50']} ms "
              f"({r['us_per_send_p50']} us per send), p99 {r['loop_ms_p99']} ms; CPU per send {r['cpu_us_per_send_p50']} us, "
              f"compiled loop {r['compiled_cpu_us_per_send_p50']} us", file=sys.stderr)
    return {"bench": "stream-floor", "results": out}


def _once(args: argparse.Namespace, n: int, mode: str = "shared", **kw) -> dict:
    kw.setdefault("workers", args.workers[0])
    return asyncio.run(bench_once(n, mode, rate=args.rate, players=args.players, seconds=args.seconds,
                                  procs=args.procs, probes=min(args.probes, n), poll=args.poll,
                                  sched=args.loadgen_sched, **kw))


def _run_soak(args: argparse.Namespace) -> dict:
    n = args.clients[0]
    args.seconds = args.seconds or 600.0
    print(f"bench stream: soak, {n} viewers for {args.seconds:.0f} s ...", file=sys.stderr)
    r = _once(args, n, rss_period=10.0)
    print(f"bench stream: soak {n} viewers {args.seconds:.0f} s: RSS {r['rss_first_mb']} -> "
          f"{r['rss_last_mb']} MB (max {r['rss_max_mb']}), added p99 {r['added_ms_p99']} ms, "
          f"delivered {r['delivered_ratio']:.3f}", file=sys.stderr)
    return {"bench": "stream-soak", "results": [r]}


def _run_stalled(args: argparse.Namespace) -> dict:
    out = []
    for n in args.clients:
        pair = [_once(args, n, stalled=k) for k in (0, args.stalled)]
        ratio = round(pair[1]["added_ms_p99"] / max(pair[0]["added_ms_p99"], 1e-9), 3)
        out.append({"clients": n, "stalled": args.stalled, "p99_ms_without": pair[0]["added_ms_p99"],
                    "p99_ms_with": pair[1]["added_ms_p99"], "p99_ratio": ratio,
                    "skipped_sends_with": pair[1]["skipped_sends"], "runs": pair})
        print(f"bench stream: {n} viewers, {args.stalled} stalled: others' p99 {pair[0]['added_ms_p99']} -> "
              f"{pair[1]['added_ms_p99']} ms (x{ratio}), {pair[1]['skipped_sends']} skipped sends", file=sys.stderr)
    return {"bench": "stream-stalled", "results": out}


def _ratios(results: list[dict]) -> None:
    """Each run's p99 and CPU against the one-process shared run of the same viewer count."""
    for r in results:
        base = next((b for b in results if b["clients"] == r["clients"] and b["mode"] == "shared"
                     and b["workers"] == 0), None)
        if base is None or base is r or not (base["added_ms_p99"] and r["added_ms_p99"]):
            continue
        r["p99_ratio_vs_shared"] = round(r["added_ms_p99"] / base["added_ms_p99"], 2)
        r["cpu_ratio_vs_shared"] = round(r["server_cpu"] / max(base["server_cpu"], 1e-9), 2)


def _run_fanout(args: argparse.Namespace, modes: list[str]) -> dict:
    results = []
    for n in args.clients:
        for w in args.workers:
            for m in modes if w == 0 else ["shared"]:  # the workers use the shared writer
                r = _once(args, n, m, workers=w)
                results.append(r)
                if args.out:
                    with open(args.out, "a") as f:
                        f.write(json.dumps(r) + "\n")
                print(f"bench stream: {n} viewers, {m}, {w} workers: added p50 {r['added_ms_p50']} ms, p99 "
                      f"{r['added_ms_p99']} ms; sensor->client p99 {r['sensor_to_client_ms_p99']} ms; server CPU "
                      f"{r['server_cpu']:.3f} cores ({r['cpu_per_1000_viewers']:.3f} per 1000 viewers); delivered "
                      f"{r['delivered_ratio']:.3f}", file=sys.stderr)
    _ratios(results)
    best = [r for r in results if r["mode"] == "shared"]
    print("bench stream: " + "; ".join(f"{r['clients']} viewers, {r['workers']} workers: p99 {r['added_ms_p99']} ms, "
                                       f"{r['cpu_per_1000_viewers']} cores per 1000" for r in best), file=sys.stderr)
    return {"bench": "stream", "results": results}


def run(args: argparse.Namespace) -> int:
    modes = [m.strip() for m in args.modes.split(",") if m.strip()]
    for m in modes:
        if m not in ("shared", "broadcast", "naive"):
            print(f"courtside: error: unknown mode '{m}' (shared, broadcast, naive)", file=sys.stderr)
            return 2
    if args.fuzz:
        out = _run_fuzz(args)
    elif args.floor:
        out = _run_floor(args)
    elif args.soak:
        out = _run_soak(args)
    else:
        args.seconds = args.seconds or 10.0
        out = _run_stalled(args) if args.stalled else _run_fanout(args, modes)
    if args.json:
        print(json.dumps(out, indent=1))
    return 0
