"""What the side-by-side scripts (consistency_ab, pose_stage_ab, backproject_ab) share: running this script in
another source tree, and ``pipeline_ab.py``'s pickle of the frames they replay."""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
from pathlib import Path


def run_in_tree(script: str, tree: str, *args: str) -> str:
    """``script`` run with ``args`` inside ``tree`` (its code first on the path, one thread): its last line
    of output; a failed child stops the comparison with the child's last error line."""
    root = str(Path(tree).resolve())
    env = dict(os.environ, PYTHONPATH=root, OMP_NUM_THREADS="1", NUMBA_NUM_THREADS="1")
    res = subprocess.run([sys.executable, str(Path(script).resolve()), *args], env=env, cwd=root,
                         capture_output=True, text=True, check=False)
    if res.returncode != 0:
        raise SystemExit(f"tree {tree}: child failed: {res.stderr.strip().splitlines()[-1:]}")
    return res.stdout.strip().splitlines()[-1] if res.stdout.strip() else ""


def frames_file(args: argparse.Namespace) -> Path:
    """``pipeline_ab.py``'s pickle of these frames (simulated with it when missing)."""
    path = Path(args.frames_file or f"/tmp/pipeline_ab_{args.rig}_{args.players}_{args.frames}_{args.seed}.pkl")
    if not path.is_file():
        sys.path.insert(0, str(Path(__file__).resolve().parent))
        from pipeline_ab import simulate

        simulate(argparse.Namespace(rig=args.rig, players=args.players, frames=args.frames, warmup=args.warmup,
                                    seed=args.seed, image_scale=args.image_scale), path)
    return path
