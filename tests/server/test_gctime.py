"""The bench's garbage-collection figures (server.gctime): collections counted and timed only in the window."""

from __future__ import annotations

import gc
import threading

from server.gctime import GcTimer


def _cycles(n: int) -> None:
    for _ in range(n):
        a: list = []
        a.append(a)


def test_counts_only_collections_inside_the_window():
    t = GcTimer()
    gc.collect()
    t.start()
    gc.collect(0)
    gc.collect(2)
    threading.Thread(target=gc.collect, args=(1,)).start()  # another thread's collection counts too
    out = t.stop()
    gc.collect()  # after stop: not counted
    assert gc.callbacks.count(t._callback) == 0
    assert out["gc_collections"] >= 3 and out["gc_full"] >= 1
    assert out["gc_cpu_ms"] >= 0 and t.stop() == out  # stop twice: the same figures


def test_a_full_collection_over_many_objects_takes_measurable_cpu():
    keep = [[i] for i in range(300_000)]  # tracked objects a full collection walks
    t = GcTimer()
    t.start()
    _cycles(10)
    gc.collect()
    out = t.stop()
    assert out["gc_full"] == 1 and out["gc_cpu_ms"] > 0.5
    assert len(keep) == 300_000
