"""Pose MPJPE and pose-stage ms of the one-thread perception loop at several ``pose.max_views``.

    python scripts/pose_views.py --rig soccer-16 --players 22 --frames 20 --views 6,5,4

Runs on ``scripts/pipeline_ab.py``'s simulated frames (the same pickle; simulated when missing) and scores
MPJPE as it does (every finite joint of a pose whose track box is within 0.5 m of a ground-truth player).
"""

from __future__ import annotations

import argparse
import json
import pickle
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))


def run(frames_file: Path, views: int) -> dict:
    """One run of the loop at ``pose.max_views = views``: MPJPE (mm), joints scored, pose and total ms."""
    import numpy as np
    from pipeline_ab import _mpjpe_errors

    from perception.config import CourtsideConfig
    from perception.pipeline import Pipeline, PipelineOptions

    data = pickle.loads(frames_file.read_bytes())
    cfg = CourtsideConfig()
    cfg.pose.max_views = views
    pipe = Pipeline(data["rig"], data["court"], config=cfg, options=PipelineOptions(pose="fast"))
    outs = list(pipe.run(f for f, _g in data["pairs"]))
    errs = [e for o, (_f, g) in zip(outs, data["pairs"], strict=True) for e in _mpjpe_errors(o, g)]
    s = pipe.timers.summary()
    return {"max_views": views, "mpjpe_mm": 1000 * float(np.mean(errs)) if errs else None, "joints": len(errs),
            "pose_ms": round(s["pose"]["mean_ms"], 1), "total_ms": round(s["total"]["mean_ms"], 1)}


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--rig", default="soccer-16")
    p.add_argument("--players", type=int, default=22)
    p.add_argument("--frames", type=int, default=20, help="frames after the warm-up (pipeline_ab's pickle)")
    p.add_argument("--warmup", type=int, default=5)
    p.add_argument("--seed", type=int, default=11)
    p.add_argument("--image-scale", type=float, default=0.5)
    p.add_argument("--views", default="6,5,4", help="comma-separated pose.max_views values (0: every view)")
    p.add_argument("--json", action="store_true")
    args = p.parse_args()
    try:
        views = [int(v) for v in args.views.split(",")]
        if any(v < 0 for v in views):
            raise ValueError
    except ValueError:
        print(f"pose_views: --views must be whole numbers >= 0, got '{args.views}'", file=sys.stderr)
        return 2
    import numba
    import torch

    torch.set_num_threads(1)
    numba.set_num_threads(1)
    from pipeline_ab import simulate

    path = Path(f"/tmp/pipeline_ab_{args.rig}_{args.players}_{args.frames}_{args.seed}.pkl")
    if not path.is_file():
        simulate(args, path)
    rows = []
    for v in views:
        rows.append(run(path, v))
        print(json.dumps(rows[-1]) if args.json else f"max_views {v}: MPJPE {rows[-1]['mpjpe_mm']:.2f} mm, "
              f"pose {rows[-1]['pose_ms']} ms", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
