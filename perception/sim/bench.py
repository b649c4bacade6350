"""``courtside bench simulate``: simulator frames per second (and where the time goes).

    courtside bench simulate --json            # basketball-4, 10 players, image scale 0.5, 3 s (30 frames)

Measures in memory (no disk writes): wall-clock frames/s, CPU-time frames/s (the process's own CPU
time, which a busy shared machine does not inflate), milliseconds per frame per stage (motion + bodies,
LiDAR, render, simulated 2D pose), LiDAR points per Mid-40 unit and per player, and the machine's load.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import time

import numpy as np

from perception.progress import progress
from perception.sim.cli import add_sim_arguments, sim_config_from_args

__all__ = ["add_arguments", "run", "bench_simulate"]


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The options of ``courtside bench simulate``."""
    add_sim_arguments(parser, seconds=3.0)
    parser.add_argument("--json", action="store_true", help="print the result as JSON on stdout")


def _point_stats(unit_counts: list, per_player: list) -> dict:
    """Mean points per LiDAR unit, median and 10th / 90th percentiles of points per player."""
    return {
        "points_per_unit_mean": round(float(np.mean(unit_counts)), 1) if unit_counts else 0.0,
        "points_per_player_median": float(np.median(per_player)) if per_player else 0.0,
        "points_per_player_p10_p90": [float(np.percentile(per_player, 10)), float(np.percentile(per_player, 90))]
        if per_player else [0.0, 0.0],
    }


def _pose2d_stats(preds: list, uvs: list, heights: list) -> dict | None:
    """The simulated 2D detector's error statistics (None without 2D poses)."""
    from perception.sim.pose2d import pose2d_error_stats

    if not preds:
        return None
    stats = pose2d_error_stats(np.array(preds), np.array(uvs), np.array(heights))
    return {k: (round(v, 4) if isinstance(v, float) else v) for k, v in stats.items() if k != "joint_median"}


def bench_simulate(cfg, show_progress: bool = True) -> dict:
    """Run the simulator over ``cfg`` and time it; returns the benchmark result (JSON-serialisable)."""
    from perception.sim.pose2d import person_heights_px
    from perception.sim.simulator import Simulator

    load0 = os.getloadavg() if hasattr(os, "getloadavg") else (float("nan"),) * 3
    t0 = time.perf_counter()
    sim = Simulator(cfg)
    init_s = time.perf_counter() - t0
    n = sim.n_frames
    unit_counts, per_player, people = [], [], set()
    preds, uvs, heights = [], [], []
    c0, w0 = time.process_time(), time.perf_counter()
    bar = progress(total=n, desc="bench simulate", unit="frame", quiet=not show_progress)
    for frame, gt in sim.frames():
        for cam in sim.rig.cameras if cfg.pose2d else ():
            t_pose = time.process_time()
            row = {int(p): i for i, p in enumerate(gt.player_ids)}
            for pose, pid in zip(frame.pose2d[cam.camera_id], frame.pose2d_ids[cam.camera_id], strict=True):
                if pid >= 0:
                    preds.append(pose)
                    uvs.append(cam.project(gt.joints[row[int(pid)]]))
                    heights.append(person_heights_px(cam, gt.joints[row[int(pid)]][None])[0][0])
            c0 += time.process_time() - t_pose  # bookkeeping, not simulation
        for counts in sim._scanner.unit_counts.values():
            unit_counts.extend(counts)
        labels = np.concatenate(list(gt.point_labels.values()))
        per_player.extend(int((labels == p).sum()) for p in gt.player_ids)
        people.update(int(p) for p in gt.player_ids)
        bar.update(1)
    bar.close()
    wall, cpu = time.perf_counter() - w0, time.process_time() - c0
    stage_ms = {k: round(1000 * v / n, 1) for k, v in sim.timings.items()}
    stage_ms["other"] = round(1000 * wall / n - sum(stage_ms.values()), 1)
    return {
        "bench": "simulate",
        "rig": sim.rig.name,
        "motion": cfg.motion,
        "players": len(people),
        "image_scale": cfg.image_scale,
        "render_images": cfg.render_images,
        "pose2d": cfg.pose2d,
        "frames": n,
        "init_s": round(init_s, 2),
        "wall_fps": round(n / wall, 2),
        "cpu_fps": round(n / cpu, 2),
        "ms_per_frame": round(1000 * wall / n, 1),
        "stage_ms": stage_ms,
        **_point_stats(unit_counts, per_player),
        "pose2d_stats": _pose2d_stats(preds, uvs, heights),
        "machine": {
            "cpus": os.cpu_count(),
            "processor": platform.processor() or platform.machine(),
            "python": platform.python_version(),
            "loadavg_before": [round(x, 2) for x in load0],
        },
    }


def run(args: argparse.Namespace) -> int:
    """Run the benchmark, print the one-line summary (and JSON with ``--json``)."""
    res = bench_simulate(sim_config_from_args(args))
    if args.json:
        print(json.dumps(res))
    print(
        f"bench simulate: {res['rig']}, {res['players']} players, image scale {res['image_scale']}: "
        f"{res['wall_fps']} frames/s wall, {res['cpu_fps']} frames/s CPU time ({res['frames']} frames)",
        file=sys.stderr,
    )
    return 0
