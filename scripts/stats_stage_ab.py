"""Side-by-side CPU time and outputs of the stats stage (``StatsEngine.step`` with the identity layer) of two trees.

    python scripts/stats_stage_ab.py --rig soccer-16 --players 22 --frames 20 --trees /tmp/OS17-base,. --rounds 3

The tracker's output of every frame of a one-thread pipeline run (no pose) of the first tree over
``scripts/pipeline_ab.py``'s simulated frames (the same pickle; simulated when missing) is recorded; then each
tree replays it in a child process of its own (``PYTHONPATH`` = the tree, its threads set as its command line
sets them: ``perception.device.set_threads(1)``), a fresh stats engine and identity layer each pass, the trees
alternating and each round starting with the other tree. Reported: the stage's process CPU ms a frame (the least
of ``--passes`` passes, after ``--warmup`` untimed frames; BLAS worker threads included), the calling thread's
alone, the dearest frame's process CPU, and a SHA-256 of every frame's stats and identities (equal when the two
trees decide the same).
"""

from __future__ import annotations

import hashlib
import pickle
import time
from pathlib import Path

from ab_common import replay_ab


def record(frames_file: Path, out: Path) -> None:
    """Run this tree's one-thread pipeline (no pose) on the frames, recording every frame's tracks."""
    from perception.device import set_threads
    from perception.pipeline import Pipeline, PipelineOptions

    set_threads(1)
    data = pickle.loads(frames_file.read_bytes())
    pipe = Pipeline(data["rig"], data["court"], options=PipelineOptions(pose=None, pose_process=False))
    steps = [pickle.dumps(out.tracks) for out in pipe.run(f for f, _g in data["pairs"])]
    out.write_bytes(pickle.dumps({"rig": data["rig"], "court": data["court"], "steps": steps}))


def _engine(rig, court):
    """A fresh stats engine with its identity layer, built as ``perception.pipeline.Pipeline`` builds it."""
    from perception.analytics import StatsEngine
    from perception.config import CourtsideConfig
    from perception.identity import IdentityConfig, IdentityLayer

    config = CourtsideConfig()
    ids = IdentityLayer(IdentityConfig(roster_size=config.tracking.roster_size))
    return StatsEngine(config.analytics, court=court, rate_hz=rig.rate_hz, identities=ids), ids


def replay(steps_file: Path, passes: int, warmup: int) -> dict:
    """This tree's stats stage on the recorded tracks: CPU ms a frame (least of ``passes``) and the digest."""
    from perception.device import set_threads

    set_threads(1)
    d = pickle.loads(steps_file.read_bytes())
    steps = [pickle.loads(s) for s in d["steps"]]
    best = (float("inf"), 0.0, 0.0)
    digest = ""
    for _ in range(passes):
        engine, ids = _engine(d["rig"], d["court"])
        h = hashlib.sha256()
        cpu = thread = dearest = 0.0
        for k, tracks in enumerate(steps):
            c0, t0 = time.process_time(), time.thread_time()
            stats = engine.step(tracks)
            c1, t1 = time.process_time(), time.thread_time()
            if k >= warmup:
                cpu, thread, dearest = cpu + c1 - c0, thread + t1 - t0, max(dearest, c1 - c0)
            h.update(repr((sorted(stats.items()), sorted(ids.holders().items()))).encode())
        best = min(best, (cpu, thread, dearest))
        digest = h.hexdigest()[:16]
    timed = max(len(steps) - warmup, 1)
    return {"cpu_ms_per_frame": round(1000 * best[0] / timed, 2), "thread_ms_per_frame": round(1000 * best[1] / timed, 2),
            "dearest_frame_ms": round(1000 * best[2], 1), "frames": timed, "sha256": digest}


def main() -> int:
    return replay_ab(__file__, __doc__, "/tmp/OS17-base,.", record, replay, name="stats_stage_ab", what="the tracks", digest="sha256",
                     same="same_outputs")


if __name__ == "__main__":
    raise SystemExit(main())
