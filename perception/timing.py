"""Stage timers: the numbers `/metrics` and `courtside bench` read (no ad-hoc prints)."""

from __future__ import annotations

import os
import time
from collections import defaultdict
from contextlib import contextmanager
from dataclasses import dataclass, field

import numpy as np

__all__ = ["StageTimers", "machine_ref_ms", "steal_s", "thread_wait_s"]


@dataclass
class StageTimers:
    """Wall-clock milliseconds per stage, kept for the last ``window`` frames."""

    window: int = 1000
    samples: dict[str, list[float]] = field(default_factory=lambda: defaultdict(list))
    totals: dict[str, float] = field(default_factory=lambda: defaultdict(float))
    counts: dict[str, int] = field(default_factory=lambda: defaultdict(int))

    @contextmanager
    def time(self, stage: str):
        t0 = time.perf_counter()
        try:
            yield
        finally:
            self.add(stage, (time.perf_counter() - t0) * 1000.0)

    def add(self, stage: str, ms: float) -> None:
        s = self.samples[stage]
        s.append(ms)
        if len(s) > self.window:
            del s[: len(s) - self.window]
        self.totals[stage] += ms
        self.counts[stage] += 1

    def last(self, stage: str) -> float:
        s = self.samples.get(stage)
        return s[-1] if s else 0.0

    def summary(self) -> dict[str, dict[str, float]]:
        """Per stage: mean, p50, p99 and max ms over the window, and the frame count."""
        out = {}
        for stage, s in self.samples.items():
            a = np.asarray(s)
            out[stage] = {"mean_ms": float(a.mean()), "p50_ms": float(np.percentile(a, 50)),
                          "p99_ms": float(np.percentile(a, 99)), "max_ms": float(a.max()),
                          "frames": int(self.counts[stage])}
        return out


def machine_ref_ms(repeats: int = 7, n: int = 300_000) -> float:
    """The machine's speed now: the median thread-CPU ms of ``repeats`` runs of a fixed pure-Python loop (the
    thread's own CPU clock, so the time other processes hold the core is not in it). On a shared VM the same
    work's CPU time moves with what the host runs beside it; a run timed in a slow phase reads higher here."""
    times = []
    for _ in range(max(1, repeats)):
        t0 = time.thread_time()
        s = 0
        for i in range(n):
            s += i * i
        times.append(1000.0 * (time.thread_time() - t0))
    return float(np.median(times))


def thread_wait_s(native_id: int) -> float | None:
    """Seconds the thread (its OS id, ``threading.Thread.native_id``) has so far spent ready to run but waiting
    for a core (Linux: the second field of ``/proc/self/task/ID/schedstat``); None where the OS has no such
    file."""
    try:
        with open(f"/proc/self/task/{native_id}/schedstat") as f:
            return int(f.read().split()[1]) / 1e9
    except (OSError, ValueError, IndexError):
        return None


def steal_s(path: str = "/proc/stat") -> float | None:
    """CPU-seconds the hypervisor has so far run something else while this machine's virtual CPUs were ready
    (all CPUs together; Linux: the ``steal`` column of ``/proc/stat``'s ``cpu`` line, in clock ticks); None
    where the OS has no such file or column. On a shared VM a run that reads high here lost time no code of
    ours spent."""
    try:
        with open(path) as f:
            fields = f.readline().split()
        if fields[0] != "cpu" or len(fields) < 9:
            return None
        return int(fields[8]) / os.sysconf("SC_CLK_TCK")
    except (OSError, ValueError, IndexError):
        return None
