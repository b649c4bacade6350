"""Side-by-side speed and accuracy of the perception loop of two source trees on the same simulated frames.

    python scripts/pipeline_ab.py --rig soccer-16 --players 22 --frames 40 --trees /work/wt/O1-base,. --rounds 3

The frames (and their ground truth) are simulated once into a pickle, then each tree's ``Pipeline`` runs them
in a child process of its own (``PYTHONPATH`` = the tree), the trees alternating for ``--rounds`` rounds so a
load change on a shared machine hits both alike. Each run reports frames/s (after ``--warmup`` untimed frames),
per-stage milliseconds, tracking HOTA (`perception.evaluation.hota`, BEV-distance similarity) and pose MPJPE
(mm, every finite joint of a pose whose track box is within 0.5 m of a ground-truth player). The summary is
the per-round ratio of the second tree's frames/s to the first's and of the first's CPU time per frame (all
processes of the run) to the second's, and the medians of the ratios (CPU time is what a loaded machine
distorts least). With ``--overlap`` each run also reports the CPU time of its two threads (the caller's and
the pose thread's) and each round the old / new ratio of the longer one: how long a frame takes once each
thread has a core of its own.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import pickle
import statistics
import subprocess
import sys
import time
from pathlib import Path


def simulate(args: argparse.Namespace, path: Path) -> None:
    """Simulate the frames and their ground truth into ``path``."""
    from perception.sim import SimConfig, Simulator

    n = args.frames + args.warmup
    sim = Simulator(SimConfig(rig=args.rig, players=args.players, seconds=n / 10.0 + 0.05, seed=args.seed,
                              image_scale=args.image_scale, render_images=True, pose2d=True))
    pairs = []
    for frame, gt in sim.frames():
        pairs.append((frame, gt))
        print(f"\rsimulating {len(pairs)}/{n}", end="", file=sys.stderr)
        if len(pairs) >= n:
            break
    print(file=sys.stderr)
    with path.open("wb") as f:
        pickle.dump({"rig": sim.rig, "court": sim.court, "pairs": pairs}, f)


def _mpjpe_errors(out, gt) -> list[float]:
    import numpy as np

    if out.poses is None:
        return []
    errs = []
    boxes = {t.track_id: t.box for t in out.tracks.tracks}
    for tid, pose in out.poses.poses.items():
        if tid not in boxes or len(gt.boxes) == 0:
            continue
        d = np.hypot(gt.boxes[:, 0] - boxes[tid][0], gt.boxes[:, 1] - boxes[tid][1])
        k = int(np.argmin(d))
        if d[k] > 0.5:
            continue
        e = np.linalg.norm(np.asarray(pose.joints) - gt.joints[k], axis=-1)
        errs.extend(float(x) for x in e[np.isfinite(e)])
    return errs


def run_tree(args: argparse.Namespace, path: Path) -> dict:
    """Run the current tree's pipeline on the pickled frames (this process's ``PYTHONPATH``)."""
    import numpy as np

    from perception.evaluation.hota import evaluate
    from perception.evaluation.tracking import outputs_from_tracks, tracking_sequence
    from perception.pipeline import Pipeline, PipelineOptions

    _set_threads(args.threads)
    data = pickle.loads(path.read_bytes())
    pairs = data["pairs"]
    opts = {"pose": None if args.pose == "none" else args.pose, "appearance": not args.no_appearance}
    if "pose_process" in {f.name for f in dataclasses.fields(PipelineOptions)}:  # the two-process loop
        opts["pose_process"] = not args.in_process
    if args.overlap and "overlap" in {f.name for f in dataclasses.fields(PipelineOptions)}:  # the pose thread
        opts["overlap"] = True
    if args.switch_ms is not None and "overlap_switch_ms" in {f.name for f in dataclasses.fields(PipelineOptions)}:
        opts["overlap_switch_ms"] = args.switch_ms
    pipe = Pipeline(data["rig"], data["court"], options=PipelineOptions(**opts))
    outs = []
    t0 = c0 = child0 = child = 0.0
    sides0: dict = {}
    for out in pipe.run(f for f, _g in pairs):  # timed from the last warm-up frame's output to the last one
        outs.append(out)
        worker = getattr(pipe, "pose_worker", None)
        child = worker.child_cpu_s if worker is not None else 0.0  # the pose process's CPU so far
        if len(outs) == args.warmup:
            pipe.timers = type(pipe.timers)()
            t0, c0, child0 = time.perf_counter(), time.process_time(), child
            sides0 = _side_cpu()
        sides1 = _side_cpu()  # while the pose thread is alive (it ends with the run)
    wall = time.perf_counter() - t0
    cpu = time.process_time() - c0 + child - child0
    sides = {k: v - sides0[k] for k, v in sides1.items() if k in sides0}
    close = getattr(pipe, "close", None)
    if close:
        close()
    if len(outs) != len(pairs):
        raise SystemExit(f"{len(pairs) - len(outs)} frames skipped: {pipe.errors}")
    gts = [g for _f, g in pairs]
    hota = evaluate([tracking_sequence("ab", gts, outputs_from_tracks([o.tracks for o in outs]))]).combined
    errs = [e for o, g in zip(outs, gts, strict=True) for e in _mpjpe_errors(o, g)]
    timed = len(pairs) - args.warmup
    return {"frames_per_s": timed / wall, "cpu_ms_per_frame": 1000 * cpu / timed, "stages_ms": {k: round(v["mean_ms"], 1) for k, v in pipe.timers.summary().items()},
            "hota": float(hota["HOTA"]), "mpjpe_mm": 1000 * float(np.mean(errs)) if errs else None,
            "joints": len(errs),
            # CPU ms a frame of the calling thread and of the overlapped loop's pose thread (when there is one):
            # with two free cores a frame takes about as long as the larger
            "side_cpu_ms": {k: round(1000 * v / timed, 1) for k, v in sides.items()}}


def _set_threads(n: int) -> None:
    """The tree's own thread setting, as its command line makes it (torch, numba, and BLAS where it does)."""
    import torch

    try:
        from perception.device import set_threads
    except ImportError:  # an older tree
        torch.set_num_threads(n)
        try:  # the compiled kernels' threads (numba); its OpenMP launches set the thread's count torch reads
            import numba

            numba.set_num_threads(min(n, numba.config.NUMBA_NUM_THREADS))
        except ImportError:
            pass
        return
    set_threads(n)


def _side_cpu() -> dict[str, float]:
    """CPU seconds so far of this (the calling) thread and of the overlapped loop's pose thread."""
    import threading

    out = {"caller": time.thread_time()}
    for t in threading.enumerate():
        if t.name.startswith("courtside-pose") and t.ident is not None:
            out["pose_thread"] = time.clock_gettime(time.pthread_getcpuclockid(t.ident))
    return out


def _child(args: argparse.Namespace, tree: str, path: Path) -> dict:
    env = dict(os.environ, PYTHONPATH=str(Path(tree).resolve()))
    # as the command line sets them (perception.cli): BLAS / OpenMP pools of --threads (a 2-thread BLAS pool
    # spinning on a loaded machine made the identity layer's small products cost 100+ ms a frame), numba's pool
    env.setdefault("OMP_NUM_THREADS", str(args.threads))
    env.setdefault("NUMBA_NUM_THREADS", str(args.threads))
    if args.threads > 1:  # idle OpenMP threads sleep
        env.setdefault("OMP_WAIT_POLICY", "PASSIVE")
    cmd = [sys.executable, str(Path(__file__).resolve()), "--child", str(path), "--warmup", str(args.warmup),
           "--pose", args.pose] + (["--no-appearance"] if args.no_appearance else []) + (
               ["--in-process"] if args.in_process else []) + (["--overlap"] if args.overlap else []) + [
               "--threads", str(args.threads)] + ([] if args.switch_ms is None else ["--switch-ms", str(args.switch_ms)])
    res = subprocess.run(cmd, env=env, cwd=str(Path(tree).resolve()), capture_output=True, text=True, check=False)
    if res.returncode != 0:
        raise SystemExit(f"tree {tree}: child failed: {res.stderr.strip().splitlines()[-1:]}")
    return json.loads(res.stdout.strip().splitlines()[-1])


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--rig", default="basketball-4")
    p.add_argument("--players", type=int, default=10)
    p.add_argument("--frames", type=int, default=40, help="timed frames (default 40)")
    p.add_argument("--warmup", type=int, default=5)
    p.add_argument("--seed", type=int, default=11)
    p.add_argument("--image-scale", type=float, default=0.5)
    p.add_argument("--pose", default="fast")
    p.add_argument("--no-appearance", action="store_true")
    p.add_argument("--in-process", action="store_true", help="the new tree's pose stage in-process too")
    p.add_argument("--overlap", action="store_true",
                   help="pose in a worker thread, one frame behind (PipelineOptions.overlap; trees without it run as before)")
    p.add_argument("--switch-ms", type=float, default=None,
                   help="with --overlap: PipelineOptions.overlap_switch_ms of trees that have it (default theirs)")
    p.add_argument("--threads", type=int, default=1, help="torch and numba threads of each run (default 1)")
    p.add_argument("--trees", default="/work/wt/O1-base,.", help="two source trees, old first")
    p.add_argument("--rounds", type=int, default=3)
    p.add_argument("--frames-file", default=None, help="reuse (or write) the simulated frames here")
    p.add_argument("--child", default=None, help=argparse.SUPPRESS)
    p.add_argument("--json", action="store_true")
    args = p.parse_args()
    if args.child:
        print(json.dumps(run_tree(args, Path(args.child))))
        return 0
    path = Path(args.frames_file or f"/tmp/pipeline_ab_{args.rig}_{args.players}_{args.frames}_{args.seed}.pkl")
    if not path.is_file():
        simulate(args, path)
    trees = args.trees.split(",")
    rounds = []
    for r in range(args.rounds):
        row = {"load_avg_1m": os.getloadavg()[0], "threads": args.threads, "overlap": args.overlap}
        for name, tree in zip(("old", "new"), trees, strict=True):
            row[name] = _child(args, tree, path)
            print(f"round {r + 1} {name}: {row[name]['frames_per_s']:.2f} frames/s "
                  f"{row[name]['cpu_ms_per_frame']:.0f} CPU ms/frame {row[name]['stages_ms']} "
                  f"HOTA {row[name]['hota']:.2f} MPJPE {row[name]['mpjpe_mm']} sides {row[name]['side_cpu_ms']}",
                  file=sys.stderr)
        row["ratio"] = row["new"]["frames_per_s"] / row["old"]["frames_per_s"]
        row["cpu_ratio"] = row["old"]["cpu_ms_per_frame"] / row["new"]["cpu_ms_per_frame"]
        longer = [max(row[n]["side_cpu_ms"].values(), default=0.0) for n in ("old", "new")]
        if args.overlap and min(longer) > 0:  # the longer side's CPU: a frame's time with two free cores
            row["longer_side_cpu_ratio"] = longer[0] / longer[1]
        rounds.append(row)
    summary = {"rig": args.rig, "players": args.players, "frames": args.frames, "trees": trees, "rounds": rounds,
               "median_ratio": statistics.median(r["ratio"] for r in rounds),
               "median_cpu_ratio": statistics.median(r["cpu_ratio"] for r in rounds)}
    print(json.dumps(summary, indent=2) if args.json else f"median new/old frames/s ratio {summary['median_ratio']:.2f}, "
          f"old/new CPU per frame {summary['median_cpu_ratio']:.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
