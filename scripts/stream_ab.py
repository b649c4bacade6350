"""Side-by-side stream fan-out cost and latency of two source trees, with one and the same load generator.

    python scripts/stream_ab.py --trees /tmp/O1-base,. --clients 1000 --seconds 8 --workers 0,2 --rounds 3 --json

Each run is one ``server.bench.bench_once`` of a tree (its server, hub and fan-out workers: ``PYTHONPATH`` =
the tree) in a child process of its own; the viewers always come from the load generator of the tree this
script belongs to (``server.loadgen``: the same viewers, the same probes, kernel arrival time stamps, the
same scheduling policy), so only the server differs. The trees alternate within each round (every
``--workers`` count in turn) so a load change on a shared machine hits both alike, and which tree runs first
swaps every round (``first`` in the summary; use an even number of rounds), so that neither tree always
runs right after the other's. (Session 22: two trees of the same server code read 0.89–1.06 of each other,
one of them lower in 9 of 10 pairs whichever ran first: ratios within ~5 % are not a difference here.) The 1-minute load average is recorded
before and after every run. The summary gives, per round and worker count, the ratio of the second tree's
(``--trees`` old,new: the new one's) server CPU per 1,000 viewers at 10 Hz to the first's, and each tree's
added p99 latencies.

``--perf`` records every run with ``perf record -g`` and adds where the server's processes spent their
samples in the measured window (``scripts/perf_split.py``: the loopback receiver's TCP path, the rest of
``send``, other kernel work, the interpreter, other user space) and ``cores_per_1000_less_loopback_rx``, the
server's CPU less the receiver's share that loopback charges to the sender: an extra column, never the
headline figure.

``cores_per_1000_at_10hz_steady`` (an extra column too) is the same figure over the load generators' window
only: the bench's window ends when their results arrive, after every viewer has closed, so its figure also
holds the server's share of 1,000 disconnections (Close frames, handler exits, socket teardown). The child
samples the server's CPU and frame count every 50 ms and keeps the samples inside the load generators'
window (``window_mono``, CLOCK_MONOTONIC, in their results).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent.parent  # the tree whose load generator every run uses
KEYS = ("server_cpu", "server_cpu_user", "server_cpu_system", "server_cpu_workers", "cores_per_1000_at_10hz",
        "added_ms_p50", "added_ms_p99", "added_arrival_ms_p50", "added_arrival_ms_p99", "loadgen_cpu",
        "delivered_ratio", "frames_published", "skipped_sends", "connected", "fanout_ms_mean",
        "cores_per_1000_at_10hz_steady", "send_path",  # send_path: None for a tree older than session 24
        "gc_collections", "gc_full", "gc_cpu_ms")  # the window's garbage collections: None before session 25


def _pct(values: list[int], q: float) -> float | None:
    if not values:
        return None
    v = sorted(values)
    return round(v[min(len(v) - 1, int(round(q / 100 * (len(v) - 1))))] / 1000.0, 3)


def child(args: argparse.Namespace) -> None:
    """Run one bench in this process (the tree's code on sys.path) and print its figures as JSON."""
    import asyncio

    from server import bench

    outs: list = []
    window = bench._window

    span: dict = {}

    async def keep(srv, *a, **kw):
        span["since"], span["pids"] = time.monotonic(), _server_pids()
        span["own"], span["viewers"] = _tasks(span["pids"]), _tasks(_loadgen_pids())
        samples: list = []
        sampler = asyncio.get_running_loop().create_task(_sample(srv, samples))
        try:
            w = await window(srv, *a, **kw)
        finally:
            sampler.cancel()
        span["until"] = time.monotonic()
        outs.extend(w["outs"])
        span["steady"] = _steady(samples, w["outs"])
        return w

    spawn = asyncio.create_subprocess_exec

    async def exec_(*cmd, **kw):  # the load generator of this script's tree, with the same policy for either tree
        if "server.loadgen" in cmd and len(cmd) in (9, 10):  # without / with the policy argument
            poll = _polls(args.probe_poll)[0]
            cmd = (*cmd[:9], args.loadgen_sched, *([str(poll)] if poll > 0 else []))
            kw.update(cwd=str(HERE), env=dict(os.environ, PYTHONPATH=str(HERE)))  # -m puts the cwd first
        return await spawn(*cmd, **kw)

    bench._window, asyncio.create_subprocess_exec = keep, exec_
    r = asyncio.run(bench.bench_once(args.clients, "shared", rate=10.0, players=10, seconds=args.seconds, procs=2,
                                     probes=min(200, args.clients), workers=args.child_workers, poll=0.5))
    arrival = [x for o in outs for x in o.get("arrival_us", ())]
    r["added_arrival_ms_p50"], r["added_arrival_ms_p99"] = _pct(arrival, 50), _pct(arrival, 99)
    steady = span.pop("steady", None)
    if steady is not None and r.get("connected"):
        cpu_s, frames = steady
        r["cores_per_1000_at_10hz_steady"] = round(cpu_s / frames * 10 * 1000 / r["connected"], 4) if frames else None
    print(json.dumps({**{k: r.get(k) for k in KEYS}, "window": span}))


async def _sample(srv, out: list, period: float = 0.05) -> None:
    """(monotonic time, server CPU seconds of every server process, frames published) every ``period``."""
    import asyncio

    while True:
        user, system, _ = srv.cpu_seconds()
        out.append((time.monotonic(), user + system, srv.hub.frames_published))
        await asyncio.sleep(period)


def _steady(samples: list, outs: list) -> tuple[float, int] | None:
    """(server CPU seconds, frames published) between the load generators' window start and the first window
    end (``window_mono``; before any viewer closed), from the samples inside it; None without them."""
    spans = [o.get("window_mono") for o in outs]
    if not spans or None in spans:
        return None
    t0, t1 = max(s[0] for s in spans), min(s[1] for s in spans)
    inside = [x for x in samples if t0 <= x[0] <= t1]
    if len(inside) < 2:
        return None
    return inside[-1][1] - inside[0][1], inside[-1][2] - inside[0][2]


def _server_pids() -> list[int]:
    """This process and its children other than the load generators (the fan-out workers)."""
    pids = [os.getpid()]
    for task in Path("/proc/self/task").iterdir():
        for pid in (task / "children").read_text().split():
            try:
                cmd = Path(f"/proc/{pid}/cmdline").read_bytes()
            except OSError:
                continue
            if b"server.loadgen" not in cmd:
                pids.append(int(pid))
    return pids


def _loadgen_pids() -> list[int]:
    """This process's children that are load generators."""
    out = []
    for task in Path("/proc/self/task").iterdir():
        for pid in (task / "children").read_text().split():
            try:
                if b"server.loadgen" in Path(f"/proc/{pid}/cmdline").read_bytes():
                    out.append(int(pid))
            except OSError:
                continue
    return out


def _tasks(pids: list[int]) -> list[int]:
    """Every thread id of the processes ``pids``."""
    out = []
    for pid in pids:
        try:
            out += [int(t.name) for t in Path(f"/proc/{pid}/task").iterdir()]
        except OSError:
            continue
    return out


def _wakeup_columns(r: dict, data: Path) -> None:
    """Add the wake-ups the server's processes issued in the window (``perf_split.wakeups``) to run ``r``:
    counts by target and the viewers' wake-ups per frame sent to a viewer."""
    import perf_split

    w = r.pop("window", None) or {}
    try:
        c = perf_split.wakeups(str(data), set(w.get("pids") or ()), set(w.get("own") or ()),
                               set(w.get("viewers") or ()), w.get("since"), w.get("until"))
    except (OSError, subprocess.CalledProcessError) as exc:
        r["wakeups_error"] = f"perf script: {exc}"
        return
    finally:
        data.unlink(missing_ok=True)
    r["wakeups"] = c
    sends = (r.get("frames_published") or 0) * (r.get("connected") or 0)
    r["viewer_wakeups_per_send"] = round(c["viewer"] / sends, 4) if sends else None


def _perf_columns(r: dict, data: Path) -> None:
    """Add the perf split of the server's processes in the window (``scripts/perf_split.py``) to run ``r``."""
    import perf_split

    w = r.pop("window", None) or {}
    try:
        sp = perf_split.split(str(data), set(w.get("pids") or ()), w.get("since"), w.get("until"))
    except (OSError, subprocess.CalledProcessError) as exc:
        r["perf_error"] = f"perf script: {exc}"
        return
    finally:
        data.unlink(missing_ok=True)
    r["perf"] = sp
    cores = r.get("cores_per_1000_at_10hz")
    if cores and sp.get("loopback_rx") is not None:
        r["cores_per_1000_less_loopback_rx"] = round(cores * (1 - sp["loopback_rx"]), 4)


def _polls(text: str) -> list[float] | None:
    """``--probe-poll``'s seconds, or None when one is not a number within [0, 1]."""
    try:
        out = [float(x) for x in str(text).split(",") if x.strip()]
    except ValueError:
        return None
    return out if out and all(0 <= x <= 1 for x in out) else None


def one(tree: str, workers: int, args: argparse.Namespace, poll: float = 0.0) -> dict:
    """One child run of ``tree`` with ``workers`` fan-out processes (``poll``: the probes' sweep period)."""
    env = dict(os.environ, PYTHONPATH=tree)
    cmd = [sys.executable, str(Path(__file__).resolve()), "--child", "--child-workers", str(workers),
           "--clients", str(args.clients), "--seconds", str(args.seconds), "--loadgen-sched", args.loadgen_sched,
           "--probe-poll", str(poll)]
    data = None
    if args.perf or args.wakeups:  # the child and all it starts; the split keeps the server's processes in the window
        data = Path(tempfile.mkdtemp(prefix="stream_ab_")) / "perf.data"
        what = ["-e", "sched:sched_waking"] if args.wakeups else ["-F", str(args.perf_hz), "-g"]
        cmd = ["perf", "record", "-q", "-k", "CLOCK_MONOTONIC", *what, "-o", str(data), "--", *cmd]
    load0 = os.getloadavg()[0]
    p = subprocess.run(cmd, cwd=tree, env=env, capture_output=True, text=True, timeout=600)
    load1 = os.getloadavg()[0]
    lines = [x for x in p.stdout.splitlines() if x.startswith("{")]
    if p.returncode or not lines:
        tail = p.stderr.strip().splitlines()[-1:] or ["no output"]
        return {"tree": tree, "workers": workers, "error": f"exit {p.returncode}: {tail[0]}"}
    r = {"tree": tree, "workers": workers, "probe_poll_s": poll, "load_before": round(load0, 2), "load_after": round(load1, 2),
         **json.loads(lines[-1])}
    if data is not None:
        (_wakeup_columns if args.wakeups else _perf_columns)(r, data)
        data.parent.rmdir()
    else:
        r.pop("window", None)
    return r


def run_order(trees: list[str], rnd: int) -> list[str]:
    """The trees in the order round ``rnd`` runs them: as given in even rounds, swapped in odd ones."""
    return list(trees) if rnd % 2 == 0 else list(trees[::-1])


def summary(runs: list[dict], trees: list[str]) -> list[dict]:
    """Per round and worker count: the second tree's CPU per 1,000 viewers over the first's, and both p99s."""
    out = []
    for (rnd, w, poll) in sorted({(r["round"], r["workers"], r.get("probe_poll_s", 0.0)) for r in runs}):
        pair = {r["tree"]: r for r in runs if r["round"] == rnd and r["workers"] == w
                and r.get("probe_poll_s", 0.0) == poll and "error" not in r}
        if len(pair) < 2:
            continue
        a, b = pair[trees[0]], pair[trees[1]]
        first, second = (a, b) if runs.index(a) < runs.index(b) else (b, a)
        row = {"round": rnd, "workers": w, "probe_poll_s": poll, "first": Path(first["tree"]).name,
               "load": [first["load_before"], second["load_after"]],
               "cpu_per_1000": [a["cores_per_1000_at_10hz"], b["cores_per_1000_at_10hz"]],
               "added_p99": [a["added_ms_p99"], b["added_ms_p99"]],
               "arrival_p99": [a["added_arrival_ms_p99"], b["added_arrival_ms_p99"]],
               "loadgen_cpu": [a["loadgen_cpu"], b["loadgen_cpu"]]}
        if a["cores_per_1000_at_10hz"] and b["cores_per_1000_at_10hz"]:
            row["cpu_ratio"] = round(b["cores_per_1000_at_10hz"] / a["cores_per_1000_at_10hz"], 3)
        if a.get("cores_per_1000_at_10hz_steady") and b.get("cores_per_1000_at_10hz_steady"):
            row["steady"] = [a["cores_per_1000_at_10hz_steady"], b["cores_per_1000_at_10hz_steady"]]
            row["steady_ratio"] = round(row["steady"][1] / row["steady"][0], 3)
        if "perf" in a and "perf" in b:
            row["less_loopback_rx"] = [a.get("cores_per_1000_less_loopback_rx"), b.get("cores_per_1000_less_loopback_rx")]
            row["loopback_rx_share"] = [a["perf"]["loopback_rx"], b["perf"]["loopback_rx"]]
        if "wakeups" in a and "wakeups" in b:
            row["viewer_wakeups_per_send"] = [a["viewer_wakeups_per_send"], b["viewer_wakeups_per_send"]]
        out.append(row)
    return out


def _parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--trees", default=None, help="two comma-separated source trees: old,new")
    ap.add_argument("--clients", type=int, default=1000, help="viewers per run (default 1000)")
    ap.add_argument("--seconds", type=float, default=8.0, help="measured seconds per run (default 8)")
    ap.add_argument("--workers", default="0,2", help="comma-separated fan-out worker counts (default 0,2)")
    ap.add_argument("--rounds", type=int, default=3, help="rounds (default 3)")
    ap.add_argument("--loadgen-sched", choices=("normal", "batch"), default="batch",
                    help="the load generators' scheduling policy (default batch)")
    ap.add_argument("--probe-poll", default="0", metavar="S[,S...]",
                    help="read the probes too in sweeps every S seconds (default 0: off, each probe on the load "
                         "generator's event loop as in the bench): no send wakes a reader on loopback; their "
                         "added latency then holds the sweep's wait, the arrival column stays exact; several "
                         "values alternate within each round (e.g. 0,0.02)")
    ap.add_argument("--perf", action="store_true",
                    help="record every run with perf (-g) and add where the server's CPU went (scripts/perf_split.py) "
                         "and its CPU less the loopback receiver's share (an extra column; perf's own sampling "
                         "adds a little CPU to these runs)")
    ap.add_argument("--wakeups", action="store_true",
                    help="record every run's sched:sched_waking events instead (perf) and add the wake-ups the "
                         "server's processes issued in the window by target: the viewers' (loopback receivers "
                         "woken by a send), the server's own threads', others'; not with --perf")
    ap.add_argument("--perf-hz", type=int, default=499, help="perf sampling rate with --perf (default 499)")
    ap.add_argument("--out", default=None, metavar="FILE", help="also append each run's JSON to FILE as it ends")
    ap.add_argument("--json", action="store_true", help="print all runs and the summary as JSON")
    ap.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("--child-workers", type=int, default=0, help=argparse.SUPPRESS)
    return ap


def main() -> int:
    args = _parser().parse_args()
    if args.perf and args.wakeups:
        print("stream_ab: --perf and --wakeups: one at a time", file=sys.stderr)
        return 2
    polls = _polls(args.probe_poll)
    if polls is None:
        print(f"stream_ab: --probe-poll: {args.probe_poll!r} is not a list of seconds within [0, 1]", file=sys.stderr)
        return 2
    if args.child:
        child(args)
        return 0
    trees = [str(Path(t).resolve()) for t in (args.trees or "").split(",") if t]
    if len(trees) != 2 or not all(Path(t, "server", "bench.py").is_file() for t in trees):
        print("stream_ab: --trees: give two source trees (each with server/bench.py), old,new", file=sys.stderr)
        return 2
    try:
        workers = [int(w) for w in args.workers.split(",") if w.strip()]
    except ValueError:
        print(f"stream_ab: --workers: {args.workers!r} is not a list of integers", file=sys.stderr)
        return 2
    runs = []
    for rnd in range(args.rounds):
        for w, poll, t in ((w, poll, t) for w in workers for poll in polls for t in run_order(trees, rnd)):
            r = {"round": rnd, **one(t, w, args, poll)}
            runs.append(r)
            if args.out:
                with open(args.out, "a") as f:
                    f.write(json.dumps(r) + "\n")
            print(f"stream_ab: round {rnd} {Path(t).name} workers {w} probe poll {poll}: " + (r.get("error") or
                  f"cpu/1000@10Hz {r['cores_per_1000_at_10hz']} steady {r.get('cores_per_1000_at_10hz_steady')} p99 {r['added_ms_p99']} ms arrival p99 "
                  f"{r['added_arrival_ms_p99']} ms loadgen {r['loadgen_cpu']} load {r['load_before']}"),
                  file=sys.stderr)
    out = {"bench": "stream-ab", "trees": trees, "clients": args.clients, "seconds": args.seconds,
           "loadgen_sched": args.loadgen_sched, "probe_poll_s": polls, "runs": runs, "summary": summary(runs, trees)}
    if args.json:
        print(json.dumps(out, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
