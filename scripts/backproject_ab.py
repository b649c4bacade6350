"""Side-by-side CPU time and outputs of the compiled heatmap back-projection (``perception.pose.kernels.backproject``)
of two source trees.

    python scripts/backproject_ab.py --rig soccer-16 --players 22 --frames 20 --trees /tmp/OS16-base,. --rounds 2

The arguments of the last ``--calls`` kernel calls of a one-thread pipeline run of the first tree over
``scripts/pipeline_ab.py``'s simulated frames (the same pickle; simulated when missing) are recorded; each tree
then runs its own kernel on them in a child process of its own (``PYTHONPATH`` = the tree, one numba thread),
the trees alternating and each round starting with the other tree: the least thread CPU of ``--reps`` runs of
each call, in ms a call, and whether both trees' volumes are equal bit for bit.
"""

from __future__ import annotations

import argparse
import json
import os
import pickle
import sys
import time
from pathlib import Path

from ab_common import frame_parser, frames_file, missing_trees, run_in_tree


def record(frames_file: Path, out: Path, calls: int) -> None:
    """Run this tree's one-thread pipeline on the frames, recording the last ``calls`` kernel calls' arguments."""
    import numba
    import numpy as np
    import torch

    import perception.pose.kernels as kernels
    from perception.pipeline import Pipeline, PipelineOptions

    torch.set_num_threads(1)
    numba.set_num_threads(1)
    data = pickle.loads(frames_file.read_bytes())
    seen, real = [], kernels.backproject

    def recorded(*args):
        seen.append(tuple(a.copy() if isinstance(a, np.ndarray) else a for a in args))
        del seen[:-calls]
        return real(*args)

    kernels.backproject = recorded
    pipe = Pipeline(data["rig"], data["court"], options=PipelineOptions(pose="fast", pose_process=False))
    for _ in pipe.run(f for f, _g in data["pairs"]):
        pass
    out.write_bytes(pickle.dumps(seen))


def replay(calls_file: Path, reps: int, volumes: Path) -> dict:
    """This tree's kernel on the recorded calls: ms a call (least thread CPU of ``reps``); volumes to ``volumes``."""
    import numba
    import numpy as np

    from perception.pose.kernels import backproject

    numba.set_num_threads(1)
    calls = pickle.loads(calls_file.read_bytes())
    total, outs = 0.0, []
    for args in calls:
        vol = args[-1].copy()
        backproject(*args[:-1], vol)  # compiles or loads, warms
        best = float("inf")
        for _ in range(reps):
            t0 = time.thread_time()
            backproject(*args[:-1], vol)
            best = min(best, time.thread_time() - t0)
        total += best
        outs.append(vol)
    np.savez(volumes, *outs)
    return {"ms_per_call": round(1000 * total / max(len(calls), 1), 2), "calls": len(calls)}


def _parser() -> argparse.ArgumentParser:
    p = frame_parser(__doc__, "/tmp/OS16-base,.", 2)
    p.add_argument("--calls", type=int, default=6, help="kernel calls recorded (the run's last ones)")
    p.add_argument("--reps", type=int, default=12, help="runs of each call; the least CPU counts")
    return p


def _equal(a: Path, b: Path) -> bool:
    import numpy as np

    with np.load(a) as x, np.load(b) as y:
        return x.files == y.files and all(np.array_equal(x[k], y[k]) for k in x.files)


def main() -> int:
    args = _parser().parse_args()
    if args.record:
        frames, out = args.record.split(",")
        record(Path(frames), Path(out), args.calls)
        return 0
    if args.replay:
        calls, vols = args.replay.split(",")
        print(json.dumps(replay(Path(calls), args.reps, Path(vols))))
        return 0
    trees = args.trees.split(",")
    bad = missing_trees(trees)
    if len(trees) != 2 or bad or min(args.rounds, args.calls, args.reps) < 1:
        print(f"backproject_ab: --trees must name two source trees (not found: {', '.join(bad) or '-'}); "
              "--rounds, --calls and --reps at least 1", file=sys.stderr)
        return 2

    frames = frames_file(args)
    calls = Path(f"/tmp/backproject_ab_{frames.stem}.calls.pkl")
    print(f"recording {args.calls} kernel calls of {trees[0]} on {frames}", file=sys.stderr)
    run_in_tree(__file__, trees[0], "--record", f"{frames},{calls}", "--calls", str(args.calls))
    rounds = []
    for r in range(args.rounds):
        row: dict = {"load_avg_1m": os.getloadavg()[0]}
        order = (("old", trees[0]), ("new", trees[1]))
        for name, tree in order if r % 2 == 0 else order[::-1]:
            vols = Path(f"/tmp/backproject_ab_{frames.stem}.{name}.npz")
            row[name] = json.loads(run_in_tree(__file__, tree, "--replay", f"{calls},{vols}", "--reps", str(args.reps)))
            print(f"round {r + 1} {name}: {row[name]}", file=sys.stderr)
        row["cpu_ratio"] = row["old"]["ms_per_call"] / max(row["new"]["ms_per_call"], 1e-9)
        row["same_volumes"] = _equal(*(Path(f"/tmp/backproject_ab_{frames.stem}.{n}.npz") for n in ("old", "new")))
        rounds.append(row)
    ratios = sorted(r["cpu_ratio"] for r in rounds)
    summary = {"rig": args.rig, "players": args.players, "trees": trees, "rounds": rounds,
               "median_cpu_ratio": ratios[len(ratios) // 2], "same_volumes": all(r["same_volumes"] for r in rounds)}
    print(json.dumps(summary, indent=2) if args.json else
          f"back-projection old/new CPU a call: median {summary['median_cpu_ratio']:.3f}, "
          f"same volumes: {summary['same_volumes']}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
