"""Side-by-side CPU time and outputs of the multi-view 2D consistency step (``make_consistent``) of two trees.

    python scripts/consistency_ab.py --rig soccer-16 --players 22 --frames 20 --trees /tmp/OP-base,. --rounds 2

Every ``make_consistent`` call of a one-thread pipeline run of the first tree over ``scripts/pipeline_ab.py``'s
simulated frames (the same pickle; simulated when missing) is recorded with its outputs; then each tree replays
the recorded calls in a child process of its own (``PYTHONPATH`` = the tree), the trees alternating for
``--rounds`` rounds: CPU ms a frame (the least of ``--passes`` passes, process CPU) and each output against
the recording (the largest difference of the confidences and errors, and how many decisions differ: swaps,
lowered joints, agreeing views, checked joints).
"""

from __future__ import annotations

import json
import os
import pickle
import sys
import time
from pathlib import Path

from ab_common import frame_parser, frames_file, missing_trees, run_in_tree


def record(frames_file: Path, out: Path) -> None:
    """Run this tree's one-thread pipeline on the frames, recording every ``make_consistent`` call."""
    import numba
    import numpy as np
    import torch

    import perception.pose.estimator as est
    from perception.pipeline import Pipeline, PipelineOptions

    torch.set_num_threads(1)
    numba.set_num_threads(1)
    data = pickle.loads(frames_file.read_bytes())
    calls, real = [], est.make_consistent

    def recorded(pose2d, cameras, boxes, *args):
        r = real(pose2d, cameras, boxes, *args)
        calls.append({"pose2d": np.array(pose2d), "boxes": np.array(boxes), "args": args, "out": r.pose2d,
                      "error": r.error, "agree": r.agree, "swapped": r.swapped, "lowered": r.lowered})
        return r

    est.make_consistent = recorded
    pipe = Pipeline(data["rig"], data["court"], options=PipelineOptions(pose="fast"))
    frames = sum(1 for _ in pipe.run(f for f, _g in data["pairs"]))
    out.write_bytes(pickle.dumps({"rig": data["rig"], "calls": calls, "frames": frames}))


def replay(calls_file: Path, passes: int) -> dict:
    """This tree's ``make_consistent`` on the recorded calls: CPU ms a frame and the outputs' differences."""
    import numpy as np

    from perception.pose.pose2d_consistency import make_consistent

    d = pickle.loads(calls_file.read_bytes())
    cams, calls = d["rig"].cameras, d["calls"]
    run = [make_consistent(c["pose2d"], cams, c["boxes"], *c["args"]) for c in calls]  # compiles, warms
    best = float("inf")
    for _ in range(passes):
        t0 = time.process_time()
        run = [make_consistent(c["pose2d"], cams, c["boxes"], *c["args"]) for c in calls]
        best = min(best, time.process_time() - t0)
    conf = err = 0.0
    decisions = 0
    for c, r in zip(calls, run, strict=True):
        if r.pose2d.size:
            conf = max(conf, float(np.abs(r.pose2d - c["out"]).max()))
            a, b = (np.nan_to_num(x, nan=-1.0, posinf=1e9) for x in (r.error, c["error"]))
            err = max(err, float(np.abs(a - b).max()))
        decisions += int(r.swapped != c["swapped"]) + int(r.lowered != c["lowered"])
        decisions += int((r.agree != c["agree"]).sum()) + int((np.isnan(r.error) != np.isnan(c["error"])).sum())
    return {"ms_per_frame": 1000 * best / max(d["frames"], 1), "calls": len(calls), "frames": d["frames"],
            "max_conf_diff": conf, "max_error_diff": err, "decision_diffs": decisions,
            "swapped": sum(r.swapped for r in run), "lowered": sum(r.lowered for r in run)}


def main() -> int:
    p = frame_parser(__doc__, "/tmp/OP-base,.", 2)
    p.add_argument("--passes", type=int, default=3, help="replays of the calls per run; the least CPU counts")
    args = p.parse_args()
    if args.record:
        record(Path(args.record.split(",")[0]), Path(args.record.split(",")[1]))
        return 0
    if args.replay:
        print(json.dumps(replay(Path(args.replay), args.passes)))
        return 0
    trees = args.trees.split(",")
    bad = missing_trees(trees)
    if len(trees) != 2 or bad or args.rounds < 1 or args.passes < 1:
        print(f"consistency_ab: --trees must name two source trees (not found: {', '.join(bad) or '-'}); "
              "--rounds and --passes at least 1", file=sys.stderr)
        return 2
    frames = frames_file(args)
    calls = Path(f"/tmp/consistency_ab_{frames.stem}.calls.pkl")
    print(f"recording the calls of {trees[0]} on {frames}", file=sys.stderr)
    run_in_tree(__file__, trees[0], "--record", f"{frames},{calls}")
    rounds = []
    for r in range(args.rounds):
        row = {"load_avg_1m": os.getloadavg()[0]}
        for name, tree in zip(("old", "new"), trees, strict=True):
            row[name] = json.loads(run_in_tree(__file__, tree, "--replay", str(calls), "--passes", str(args.passes)))
            print(f"round {r + 1} {name}: {row[name]}", file=sys.stderr)
        row["ratio"] = row["old"]["ms_per_frame"] / max(row["new"]["ms_per_frame"], 1e-9)
        rounds.append(row)
    summary = {"rig": args.rig, "players": args.players, "frames": args.frames, "trees": trees, "rounds": rounds}
    print(json.dumps(summary, indent=2) if args.json else
          " ".join(f"{r['old']['ms_per_frame']:.2f} -> {r['new']['ms_per_frame']:.2f} ms a frame" for r in rounds))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
