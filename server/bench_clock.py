"""`courtside bench clock`: what the game clock costs and how fast a clock command reaches a viewer.

    courtside bench clock --players 22 --commands 20 --json

- bytes: one Stats message of ``--players`` players (no heatmaps) without and with the GameClock field;
- splits: `perception.analytics.periods.PeriodSplits` per frame (``step``) and per Stats tick (``splits``), µs;
- control: an in-process server (simulated walkers, 10 Hz, a manual clock) and a WebSocket viewer;
  ``--commands`` times POST /clock (start / stop in turn) until the viewer holds a Stats message with the
  new running state: the median and the worst, ms (the command waits for the next frame: up to 100 ms).
"""

from __future__ import annotations

import argparse
import asyncio
import json
import statistics
import time
import urllib.request

from perception.analytics.clock import GameClock, preset_for
from perception.analytics.periods import PeriodSplits
from perception.argtypes import positive_int
from perception.tools.analytics.bench import simulated_walk
from server import codec

__all__ = ["add_arguments", "run", "measure_bytes", "measure_splits", "measure_control"]


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--players", type=positive_int, default=22, help="players on the field (default 22)")
    parser.add_argument("--frames", type=positive_int, default=6000, help="frames for the splits timing (default 6000)")
    parser.add_argument("--commands", type=positive_int, default=20, help="clock commands timed end to end (default 20)")
    parser.add_argument("--json", action="store_true", help="print the result as JSON")


def _engine_stats(players: int, frames: int):
    from perception.analytics.engine import StatsEngine

    eng = StatsEngine(field_size=(28.0, 15.0), rate_hz=10.0)
    for tf in simulated_walk(players, frames):
        yield tf, eng.step(tf)


def measure_bytes(players: int) -> dict:
    stats = dict(next(s for i, (_tf, s) in enumerate(_engine_stats(players, 20)) if i == 19))
    clock = GameClock(preset_for("basketball"), "auto").update(1_000_000)
    plain = len(codec.encode_stats(stats, 20, heatmaps=False).SerializeToString())
    clocked = len(codec.encode_stats(stats, 20, heatmaps=False, clock=clock).SerializeToString())
    return {"stats_bytes": plain, "stats_with_clock_bytes": clocked, "clock_bytes": clocked - plain}


def measure_splits(players: int, frames: int) -> dict:
    clock = GameClock(preset_for("basketball", periods=4, period_minutes=frames / 10 / 60 / 4), "auto")
    splits, step_s, tick_s, ticks = PeriodSplits(), 0.0, 0.0, 0
    for i, (tf, stats) in enumerate(_engine_stats(players, frames)):
        state = clock.update(int(tf.t * 1e6))
        t0 = time.perf_counter()
        splits.step(stats, state)
        step_s += time.perf_counter() - t0
        if i % 10 == 0:  # a Stats tick (1 Hz)
            t0 = time.perf_counter()
            splits.splits()
            tick_s += time.perf_counter() - t0
            ticks += 1
    return {"split_step_us": round(1e6 * step_s / frames, 2), "splits_per_tick_us": round(1e6 * tick_s / ticks, 1),
            "periods": splits.periods()}


async def _control(commands: int) -> list[float]:
    from server.client import StreamClient
    from server.local import LocalStream
    from server.source import SimulatedSource

    source = SimulatedSource(players=10, seconds=600.0, backend="walkers", rate_hz=10.0)
    clock = GameClock(preset_for("basketball"), "manual")
    out = []
    async with LocalStream(source, clock=clock, server_options={"control_token": "bench"}) as s:
        async with StreamClient(s.url) as c:
            await s.wait_frames(5)
            for i in range(commands):
                name = "start" if i % 2 == 0 else "stop"
                req = urllib.request.Request(f"{s.http}/clock?cmd={name}", method="POST",
                                             headers={"Authorization": "Bearer bench"})
                t0 = time.perf_counter()
                await asyncio.to_thread(lambda r=req: urllib.request.urlopen(r, timeout=5).read())
                while True:
                    env = await c.recv(timeout=5)
                    if env.WhichOneof("payload") == "stats" and env.stats.clock.running == (name == "start"):
                        break
                out.append(1e3 * (time.perf_counter() - t0))
                await asyncio.sleep(0.3)
    return out


def measure_control(commands: int) -> dict:
    ms = asyncio.run(_control(commands))
    return {"commands": len(ms), "command_to_viewer_ms": {"median": round(statistics.median(ms), 1),
                                                          "max": round(max(ms), 1)}}


def run(args: argparse.Namespace) -> int:
    out = {"players": args.players, **measure_bytes(args.players), **measure_splits(args.players, args.frames),
           **measure_control(args.commands)}
    if args.json:
        print(json.dumps(out, indent=2))
    else:
        print(f"clock: +{out['clock_bytes']} bytes per Stats ({out['stats_bytes']} -> {out['stats_with_clock_bytes']}); "
              f"splits {out['split_step_us']} us per frame, {out['splits_per_tick_us']} us per tick; "
              f"command -> viewer {out['command_to_viewer_ms']['median']} ms median, "
              f"{out['command_to_viewer_ms']['max']} ms max")
    return 0
