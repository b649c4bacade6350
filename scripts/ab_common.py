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


def replay_parser(doc: str, trees: str) -> argparse.ArgumentParser:
    """``frame_parser`` with the record-and-replay scripts' ``--passes`` (3 rounds by default)."""
    p = frame_parser(doc, trees, 3, warmup_help="untimed frames at the start of each pass")
    p.add_argument("--passes", type=int, default=2, help="replays of the frames per run; the least CPU counts")
    return p


def replay_ab(script: str, doc: str, default_trees: str, record, replay, *, name: str, what: str, digest: str,
              same: str) -> int:
    """The record-and-replay side by side (a script's ``main``): ``--record FRAMES,OUT`` runs ``record``,
    ``--replay STEPS`` prints ``replay``'s JSON; otherwise the first tree records ``what`` once on the shared
    frames, then each tree replays it in a child of its own (the trees alternating, each round starting with the
    other); prints the rounds, the median CPU ratio old / new and whether every round's ``digest`` matched (as
    ``same``)."""
    import json

    args = replay_parser(doc, default_trees).parse_args()
    if args.record:
        record(Path(args.record.split(",")[0]), Path(args.record.split(",")[1]))
        return 0
    if args.replay:
        print(json.dumps(replay(Path(args.replay), args.passes, args.warmup)))
        return 0
    trees = args.trees.split(",")
    bad = missing_trees(trees)
    if len(trees) != 2 or bad or args.rounds < 1 or args.passes < 1 or args.warmup < 0:
        print(f"{name}: --trees must name two source trees (not found: {', '.join(bad) or '-'}); "
              "--rounds and --passes at least 1, --warmup at least 0", file=sys.stderr)
        return 2
    frames = frames_file(args)
    steps = Path(f"/tmp/{name}_{frames.stem}.steps.pkl")
    print(f"recording {what} of {trees[0]} on {frames}", file=sys.stderr)
    run_in_tree(script, trees[0], "--record", f"{frames},{steps}")
    rounds = []
    for r in range(args.rounds):
        row = {"load_avg_1m": os.getloadavg()[0]}
        order = (("old", trees[0]), ("new", trees[1]))
        for side, tree in order if r % 2 == 0 else order[::-1]:
            row[side] = json.loads(run_in_tree(script, tree, "--replay", str(steps), "--passes", str(args.passes),
                                               "--warmup", str(args.warmup)))
            print(f"round {r + 1} {side}: {row[side]}", file=sys.stderr)
        row["cpu_ratio"] = row["old"]["cpu_ms_per_frame"] / max(row["new"]["cpu_ms_per_frame"], 1e-9)
        row[same] = row["old"][digest] == row["new"][digest]
        rounds.append(row)
    ratios = sorted(r["cpu_ratio"] for r in rounds)
    summary = {"rig": args.rig, "players": args.players, "frames": args.frames, "trees": trees, "rounds": rounds,
               "median_cpu_ratio": ratios[len(ratios) // 2], same: all(r[same] for r in rounds)}
    stage = name.removesuffix("_ab").replace("_", " ")
    print(json.dumps(summary, indent=2) if args.json else
          f"{stage} old/new CPU a frame: median {summary['median_cpu_ratio']:.3f}, {same.replace('_', ' ')}: {summary[same]}")
    return 0
