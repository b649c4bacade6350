"""`courtside bench detection`: detector milliseconds per frame on simulator frames.

Frames come from the simulator (``basketball-4``: 4 nodes x 30,000 points per 0.1 s frame, 10 players);
they are made first, then each detector runs over all of them ``--repeat`` times and the per-frame times
are reported (mean, median, p95). The first pass over the frames is a warm-up and is not timed.
"""

from __future__ import annotations

import argparse
import json
import sys
import time

import numpy as np

__all__ = ["add_arguments", "run", "time_detector"]


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """`courtside bench detection` arguments."""
    parser.add_argument("--detector", choices=("geometric", "bev", "all"), default="all")
    parser.add_argument("--checkpoint", default=None, help="BEV network weights (default: the shipped ones)")
    parser.add_argument("--frames", type=int, default=20, help="simulator frames to time on (default 20)")
    parser.add_argument("--repeat", type=int, default=3, help="timed passes over the frames (default 3)")
    parser.add_argument("--seed", type=int, default=5)
    parser.add_argument("--players", type=int, default=10)
    parser.add_argument("--rig", default="basketball-4")
    parser.add_argument("--threads", type=int, default=1, help="torch threads for the BEV network (default 1)")
    parser.add_argument("--device", default="cpu", help="torch device for the BEV network (cpu, cuda)")
    parser.add_argument("--json", action="store_true", help="print the result as JSON")


def time_detector(detector, frames: list, repeat: int) -> dict:
    """Per-frame wall time of ``detector.step`` over ``frames`` (after one warm-up pass).

    Returns:
        wall-clock {"mean_ms", "median_ms", "p95_ms"}, process CPU time "cpu_median_ms" (less sensitive to
        other jobs on a shared machine; above the wall time when torch uses several threads), "frames",
        "timed_steps", "boxes_per_frame".
    """
    boxes = [len(detector.step(f)) for f in frames]  # warm-up
    times, cpu = [], []
    for _ in range(max(1, repeat)):
        for f in frames:
            t0, c0 = time.perf_counter(), time.process_time()
            detector.step(f)
            times.append((time.perf_counter() - t0) * 1000.0)
            cpu.append((time.process_time() - c0) * 1000.0)
    t, c = np.asarray(times), np.asarray(cpu)
    return {"mean_ms": float(t.mean()), "median_ms": float(np.median(t)), "p95_ms": float(np.percentile(t, 95)),
            "cpu_median_ms": float(np.median(c)), "frames": len(frames), "timed_steps": int(t.size),
            "boxes_per_frame": float(np.mean(boxes))}


def run(args: argparse.Namespace) -> int:
    """Make the frames, time the detectors, print the result."""
    import torch

    from perception.detection import make_detector
    from perception.sim import SimConfig, Simulator

    torch.set_num_threads(max(1, args.threads))
    names = ["geometric", "bev"] if args.detector == "all" else [args.detector]
    need_images = "bev" in names
    sim = Simulator(SimConfig(rig=args.rig, players=args.players, seconds=args.frames / 10.0 + 1e-6,
                              seed=args.seed, render_images=need_images, pose2d=not need_images, image_scale=0.1))
    frames = []
    for k, (frame, _gt) in enumerate(sim.frames()):
        frame.pose2d, frame.pose2d_ids = {}, {}
        frames.append(frame)
        if (k + 1) % 5 == 0 or k + 1 == args.frames:
            print(f"bench detection: simulated {k + 1}/{args.frames} frames", file=sys.stderr, flush=True)
        if len(frames) >= args.frames:
            break
    points = float(np.mean([sum(len(c) for c in f.clouds.values()) for f in frames]))
    result = {"rig": args.rig, "nodes": len(sim.rig.nodes), "points_per_frame": points,
              "players": args.players, "threads": args.threads, "device": args.device, "detectors": {}}
    for name in names:
        kw = {"checkpoint": args.checkpoint} if name == "bev" else {}
        det = make_detector(name, sim.rig, sim.court, **kw)
        if name == "bev" and hasattr(det, "to"):
            det.to(args.device)
        result["detectors"][name] = time_detector(det, frames, args.repeat)
        r = result["detectors"][name]
        print(f"bench detection: {name}: {r['mean_ms']:.1f} ms/frame mean, {r['median_ms']:.1f} median, "
              f"{r['p95_ms']:.1f} p95, {r['cpu_median_ms']:.1f} ms CPU (median)", file=sys.stderr)
    if args.json:
        print(json.dumps(result, indent=1))
    summary = ", ".join(f"{n} {r['median_ms']:.1f} ms" for n, r in result["detectors"].items())
    print(f"bench detection: {len(frames)} frames x {args.repeat}, {points:.0f} points/frame: {summary} "
          "(median per frame)", file=sys.stderr)
    return 0
