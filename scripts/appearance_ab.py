"""Appearance features of two source trees side by side on frames pickled by pipeline_ab.py: equality and CPU ms.

    python scripts/appearance_ab.py /tmp/pipeline_ab_soccer-16_22_30_11.pkl --trees /work/wt/O3-base,. --json

The detections are the pipeline's own (this tree's detector, so both trees crop the same per-view boxes); for
each frame ``perception.tracking.appearance.detection_features`` of the old and of the new tree (each tree's
module loaded from its file, the rest of the package this tree's) run with the histogram encoder, in
alternating order, timed by CPU clock (``time.process_time``) after one untimed warm-up frame (numba's first
call compiles). Reports CPU ms per frame of each, their ratio, crops per frame and the largest absolute
difference of the features (0 and ``bit_identical`` when they are equal bit for bit).
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import os
import pickle
import sys
import time
from pathlib import Path

import numpy as np


def _module(tree: str, name: str):
    spec = importlib.util.spec_from_file_location(name, Path(tree) / "perception/tracking/appearance.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def compare(path: Path, trees: list[str], frames: int, rounds: int) -> dict:
    """Old and new trees' features and CPU ms per frame on the first ``frames`` frames of ``path``."""
    from perception.pipeline import Pipeline, PipelineOptions

    data = pickle.loads(path.read_bytes())
    pairs = data["pairs"][: frames or None]
    pipe = Pipeline(data["rig"], data["court"], options=PipelineOptions(pose=None))
    dets = [pipe.detector.step(f) for f, _ in pairs]
    runs = [(mod, mod.HistogramEncoder()) for mod in (_module(t, f"appearance_{i}") for i, t in enumerate(trees))]
    for mod, enc in runs:
        mod.detection_features(dets[0], pairs[0][0], enc)
    cpu, diff, exact, crops = [0.0, 0.0], 0.0, True, 0
    for rnd in range(rounds):
        for (frame, _), det in zip(pairs, dets, strict=True):
            out = [None, None]
            for k in ((0, 1) if rnd % 2 == 0 else (1, 0)):
                c0 = time.process_time()
                out[k] = runs[k][0].detection_features(det, frame, runs[k][1])
                cpu[k] += time.process_time() - c0
            (fo, vo), (fn, vn) = out
            if not np.array_equal(vo, vn):
                raise SystemExit(f"{path}: frame {frame.frame_id}: the trees' valid views differ")
            diff, exact = max(diff, float(np.abs(fo - fn).max(initial=0.0))), exact and bool(np.array_equal(fo, fn))
            crops += int(vo.sum())
    n = rounds * len(pairs)
    return {"frames_file": str(path), "frames": len(pairs), "rounds": rounds, "trees": trees,
            "crops_per_frame": crops / n, "old_cpu_ms": round(1000 * cpu[0] / n, 2),
            "new_cpu_ms": round(1000 * cpu[1] / n, 2), "ratio": round(cpu[0] / max(cpu[1], 1e-12), 2),
            "max_abs_diff": diff, "bit_identical": exact, "load_avg_1m": os.getloadavg()[0]}


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("frames_files", nargs="+", help="pickles written by scripts/pipeline_ab.py")
    p.add_argument("--trees", default="/work/wt/O1-base,.", help="two source trees, old first")
    p.add_argument("--frames", type=int, default=20, help="use the first N frames (0: all)")
    p.add_argument("--rounds", type=int, default=2, help="passes over the frames, the order alternating")
    p.add_argument("--json", action="store_true")
    args = p.parse_args()
    trees = args.trees.split(",")
    if len(trees) != 2 or not all((Path(t) / "perception/tracking/appearance.py").is_file() for t in trees):
        p.error(f"--trees: two source trees with perception/tracking/appearance.py, got {args.trees!r}")
    rows = []
    for f in args.frames_files:
        if not Path(f).is_file():
            p.error(f"frames file {f}: not found (write it with scripts/pipeline_ab.py)")
        print(f"{f} ...", file=sys.stderr, flush=True)
        rows.append(compare(Path(f), trees, args.frames, args.rounds))
        if not args.json:
            r = rows[-1]
            print(f"{f}: {r['crops_per_frame']:.0f} crops/frame, old {r['old_cpu_ms']} -> new {r['new_cpu_ms']} CPU "
                  f"ms/frame ({r['ratio']}x), max |diff| {r['max_abs_diff']:.3g}, bit identical {r['bit_identical']}")
    if args.json:
        print(json.dumps(rows, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
