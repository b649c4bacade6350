"""``courtside bench dashboard``: the dashboard's refresh cost with N players at 10 Hz.

Fills a position history with a simulated random-walk game (``perception.tools.analytics.bench.simulated_walk``,
positions folded into the court) of ``--minutes``, hands it to the app as its live reader, and times
full reruns of ``dashboard/app.py`` under Streamlit's ``AppTest`` in each view (table, speed series,
court, heatmaps, comparison, periods), adding one second of frames (10 per player) before each rerun,
as the live ``st.fragment`` refresh sees it (a full rerun also redraws the sidebar: an upper bound). The first run is timed on its own: it replays the whole
history through the engine (what a settings change costs).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import time
from pathlib import Path

import numpy as np

__all__ = ["measure", "add_arguments", "run"]

APP = Path(__file__).resolve().parent / "app.py"


def _fold(xy: np.ndarray, hl: float, hw: float) -> np.ndarray:
    """Reflect positions into [-hl, hl] x [-hw, hw] (a random walk that stays on the court)."""
    out = xy.copy()
    for k, h in ((0, hl), (1, hw)):
        p = np.mod(out[:, k] + h, 4 * h)
        out[:, k] = np.where(p > 2 * h, 4 * h - p, p) - h
    return out


VIEWS = ("Players", "Speed", "Court", "Heatmaps", "Compare", "Periods")


class _Feed:
    """A StreamReader filled from a simulated walk, one slice of frames at a time."""

    def __init__(self, players: int, frames: int, rate_hz: float):
        from dashboard.stream_client import StreamReader
        from perception.geometry.courts import basketball_court
        from perception.tools.analytics.bench import simulated_walk
        from proto import courtside_pb2 as pb
        from server import codec

        self.court = court = basketball_court()
        self.walk = simulated_walk(players, frames, rate_hz, seed=0)
        self.url = "ws://bench.invalid/"
        self.reader = reader = StreamReader(self.url)
        hello = codec.make_hello(game_id="bench", court=court, rate_hz=rate_hz)
        for pid in range(1, players + 1):
            hello.roster.append(pb.PlayerProfile(player_id=pid, team=(pid - 1) % 2, number=pid))
        reader.hello = hello
        reader.history.reset((court.length, court.width))
        self.t0_us = 1_800_000_000_000_000
        self.pos = 0

    def feed(self, n: int) -> None:
        """Append the walk's next ``n`` frames to the reader's history."""
        reader, court = self.reader, self.court
        for tf in self.walk[self.pos:self.pos + n]:
            xy = _fold(np.asarray(tf.xy), court.length / 2 - 0.2, court.width / 2 - 0.2)
            reader.history.append(self.t0_us + int(round(tf.t * 1e6)), reader.frames, tf.ids, xy)
            reader.frames += 1
        self.pos += n
        reader.connects, reader._connected, reader._last_frame = 1, True, time.monotonic()


def _summary(ms: list[float]) -> dict:
    ms = sorted(ms)
    return {"median": round(statistics.median(ms), 1), "p95": round(ms[min(len(ms) - 1, int(0.95 * len(ms)))], 1),
            "max": round(ms[-1], 1)}


def _cold(at, progress, warm_frames: int, players: int) -> tuple[float, int]:
    """The first run with the recomputed numbers (a replay of the whole history): seconds, table rows."""
    at.run()  # no server totals here (no /stats.json): time the dashboard's own recomputation
    at.sidebar.radio(key="numbers").set_value("Recomputed here with these settings")
    t = time.perf_counter()
    at.run()
    cold = time.perf_counter() - t
    if at.exception:
        raise RuntimeError(f"the app failed: {at.exception[0].message}")
    if progress:
        progress(f"cold run (replay of {warm_frames} frames x {players} players): {cold * 1e3:.0f} ms")
    tables = [d.value for d in at.dataframe if "pct_of_top" in d.value.columns]
    return cold, len(tables[0]) if tables else 0


def _time_views(at, feed: _Feed, views, refreshes: int, fps: int, progress) -> tuple[dict, dict]:
    """Wall and CPU milliseconds of each view's refreshes, one second of frames before each."""
    per_view: dict[str, list[float]] = {}
    cpu_view: dict[str, list[float]] = {}  # process CPU time: less sensitive to other jobs on the machine
    for view in views:
        at.radio(key="view").set_value(view)
        at.run()  # untimed: the switch itself
        for _ in range(refreshes):
            feed.feed(fps)
            t, c = time.perf_counter(), time.process_time()
            at.run()
            per_view.setdefault(view, []).append((time.perf_counter() - t) * 1e3)
            cpu_view.setdefault(view, []).append((time.process_time() - c) * 1e3)
            if at.exception:
                raise RuntimeError(f"the app failed in view {view}: {at.exception[0].message}")
        if progress:
            progress(f"view {view}: median {statistics.median(per_view[view]):.0f} ms wall "
                     f"({statistics.median(cpu_view[view]):.0f} ms CPU), max {max(per_view[view]):.0f} ms "
                     f"over {refreshes} refreshes")
    return per_view, cpu_view


def measure(players: int = 22, minutes: float = 10.0, refreshes: int = 10, rate_hz: float = 10.0,
            progress=None, views: tuple[str, ...] = VIEWS) -> dict:
    """Time the dashboard's refreshes.

    Args:
        players: players on court.
        minutes: game time already in the history when the timing starts.
        refreshes: timed reruns per view (each after one more second of frames).
        views: the dashboard views to time (the app's view selector).
        rate_hz: frame rate.
        progress: callable(str) for progress lines.
    Returns:
        {"players", "rate_hz", "history_frames", "cold_ms", "refresh_ms": {"median", "p95", "max"}, ...}
    """
    import streamlit as st
    from streamlit.testing.v1 import AppTest

    from dashboard.stream_client import StreamReader

    fps = int(round(rate_hz))
    warm_frames = int(minutes * 60 * rate_hz)
    feed = _Feed(players, warm_frames + (refreshes * len(views) + 1) * fps, rate_hz)
    reader = feed.reader
    feed.feed(warm_frames)
    StreamReader.registry[feed.url] = reader
    os.environ["COURTSIDE_STREAM_URL"] = feed.url
    st.cache_resource.clear()
    try:
        at = AppTest.from_file(str(APP), default_timeout=120)
        cold, rows = _cold(at, progress, warm_frames, players)
        if len(reader.history) != warm_frames:
            raise RuntimeError(f"history holds {len(reader.history)} frames, expected {warm_frames}")
        per_view, cpu_view = _time_views(at, feed, views, refreshes, fps, progress)
        if len(reader.history) != warm_frames + refreshes * len(views) * fps:
            raise RuntimeError("the timed refreshes did not all get one second of new frames")
    finally:
        StreamReader.registry.pop(feed.url, None)
        st.cache_resource.clear()
    every = [x for v in per_view.values() for x in v]
    every_cpu = [x for v in cpu_view.values() for x in v]
    return {"players": players, "rate_hz": rate_hz, "history_frames": len(reader.history), "history_minutes": minutes,
            "refreshes_per_view": refreshes, "table_rows": rows, "cold_ms": round(cold * 1e3, 1),
            "refresh_ms": _summary(every), "refresh_cpu_ms": _summary(every_cpu),
            "per_view_ms": {v: _summary(ms) for v, ms in per_view.items()},
            "per_view_cpu_ms": {v: _summary(ms) for v, ms in cpu_view.items()},
            "goal_ms": 300, "what": "AppTest rerun of dashboard/app.py after 1 s of new frames (per view)"}


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--players", type=int, default=22, help="players on court (default 22)")
    parser.add_argument("--minutes", type=float, default=10.0, help="game minutes already in the history (default 10)")
    parser.add_argument("--refreshes", type=int, default=10, help="timed refreshes per view (default 10)")
    parser.add_argument("--rate", type=float, default=10.0, help="frame rate, Hz (default 10)")
    parser.add_argument("--json", action="store_true", help="print the result as JSON")


def run(args: argparse.Namespace) -> int:
    res = measure(args.players, args.minutes, args.refreshes, args.rate,
                  progress=lambda m: print(f"bench dashboard: {m}", file=sys.stderr))
    if args.json:
        print(json.dumps(res, indent=2))
    r = res["refresh_ms"]
    c = res["refresh_cpu_ms"]
    print(f"bench dashboard: refresh {r['median']:.0f} ms median, {r['p95']:.0f} ms p95, {r['max']:.0f} ms max wall; "
          f"CPU {c['median']:.0f} ms median, {c['max']:.0f} ms max "
          f"({res['players']} players, {res['rate_hz']:g} Hz, {res['history_minutes']:g} min history; "
          f"cold {res['cold_ms']:.0f} ms; goal <= 300)", file=sys.stderr)
    return 0
