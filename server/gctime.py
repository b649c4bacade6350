"""The cyclic garbage collector's share of a measured window: collections and their CPU, in this process.

``courtside bench stream`` reports it beside ``server_cpu`` (which already holds it): a full collection
(generation 2) walks every tracked object of the server (~191,500 after start-up, ~245,000 at the end of a
1,000-viewer window) and took 85–150 ms of CPU on the shared 2-core VM at load ~10, which would add ~0.01
cores to a 10-s window; the windows measured held none, only 3–7 ms of younger collections
(docs/bench/history/stream-workers.md, "Session 25 (stream)"). Collections run on whichever thread allocates
when a threshold is crossed; each is timed with that thread's CPU clock (``time.thread_time``).
"""

from __future__ import annotations

import gc
import threading
import time
from dataclasses import dataclass, field

__all__ = ["GcTimer"]


@dataclass
class GcTimer:
    """Collections between ``start()`` and ``stop()``: count, full (generation 2) count, CPU ms."""

    count: int = 0
    full: int = 0
    cpu_ms: float = 0.0
    _began: dict[int, float] = field(default_factory=dict, repr=False)
    _on: bool = field(default=False, repr=False)

    def start(self) -> None:
        if not self._on:
            gc.callbacks.append(self._callback)
            self._on = True

    def stop(self) -> dict:
        """Stop counting; the figures as a dict (``gc_collections``, ``gc_full``, ``gc_cpu_ms``)."""
        if self._on:
            gc.callbacks.remove(self._callback)
            self._on = False
        return {"gc_collections": self.count, "gc_full": self.full, "gc_cpu_ms": round(self.cpu_ms, 2)}

    def _callback(self, phase: str, info: dict) -> None:
        key = threading.get_ident()
        if phase == "start":
            self._began[key] = time.thread_time()
            return
        t0 = self._began.pop(key, None)
        if t0 is None:  # started before start()
            return
        self.count += 1
        self.full += info.get("generation") == 2
        self.cpu_ms += (time.thread_time() - t0) * 1000.0
