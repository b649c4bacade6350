"""The geometric detector of two source trees side by side on frames pickled by pipeline_ab.py: equality, CPU ms.

    python scripts/detection_ab.py /tmp/pipeline_ab_soccer-16_22_30_11.pkl --trees /work/wt/O3-base,. --json

Each tree's detector runs in a child process of its own (``PYTHONPATH`` = the tree) over the same frames, the
trees alternating for ``--rounds`` rounds, timed by CPU clock after one untimed warm-up frame. Reports CPU ms
per frame of each, their ratio and whether every output (boxes, scores, per-view boxes and validity, the
outer band's boxes) is equal bit for bit.
"""

from __future__ import annotations

import argparse
import json
import os
import pickle
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def child(frames_file: str, out: str, frames: int) -> None:
    from perception.pipeline import Pipeline, PipelineOptions

    data = pickle.loads(Path(frames_file).read_bytes())
    pairs = data["pairs"][: frames or None]
    det = Pipeline(data["rig"], data["court"], options=PipelineOptions(pose=None)).detector
    det.step(pairs[0][0])
    rows, cpu = [], 0.0
    for frame, _gt in pairs:
        c0 = time.process_time()
        d = det.step(frame)
        cpu += time.process_time() - c0
        rows.append((d.boxes, d.scores, d.boxes2d, d.valid2d, d.outside_boxes))
    Path(out).write_bytes(pickle.dumps({"rows": rows, "cpu_ms": 1000 * cpu / len(pairs)}))


def _same(a: list, b: list) -> bool:
    import numpy as np

    return len(a) == len(b) and all(np.array_equal(u, v) for x, y in zip(a, b, strict=True)
                                    for u, v in zip(x, y, strict=True))


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("frames_file", help="a pickle written by scripts/pipeline_ab.py")
    p.add_argument("--trees", default="/work/wt/O1-base,.", help="two source trees, old first")
    p.add_argument("--frames", type=int, default=0, help="use the first N frames (0: all)")
    p.add_argument("--rounds", type=int, default=2)
    p.add_argument("--child", nargs=2, default=None, help=argparse.SUPPRESS)
    p.add_argument("--json", action="store_true")
    args = p.parse_args()
    if args.child:
        child(args.child[0], args.child[1], args.frames)
        return 0
    trees = args.trees.split(",")
    if len(trees) != 2 or not Path(args.frames_file).is_file():
        p.error(f"need two --trees and an existing frames file, got {args.trees!r}, {args.frames_file!r}")
    rounds = []
    with tempfile.TemporaryDirectory() as tmp:
        for r in range(args.rounds):
            res = {}
            for name, tree in zip(("old", "new"), trees, strict=True):
                out = f"{tmp}/{name}.pkl"
                cmd = [sys.executable, str(Path(__file__).resolve()), args.frames_file, "--frames", str(args.frames),
                       "--child", args.frames_file, out]
                env = dict(os.environ, PYTHONPATH=str(Path(tree).resolve()))
                done = subprocess.run(cmd, env=env, capture_output=True, text=True, check=False)
                if done.returncode != 0:
                    raise SystemExit(f"tree {tree}: child failed: {done.stderr.strip().splitlines()[-1:]}")
                res[name] = pickle.loads(Path(out).read_bytes())
            row = {"load_avg_1m": os.getloadavg()[0], "old_cpu_ms": round(res["old"]["cpu_ms"], 1),
                   "new_cpu_ms": round(res["new"]["cpu_ms"], 1),
                   "ratio": round(res["old"]["cpu_ms"] / res["new"]["cpu_ms"], 2),
                   "identical": _same(res["old"]["rows"], res["new"]["rows"]),
                   "frames": len(res["new"]["rows"]), "boxes": sum(len(x[0]) for x in res["new"]["rows"])}
            print(f"round {r + 1}: {row}", file=sys.stderr)
            rounds.append(row)
    summary = {"frames_file": args.frames_file, "trees": trees, "rounds": rounds,
               "median_ratio": statistics.median(r["ratio"] for r in rounds),
               "identical": all(r["identical"] for r in rounds)}
    print(json.dumps(summary, indent=2) if args.json else f"old/new detector CPU {summary['median_ratio']:.2f}x, "
          f"outputs identical: {summary['identical']}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
