"""`courtside bench stats`: the live engine's cost in microseconds per player per frame.

Input is a seeded simulated random walk (players accelerate randomly, speeds clipped to 8 m/s, 5 cm
position noise) at 10 Hz, built before timing; one `StatsEngine.step` per frame is timed. The goal is
<= 20 us per player per frame.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import time

import numpy as np

from perception.analytics.config import AnalyticsConfig
from perception.analytics.engine import StatsEngine, TrackFrame
from perception.types import Track, Tracks, TrackStatus

__all__ = ["simulated_walk", "measure", "add_arguments", "run"]


def simulated_walk(players: int, frames: int, rate_hz: float = 10.0, seed: int = 0) -> list[TrackFrame]:
    """A simulated random-walk game: ``frames`` TrackFrames of ``players`` players."""
    rng = np.random.default_rng(seed)
    dt = 1.0 / rate_hz
    xy = rng.uniform([-12, -6], [12, 6], (players, 2))
    vel = np.zeros((players, 2))
    ids = np.arange(1, players + 1, dtype=np.int64)
    out = []
    for i in range(frames):
        vel = vel + rng.normal(0.0, 3.0 * dt ** 0.5, (players, 2))
        sp = np.linalg.norm(vel, axis=1, keepdims=True)
        vel = np.where(sp > 8.0, vel * 8.0 / np.maximum(sp, 1e-9), vel)
        xy = xy + vel * dt
        out.append(TrackFrame(i * dt, ids, xy + rng.normal(0.0, 0.05, xy.shape)))
    return out


def _as_tracks(frames: list[TrackFrame]) -> list[Tracks]:
    res = []
    for i, f in enumerate(frames):
        tr = [Track(int(pid), np.array([x, y, 0.9, 0.5, 0.5, 1.8, 0.0]), np.zeros(3), TrackStatus.CONFIRMED)
              for pid, (x, y) in zip(f.ids.tolist(), f.xy.tolist(), strict=True)]
        res.append(Tracks(i, int(round(f.t * 1e6)), tr))
    return res


def measure(players: int = 23, frames: int = 3000, smoothing: str = "savgol", repeats: int = 3,
            use_tracks: bool = False, progress=None) -> dict:
    """Time the live engine; the best of ``repeats`` runs.

    Returns:
        dict with us_per_player_frame (wall clock), cpu_us_per_player_frame (this process's CPU time:
        steadier on a shared machine), us_per_frame, players, frames, smoothing, window, lag_s.
    """
    cfg = AnalyticsConfig(smoothing=smoothing)
    data = simulated_walk(players, frames)
    feed = _as_tracks(data) if use_tracks else data
    best = best_cpu = float("inf")
    eng = None
    for r in range(repeats):
        eng = StatsEngine(cfg, field_size=(28.0, 15.0))
        t0, c0 = time.perf_counter(), time.process_time()
        for f in feed:
            eng.step(f)
        el = time.perf_counter() - t0
        best = min(best, el)
        best_cpu = min(best_cpu, time.process_time() - c0)
        if progress:
            progress(f"run {r + 1}/{repeats}: {el * 1e6 / (players * frames):.2f} us per player-frame")
    eng.flush()
    return {"us_per_player_frame": best * 1e6 / (players * frames), "us_per_frame": best * 1e6 / frames,
            "cpu_us_per_player_frame": best_cpu * 1e6 / (players * frames),
            "players": players, "frames": frames, "input": "Tracks" if use_tracks else "TrackFrame",
            "smoothing": eng.smoother.kind, "window": eng.smoother.window, "lag_s": eng.lag_s,
            "goal_us": 20.0, "repeats": repeats, "cpu_count": os.cpu_count(), "machine": platform.machine(),
            "python": platform.python_version(), "loadavg_1min": os.getloadavg()[0]}


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--players", type=int, default=23, help="players per frame (default 23)")
    parser.add_argument("--frames", type=int, default=3000, help="frames at 10 Hz (default 3000 = 5 min)")
    parser.add_argument("--smoothing", default="savgol", choices=["savgol", "butterworth", "kalman", "none"])
    parser.add_argument("--repeats", type=int, default=3, help="timed runs; the best counts (default 3)")
    parser.add_argument("--tracks", action="store_true", help="feed perception.types.Tracks instead of arrays")
    parser.add_argument("--json", action="store_true", help="print the result as JSON")


def run(args: argparse.Namespace) -> int:
    res = measure(args.players, args.frames, args.smoothing, args.repeats, args.tracks,
                  progress=lambda m: print(f"bench stats: {m}", file=sys.stderr))
    if args.json:
        print(json.dumps(res, indent=2))
    print(f"bench stats: {res['us_per_player_frame']:.2f} us per player per frame wall, "
          f"{res['cpu_us_per_player_frame']:.2f} CPU ({res['players']} players, "
          f"{res['frames']} frames, {res['smoothing']}, input {res['input']}; goal <= 20)", file=sys.stderr)
    return 0
