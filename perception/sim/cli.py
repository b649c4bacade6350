"""``courtside simulate``: simulate a game on a rig and write a sequence directory.

    courtside simulate --rig basketball-4 --players 10 --seconds 60 --seed 7 --out DIR
    courtside simulate --rig auto --motion hawkeye:FILE.centroids --seconds 20 --out DIR

Progress goes to stderr, a one-line summary at the end (``--json``: a JSON object on stdout).
"""

from __future__ import annotations

import argparse
import json
import sys
import time

import numpy as np

from perception.progress import progress

__all__ = ["add_arguments", "add_sim_arguments", "run", "sim_config_from_args"]


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The options of ``courtside simulate``."""
    add_sim_arguments(parser)
    parser.add_argument("--out", required=True, help="output sequence directory (must not hold a sequence)")
    parser.add_argument(
        "--image-ext", default=".jpg", choices=[".jpg", ".png"], help="image format (default .jpg)"
    )
    parser.add_argument("--json", action="store_true", help="print a JSON summary on stdout")


def add_sim_arguments(parser: argparse.ArgumentParser, seconds: float = 60.0) -> None:
    """The simulator options shared by ``courtside simulate`` and ``courtside bench simulate``."""
    parser.add_argument(
        "--rig",
        default="basketball-4",
        help="preset (basketball-4, soccer-8, soccer-16), rig file (.yaml/.json), random:SEED[:N] (a seeded "
        "random basketball rig of N nodes, 3-6 by default, simulated) or 'auto' (the preset covering the "
        "motion source's court); default basketball-4",
    )
    parser.add_argument(
        "--players", type=int, default=10, help="players of the procedural source (default 10)"
    )
    parser.add_argument(
        "--seconds", type=float, default=seconds, help=f"duration in seconds (default {seconds:g})"
    )
    parser.add_argument(
        "--seed", type=int, default=0, help="random seed: same seed, same sequence (default 0)"
    )
    parser.add_argument(
        "--motion",
        default="procedural",
        help="motion source: procedural | hawkeye:FILE | skillcorner:FILE | tracab:FILE | "
        "metrica:FILE | csv:FILE (default procedural); add :fit[=speed|froude|clock] to a recorded "
        "football source to fit it onto the rig's court (e.g. hawkeye:FILE:fit with --rig basketball-4)",
    )
    parser.add_argument(
        "--image-scale",
        type=float,
        default=0.5,
        help="render the 2048 x 1536 cameras at this scale (default 0.5)",
    )
    parser.add_argument("--spectators", type=int, default=0, help="people standing outside the court margin")
    parser.add_argument("--rate-hz", type=float, default=10.0, help="frame rate (default 10)")
    parser.add_argument(
        "--lidar-noise", type=float, default=0.02, help="LiDAR range noise sigma, m (default 0.02)"
    )
    parser.add_argument(
        "--pose2d-noise",
        default="shelf",
        help="simulated 2D-pose detector noise model: shelf | topdown | heavy | failures (shelf + occluder pose "
        "taken, limbs missing, crops cut at the edge, people merged) | none (default shelf)",
    )
    parser.add_argument(
        "--body-motion",
        default="gait",
        help="body motion: gait (default) | bvh:DIR (BVH mocap) | cmu:train, cmu:val or cmu:test (the packaged "
        "CMU mocap: training, validation or held-out subjects) | poses[:KIND,...] (the pose generator; poses:athletic the extra athletic "
        "kinds) | mirror[:only] (adds / plays only the left-right mirrors of the clips before it), joined by '+', "
        "mixed with the gait model with an optional @SHARE (default 0.5), e.g. bvh:DIR+poses@0.6, cmu:train+mirror@0.7",
    )
    parser.add_argument("--no-images", action="store_true", help="do not write camera images")
    parser.add_argument("--no-pose2d", action="store_true", help="do not run the simulated 2D-pose detector")


def sim_config_from_args(args: argparse.Namespace):
    """A ``SimConfig`` from parsed arguments."""
    from perception.sim.simulator import SimConfig

    return SimConfig(
        rig=args.rig,
        players=args.players,
        seconds=args.seconds,
        seed=args.seed,
        motion=args.motion,
        image_scale=args.image_scale,
        render_images=not args.no_images,
        pose2d=not args.no_pose2d,
        rate_hz=args.rate_hz,
        lidar_noise_m=args.lidar_noise,
        pose2d_noise=args.pose2d_noise,
        spectators=args.spectators,
        body_motion=getattr(args, "body_motion", "gait"),
    )


def run(args: argparse.Namespace) -> int:
    """Simulate and write the sequence; returns the exit status."""
    from perception.io.sequence import SequenceWriter
    from perception.sim.simulator import Simulator

    cfg = sim_config_from_args(args)
    t0 = time.perf_counter()
    sim = Simulator(cfg)
    meta = {
        "source": "courtside simulator (simulated sensors)",
        "seed": cfg.seed,
        "motion": cfg.motion,
        "players": cfg.players,
        "rig": sim.rig.name,
        "court": sim.court.name,
        "image_scale": cfg.image_scale,
        "rate_hz": cfg.rate_hz,
        "lidar_noise_m": cfg.lidar_noise_m,
        "pose2d": cfg.pose2d,
        "pose2d_detector": f"SimulatedPose2DDetector({cfg.pose2d_noise})" if cfg.pose2d else None,
        "spectators": cfg.spectators,
    }
    n = sim.n_frames
    points, ids = [], set()
    t1 = time.perf_counter()
    with SequenceWriter(args.out, sim.rig, meta=meta, image_ext=args.image_ext) as writer:
        for frame, gt in progress(sim.frames(), total=n, desc="simulate", unit="frame"):
            writer.write(frame, gt)
            points.append(np.mean([len(c) for c in frame.clouds.values()]))
            ids.update(int(p) for p in gt.player_ids)
    wall = time.perf_counter() - t1
    result = {
        "out": str(args.out),
        "frames": n,
        "duration_s": n / cfg.rate_hz,
        "rig": sim.rig.name,
        "court": sim.court.name,
        "motion": cfg.motion,
        "players": len(ids),
        "nodes": len(sim.rig.nodes),
        "cameras": len(sim.rig.cameras),
        "points_per_node_mean": float(np.mean(points)) if points else 0.0,
        "seed": cfg.seed,
        "init_s": round(t1 - t0, 3),
        "wall_s": round(wall, 3),
        "frames_per_s": round(n / max(wall, 1e-9), 3),
    }
    if args.json:
        print(json.dumps(result))
    print(
        f"simulated {n} frames ({result['duration_s']:.1f} s, {len(ids)} players, {sim.rig.name}) in "
        f"{wall:.1f} s ({result['frames_per_s']:.2f} frames/s) -> {args.out}",
        file=sys.stderr,
    )
    return 0
