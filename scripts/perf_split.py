"""Where a stream server's CPU goes, from a ``perf record -g`` file: shares of its samples by kind of work.

    python scripts/perf_split.py perf.data --pids 1234,1240 [--since T0 --until T1] [--json]

Each sample of the given processes (all when ``--pids`` is left out) inside the window (``perf``'s clock,
seconds; record with ``-k CLOCK_MONOTONIC`` to compare with ``time.monotonic()``) goes to one kind, by its
call chain:

- ``loopback_rx``: the receiving viewer's TCP path (``net_rx_action`` / ``process_backlog``), which loopback
  runs in the sender's context; a viewer on another machine does this work on its own CPU;
- ``send_tx``: the rest of the kernel's ``send`` path (``sendto`` / ``tcp_sendmsg``);
- ``other_kernel``: any other kernel work (other system calls, scheduling, interrupts);
- ``python``: user space in the interpreter (``libpython`` / ``python``);
- ``other_user``: any other user space (numpy, protobuf, libc, compiled numba code).

``scripts/stream_ab.py --perf`` runs this on every run and adds ``cores_per_1000_less_loopback_rx`` (the
server's CPU less its ``loopback_rx`` share) as an extra column beside the full figure.

`wakeups` counts, from a ``perf record -e sched:sched_waking`` file, the wake-ups the given processes issued in
the window, by whom they woke: a load generator (``viewer``: a loopback receiver woken by a send, which on
a real network happens on the viewer's machine), the server's own processes (``own``) or anyone else.
"""

from __future__ import annotations

import argparse
import collections
import json
import subprocess
import sys

__all__ = ["KINDS", "classify", "split", "wakeups"]

KINDS = ("loopback_rx", "send_tx", "other_kernel", "python", "other_user")


def classify(frames: list[str]) -> str:
    """The kind of one sample from its call chain (``"symbol (dso)"`` strings, leaf first)."""
    if not frames:
        return "other_user"
    if "kernel" not in frames[0]:
        return "python" if "python" in frames[0] else "other_user"
    chain = " ".join(frames)
    if "net_rx_action" in chain or "process_backlog" in chain:
        return "loopback_rx"
    if "sendto" in chain or "tcp_sendmsg" in chain:
        return "send_tx"
    return "other_kernel"


def _samples(data: str):
    """``(pid, time_s, frames)`` of every sample in ``perf script`` output of ``data``."""
    out = subprocess.run(["perf", "script", "-i", data, "-F", "pid,time,ip,sym,dso"], capture_output=True,
                         text=True, check=True).stdout
    head, frames = None, []
    for line in out.splitlines():
        if not line.strip():
            continue
        if not line.startswith("\t"):
            if head is not None:
                yield (*head, frames)
            parts = line.split()
            head, frames = (int(parts[0]), float(parts[1].rstrip(":"))), []
        else:
            frames.append(" ".join(line.split()[1:]))
    if head is not None:
        yield (*head, frames)


def split(data: str, pids: set[int] | None = None, since: float | None = None, until: float | None = None) -> dict:
    """Shares of the samples of ``pids`` in ``[since, until]`` by kind (``KINDS``), and the sample count."""
    counts: collections.Counter = collections.Counter()
    for pid, t, frames in _samples(data):
        if (pids and pid not in pids) or (since is not None and t < since) or (until is not None and t > until):
            continue
        counts[classify(frames)] += 1
    n = sum(counts.values())
    return {"samples": n, **{k: round(counts[k] / n, 4) if n else None for k in KINDS}}


def wakeups(data: str, pids: set[int], own: set[int], viewers: set[int], since: float | None = None,
            until: float | None = None) -> dict:
    """Wake-ups issued by the processes ``pids`` in ``[since, until]``, from ``sched:sched_waking`` records,
    counted by the thread woken: one of ``viewers`` (the load generators' threads), of ``own`` (the server's
    threads) or another."""
    out = subprocess.run(["perf", "script", "-i", data, "-F", "pid,tid,time,trace"], capture_output=True,
                         text=True, check=True).stdout
    counts: collections.Counter = collections.Counter()
    for line in out.splitlines():
        head, _, trace = line.partition(": ")
        parts = head.split()
        if len(parts) < 2 or "pid=" not in trace:
            continue
        try:
            pid, t = int(parts[0].split("/")[0]), float(parts[-1].rstrip(":"))
            target = int(trace.split(" pid=", 1)[1].split()[0])
        except (ValueError, IndexError):
            continue
        if pid not in pids or (since is not None and t < since) or (until is not None and t > until):
            continue
        counts["viewer" if target in viewers else "own" if target in own else "other"] += 1
    return {k: counts[k] for k in ("viewer", "own", "other")}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("data", help="a perf.data file recorded with -g")
    ap.add_argument("--pids", default="", help="comma-separated process ids to count (default: all)")
    ap.add_argument("--since", type=float, default=None, help="first sample time to count (perf clock, s)")
    ap.add_argument("--until", type=float, default=None, help="last sample time to count (perf clock, s)")
    ap.add_argument("--json", action="store_true", help="print the shares as JSON")
    args = ap.parse_args()
    try:
        pids = {int(p) for p in args.pids.split(",") if p.strip()}
    except ValueError:
        print(f"perf_split: --pids: {args.pids!r} is not a list of integers", file=sys.stderr)
        return 2
    try:
        r = split(args.data, pids or None, args.since, args.until)
    except (OSError, subprocess.CalledProcessError) as exc:
        print(f"perf_split: {args.data}: perf script failed ({exc})", file=sys.stderr)
        return 1
    print(json.dumps(r) if args.json else "  ".join(f"{k} {v}" for k, v in r.items()))
    return 0


if __name__ == "__main__":
    sys.exit(main())
