"""Measure `replay --loop` pacing: frames a viewer receives in each 1-s pass of a 1-s, 10 Hz recording.

    python scripts/replay_loop_rate.py [--passes 3] [--json]

Writes a 10-frame walkers recording (10 Hz), serves it with --loop on loopback, and counts the frames one
viewer receives per second over the passes (10 per pass when every pass is paced).
"""

from __future__ import annotations

import argparse
import asyncio
import json
import tempfile
import time
from pathlib import Path

from server import codec
from server.client import StreamClient
from server.hub import Published
from server.local import LocalStream
from server.recorder import Recorder
from server.replay import RecordingSource
from server.source import SimulatedSource


def _record(path: Path) -> None:
    src = SimulatedSource(players=4, seconds=1.0, backend="walkers", rate_hz=10.0)
    with Recorder(path, codec.make_hello(game_id="loop", rate_hz=10.0)) as rec:
        for st in src.states():
            f = codec.encode_frame(st.tracks, st.poses)
            rec.write_published(Published(st.frame_id, st.t_capture_us, f, f.SerializeToString()))


async def _measure(path: Path, passes: int) -> dict:
    async with LocalStream(RecordingSource(path, loop=True)) as s, StreamClient(s.url) as viewer:
        await viewer.next_frame()
        t0, times = time.monotonic(), []
        while time.monotonic() - t0 < passes:
            env = await viewer.recv(2)
            if env.WhichOneof("payload") == "frame":
                times.append(time.monotonic() - t0)
        alive = s.runner.alive and s.runner.error is None
    per_pass = [sum(1 for t in times if k <= t < k + 1) for k in range(passes)]
    return {"passes": passes, "frames_per_pass": per_pass, "frames": len(times),
            "rate_hz": round(sum(per_pass) / passes, 2), "runner_alive": alive}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--passes", type=int, default=3)
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as d:
        path = Path(d) / "loop.csrec"
        _record(path)
        out = asyncio.run(_measure(path, args.passes))
    print(json.dumps(out) if args.json else f"{out['frames_per_pass']} frames per pass, {out['rate_hz']} Hz")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
