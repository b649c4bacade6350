"""The stream bench's machinery on a small run: viewers connect, frames arrive, figures are filled."""

from __future__ import annotations

import asyncio

from server.bench import bench_once


def test_bench_once_small():
    r = asyncio.run(bench_once(12, "shared", rate=20.0, players=4, seconds=1.5, procs=1, probes=4, stalled=2))
    assert r["connected"] == 12 and r["failed"] == 0 and r["stalled"] == 2
    assert r["latency_samples"] >= 4 * 20 and r["added_ms_p50"] is not None
    assert r["added_arrival_ms_p50"] is not None and r["added_arrival_ms_p99"] <= r["added_ms_p99"] + 1.0
    assert 0.8 <= r["delivered_ratio"] <= 1.1
    assert r["players"] == 4 and 0 < r["bytes_per_player"] <= 150


def test_bench_once_with_workers_and_polled_sinks():
    r = asyncio.run(bench_once(12, "shared", rate=20.0, players=4, seconds=1.5, procs=1, probes=4, workers=2,
                               poll=0.2))
    assert r["connected"] == 12 and r["failed"] == 0 and r["workers"] == 2 and r["sink_poll_s"] == 0.2
    assert r["latency_samples"] >= 4 * 20 and 0.8 <= r["delivered_ratio"] <= 1.1
    assert 0.7 <= r["delivered_bytes_ratio"] <= 1.3  # the polled sinks' bytes, read in sweeps
    assert r["server_cpu"] > 0 and r["server_cpu_workers"] > 0
    assert abs(r["server_cpu_user"] + r["server_cpu_system"] - r["server_cpu"]) < 0.01
    assert r["loadgen_cpu"] >= 0 and r["cpu_per_1000_viewers"] > 0
