"""CPU time of the heatmap back-projection with the whole voxel cube vs only its inner columns (``pose.cube_columns``).

    PYTHONPATH=. python scripts/cube_columns_cost.py /work/data/ospeed/soccer16.pkl --columns 0,20 --json

Runs this tree's one-thread pipeline over ``scripts/pipeline_ab.py``'s frames pickle, recording the arguments of
every ``backproject_heatmaps`` call of the pose network; then replays the last ``--calls`` of them in this
process with each ``--columns`` value in turn (alternating, ``--reps`` times each), into a preallocated volume as
the loop's heat buffer: the least thread CPU per call, in ms, per value, and the largest difference from the
whole cube's volumes inside the kept columns (0 expected up to the kernel's ~1e-6 float order).
"""

from __future__ import annotations

import argparse
import json
import pickle
import sys
import time
from pathlib import Path


def _record(frames_file: Path, calls: int) -> list[tuple]:
    """The arguments of the last ``calls`` back-projection calls of a one-thread pipeline run."""
    from perception.device import set_threads
    from perception.pipeline import Pipeline, PipelineOptions
    from perception.pose import model as pose_model

    set_threads(1)
    data = pickle.loads(frames_file.read_bytes())
    seen, real = [], pose_model.backproject_heatmaps

    def recorded(pose2d, centres, cams, cube_m, R, sigma_m, crop_px, max_views=None, **kw):
        seen.append((pose2d.copy(), centres.copy(), cams, cube_m, R, sigma_m, crop_px, max_views))
        return real(pose2d, centres, cams, cube_m, R, sigma_m, crop_px, max_views, **kw)

    pose_model.backproject_heatmaps = recorded
    try:
        pipe = Pipeline(data["rig"], data["court"], options=PipelineOptions(pose="fast"))
        for _ in pipe.run(frame for frame, _gt in data["pairs"]):
            pass
    finally:
        pose_model.backproject_heatmaps = real
    return seen[-calls:]


def _cost(args: tuple, columns: int, reps: int) -> tuple[float, object]:
    """Least thread CPU ms of ``reps`` calls with ``columns``, and the last volume."""
    import torch

    from perception.pose.backprojection import backproject_heatmaps

    pose2d, centres, cams, cube_m, R, sigma_m, crop_px, max_views = args
    out = torch.empty((len(centres), 15, R, R, R))
    best = float("inf")
    for _ in range(reps):
        t = time.thread_time()
        backproject_heatmaps(
            pose2d, centres, cams, cube_m, R, sigma_m, crop_px, max_views, out=out, columns=columns
        )
        best = min(best, time.thread_time() - t)
    return best * 1e3, out.clone()


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("frames_file", type=Path, help="a pickle written by scripts/pipeline_ab.py")
    p.add_argument(
        "--columns", default="0,20", help="comma-separated pose.cube_columns values (0: whole cube)"
    )
    p.add_argument("--calls", type=int, default=6, help="replay the last N calls (default 6)")
    p.add_argument(
        "--reps", type=int, default=12, help="calls of each value per recorded call; the least counts"
    )
    p.add_argument("--json", action="store_true")
    a = p.parse_args()
    try:
        values = [int(v) for v in a.columns.split(",")]
    except ValueError:
        print(f"cube_columns_cost: --columns must be whole numbers, got {a.columns!r}", file=sys.stderr)
        return 2
    if not a.frames_file.is_file():
        print(
            f"cube_columns_cost: {a.frames_file}: no such frames pickle (scripts/pipeline_ab.py writes one)",
            file=sys.stderr,
        )
        return 2
    from perception.pose.backprojection import inner_columns

    calls = _record(a.frames_file, a.calls)
    ms = {v: [] for v in values}
    diff = {v: 0.0 for v in values}
    for i, args in enumerate(calls):
        vols, least = {}, dict.fromkeys(values, float("inf"))
        for v in values + values[::-1]:  # each value twice, in both orders
            t, vols[v] = _cost(args, v, a.reps // 2 or 1)
            least[v] = min(least[v], t)
        for v in values:
            ms[v].append(least[v])
        R = args[4]
        for v in values:
            C = inner_columns(R, v)
            lo, hi = (R - C) // 2, (R - C) // 2 + C
            d = (vols[v][:, :, lo:hi, lo:hi] - vols[values[0]][:, :, lo:hi, lo:hi]).abs().max()
            diff[v] = max(diff[v], float(d))
        print(
            f"call {i + 1}/{len(calls)}: " + ", ".join(f"{v}: {ms[v][i]:.2f} ms" for v in values),
            file=sys.stderr,
        )
    out = {
        "frames_file": str(a.frames_file),
        "calls": len(calls),
        "players": [len(c[1]) for c in calls],
        "ms_per_call": {str(v): [round(x, 3) for x in ms[v]] for v in values},
        "sum_ms": {str(v): round(sum(ms[v]), 3) for v in values},
        "max_abs_diff_inside": {str(v): diff[v] for v in values},
    }
    print(json.dumps(out) if a.json else json.dumps(out, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
