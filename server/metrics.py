"""Server counters and latency histograms, rendered as Prometheus text for ``/metrics``.

Pure bookkeeping (no I/O): the server, the source worker and the fan-out increment these; the HTTP
route renders them. Stage timers (``Metrics.stage("encode")``) are what ``courtside bench stream``
and ``/metrics`` both read.
"""

from __future__ import annotations

import bisect
import threading
import time
from collections import defaultdict
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field

__all__ = ["Histogram", "Metrics", "LATENCY_BUCKETS_S"]

# seconds: 0.1 ms .. 1 s
LATENCY_BUCKETS_S = (0.0001, 0.00025, 0.0005, 0.001, 0.0025, 0.005, 0.01, 0.02, 0.05, 0.1, 0.25, 0.5, 1.0)


@dataclass
class Histogram:
    """A cumulative histogram with fixed upper bounds (Prometheus semantics)."""

    bounds: tuple[float, ...] = LATENCY_BUCKETS_S
    counts: list[int] = field(default_factory=list)  # per bound, plus one overflow bucket
    total: float = 0.0  # sum of observations
    n: int = 0

    def __post_init__(self) -> None:
        if not self.counts:
            self.counts = [0] * (len(self.bounds) + 1)

    def observe(self, value: float) -> None:
        """Add one observation."""
        self.counts[bisect.bisect_left(self.bounds, value)] += 1
        self.total += value
        self.n += 1

    def quantile(self, q: float) -> float:
        """Upper bound of the bucket holding quantile ``q`` (inf when it is in the overflow bucket)."""
        if self.n == 0:
            return 0.0
        rank, acc = q * self.n, 0
        for bound, c in zip(self.bounds + (float("inf"),), self.counts, strict=True):
            acc += c
            if acc >= rank:
                return bound
        return float("inf")


class Metrics:
    """Every number ``/metrics`` shows; thread-safe increments (the source runs in a worker thread)."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self.counters: dict[str, float] = defaultdict(float)  # "name" or 'name{label="v"}' -> value
        self.gauges: dict[str, float] = defaultdict(float)
        self.histograms: dict[str, Histogram] = {}
        self.started = time.time()

    def inc(self, name: str, value: float = 1.0, **labels: str) -> None:
        """Add ``value`` to a counter (``courtside_`` prefix is added on output)."""
        key = _key(name, labels)
        with self._lock:
            self.counters[key] += value

    def set_counter(self, name: str, value: float, **labels: str) -> None:
        """Set a counter that is counted elsewhere (e.g. a source's bad-input count); never lower it."""
        key = _key(name, labels)
        with self._lock:
            self.counters[key] = max(self.counters[key], value)

    def set(self, name: str, value: float, **labels: str) -> None:
        """Set a gauge."""
        with self._lock:
            self.gauges[_key(name, labels)] = value

    def observe(self, stage: str, seconds: float) -> None:
        """Record one latency of a pipeline stage."""
        with self._lock:
            h = self.histograms.get(stage)
            if h is None:
                h = self.histograms[stage] = Histogram()
            h.observe(seconds)

    @contextmanager
    def stage(self, stage: str) -> Iterator[None]:
        """Time a block as one observation of ``stage``."""
        t0 = time.perf_counter()
        try:
            yield
        finally:
            self.observe(stage, time.perf_counter() - t0)

    def counter(self, name: str, **labels: str) -> float:
        """Current value of a counter (0 when never incremented)."""
        with self._lock:
            return self.counters.get(_key(name, labels), 0.0)

    def render(self) -> str:
        """Prometheus text exposition format (version 0.0.4)."""
        lines: list[str] = []
        with self._lock:
            counters = dict(self.counters)
            gauges = dict(self.gauges)
            hists = {k: Histogram(h.bounds, list(h.counts), h.total, h.n) for k, h in self.histograms.items()}
        gauges["uptime_seconds"] = time.time() - self.started
        for kind, table in (("counter", counters), ("gauge", gauges)):
            seen = set()
            for key in sorted(table):
                base = key.split("{", 1)[0]
                if base not in seen:
                    seen.add(base)
                    lines.append(f"# TYPE courtside_{base} {kind}")
                lines.append(f"courtside_{key} {_num(table[key])}")
        if hists:
            lines.append("# TYPE courtside_stage_latency_seconds histogram")
        for stage in sorted(hists):
            h = hists[stage]
            acc = 0
            for bound, c in zip(h.bounds, h.counts, strict=False):
                acc += c
                lines.append(f'courtside_stage_latency_seconds_bucket{{stage="{stage}",le="{bound}"}} {acc}')
            lines.append(f'courtside_stage_latency_seconds_bucket{{stage="{stage}",le="+Inf"}} {h.n}')
            lines.append(f'courtside_stage_latency_seconds_sum{{stage="{stage}"}} {_num(h.total)}')
            lines.append(f'courtside_stage_latency_seconds_count{{stage="{stage}"}} {h.n}')
        return "\n".join(lines) + "\n"


def _key(name: str, labels: dict[str, str]) -> str:
    if not labels:
        return name
    inner = ",".join(f'{k}="{_escape(str(v))}"' for k, v in sorted(labels.items()))
    return f"{name}{{{inner}}}"


def _escape(v: str) -> str:
    return v.replace("\\", "\\\\").replace('"', '\\"').replace("\n", "\\n")


def _num(v: float) -> str:
    return str(int(v)) if float(v).is_integer() else repr(float(v))
