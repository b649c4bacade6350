"""The stream bench's machinery on a small run: viewers connect, frames arrive, figures are filled."""

from __future__ import annotations

import asyncio

from server.bench import bench_once


def test_bench_once_small():
    r = asyncio.run(bench_once(12, "shared", rate=20.0, players=4, seconds=1.5, procs=1, probes=4, stalled=2))
    assert r["connected"] == 12 and r["failed"] == 0 and r["stalled"] == 2
    assert r["latency_samples"] >= 4 * 20 and r["added_ms_p50"] is not None
    assert 0.8 <= r["delivered_ratio"] <= 1.1
    assert r["players"] == 4 and 0 < r["bytes_per_player"] <= 150
