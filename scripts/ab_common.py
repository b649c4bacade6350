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


def frame_parser(doc: str, trees: str, rounds: int, warmup_help: str | None = None) -> argparse.ArgumentParser:
    """The arguments every side-by-side script takes: which frames (``pipeline_ab.py``'s pickle), the two
    trees, the rounds, the hidden child modes and ``--json``; a script adds its own after this."""
    p = argparse.ArgumentParser(description=doc.split("\n\n")[0])
    p.add_argument("--rig", default="basketball-4")
    p.add_argument("--players", type=int, default=10)
    p.add_argument("--frames", type=int, default=40, help="frames after the warm-up (pipeline_ab's pickle)")
    p.add_argument("--warmup", type=int, default=5, help=warmup_help)
    p.add_argument("--seed", type=int, default=11)
    p.add_argument("--image-scale", type=float, default=0.5)
    p.add_argument("--frames-file", default=None, help="pipeline_ab.py's frames pickle (default: its name for these)")
    p.add_argument("--trees", default=trees, help="two source trees, old first (the old one is recorded)")
    p.add_argument("--rounds", type=int, default=rounds)
    p.add_argument("--record", default=None, help=argparse.SUPPRESS)
    p.add_argument("--replay", default=None, help=argparse.SUPPRESS)
    p.add_argument("--json", action="store_true")
    return p


def missing_trees(trees: list[str]) -> list[str]:
    """The named trees that are not source trees (no ``perception`` package)."""
    return [t for t in trees if not (Path(t) / "perception").is_dir()]
