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

import argparse
import hashlib
import json
import os
import pickle
import sys
import time
from pathlib import Path

from ab_common import frame_parser, frames_file, missing_trees, run_in_tree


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


def _parser() -> argparse.ArgumentParser:
    p = frame_parser(__doc__, "/tmp/OS17-base,.", 3, warmup_help="untimed frames at the start of each pass")
    p.add_argument("--passes", type=int, default=2, help="replays of the frames per run; the least CPU counts")
    return p


def main() -> int:
    args = _parser().parse_args()
    if args.record:
        record(Path(args.record.split(",")[0]), Path(args.record.split(",")[1]))
        return 0
    if args.replay:
        print(json.dumps(replay(Path(args.replay), args.passes, args.warmup)))
        return 0
    trees = args.trees.split(",")
    bad = missing_trees(trees)
    if len(trees) != 2 or bad or args.rounds < 1 or args.passes < 1 or args.warmup < 0:
        print(f"stats_stage_ab: --trees must name two source trees (not found: {', '.join(bad) or '-'}); "
              "--rounds and --passes at least 1, --warmup at least 0", file=sys.stderr)
        return 2
    frames = frames_file(args)
    steps = Path(f"/tmp/stats_stage_ab_{frames.stem}.steps.pkl")
    print(f"recording the tracks of {trees[0]} on {frames}", file=sys.stderr)
    run_in_tree(__file__, trees[0], "--record", f"{frames},{steps}")
    rounds = []
    for r in range(args.rounds):
        row = {"load_avg_1m": os.getloadavg()[0]}
        order = (("old", trees[0]), ("new", trees[1]))
        for name, tree in order if r % 2 == 0 else order[::-1]:
            row[name] = json.loads(run_in_tree(__file__, tree, "--replay", str(steps), "--passes", str(args.passes),
                                          "--warmup", str(args.warmup)))
            print(f"round {r + 1} {name}: {row[name]}", file=sys.stderr)
        row["cpu_ratio"] = row["old"]["cpu_ms_per_frame"] / max(row["new"]["cpu_ms_per_frame"], 1e-9)
        row["same_outputs"] = row["old"]["sha256"] == row["new"]["sha256"]
        rounds.append(row)
    ratios = sorted(r["cpu_ratio"] for r in rounds)
    summary = {"rig": args.rig, "players": args.players, "frames": args.frames, "trees": trees, "rounds": rounds,
               "median_cpu_ratio": ratios[len(ratios) // 2], "same_outputs": all(r["same_outputs"] for r in rounds)}
    print(json.dumps(summary, indent=2) if args.json else
          f"stats stage old/new CPU a frame: median {summary['median_cpu_ratio']:.3f}, same outputs: {summary['same_outputs']}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
