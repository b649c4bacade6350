"""``courtside bench pose``: milliseconds per player of each pose estimator on a simulated frame.

A simulated ``basketball-4`` frame with 10 players (seed 99, never trained on) gives the inputs; every
estimator runs the whole per-player work of the pose stage (occupancy + heatmap back-projection +
network + soft-argmax, batched over the frame's players; or triangulation) ``--repeats`` times after a
warm-up, and the median frame time divided by the player count is reported. Weights do not change the
speed: a missing checkpoint is replaced by random weights of the same shape (said in the row).

A last row times the bone-length fit (``pose.bone_fit``, `perception.pose.bonefit`) of the frame's fast-model
poses against profiles that already hold a full history (300 poses per player), per frame and per player.

``--paper`` adds the paper-size network (R = 64, 7^3 front conv at full resolution, V2V widths 32/64/128
per encoder and a full V2V fusion net; forward of one player only, it takes seconds on this CPU).
"""

from __future__ import annotations

import argparse
import json
import sys
import time

import numpy as np

from perception.device import add_device_arguments, apply

__all__ = ["add_arguments", "run", "paper_net_config"]


def paper_net_config(resolution: int = 64):
    """The paper-size PointVoxel shape (≈ 10 M parameters)."""
    from perception.pose.config import NetConfig

    return NetConfig(variant="full", mode="both", resolution=resolution, channels=(16, 32, 64, 128), front_kernel=7,
                     stem_stride=1, fusion_channels=0)


def _plausibility_row(model, cfg, s, pts, repeats: int) -> dict:
    """Milliseconds per player of the pose-state work of a frame: routing by evidence and the plausibility
    flag (`perception.pose.states`, `perception.pose.plausibility`), on the fast model's poses."""
    from perception.pose.estimator import PoseEstimator
    from perception.types import PoseState

    est = PoseEstimator(cfg, s.rig, model)
    joints, conf = est.estimate(pts, s.centres, s.pose2d, s.boxes)
    ids = list(range(len(s)))
    times = []
    for _ in range(repeats):
        c, states = conf.copy(), np.full(len(s), int(PoseState.ESTIMATED))
        t = time.perf_counter()
        est.flag_implausible(ids, joints, c, states, s.boxes)
        times.append(time.perf_counter() - t)
    ms = 1000 * float(np.median(times)) / len(s)
    print(f"bench pose: plausibility flag: {ms:.3f} ms per player", file=sys.stderr)
    return {"estimator": "plausibility flag (per frame, fast poses)", "ms_per_player": round(ms, 3), "players": len(s),
            "repeats": repeats}


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--repeats", type=int, default=5, help="timed frames per estimator (default 5)")
    add_device_arguments(parser, threads_default=1)  # 1: 2 threads were slower on the shared CPU
    parser.add_argument("--players", type=int, default=10, help="players in the frame (default 10)")
    parser.add_argument("--paper", action="store_true", help="also time the paper-size network (slow)")
    parser.add_argument("--json", action="store_true", help="print the result as JSON on stdout")


def _frame(players: int):
    from perception.pose.config import PoseConfig
    from perception.pose.samples import _stack, frame_samples
    from perception.sim import SimConfig, Simulator

    sim = Simulator(SimConfig(players=players, seconds=0.1, seed=99, image_scale=0.25, render_images=False,
                              pose2d=True))
    rows = []
    for frame, gt in sim.frames():
        rows = frame_samples(frame, gt, PoseConfig(), on_court_only=False)
    return _stack(sim.rig, rows, PoseConfig().max_points, "bench")


def _bone_fit_row(model, cfg, s, pts, repeats: int) -> dict:
    """Time ``fit_frame`` on one frame's poses, profiles in steady state (a full 300-pose history)."""
    from perception.pose.bonefit import fit_frame
    from perception.pose.estimator import PoseEstimator
    from perception.pose.profile import BodyProfileTracker

    est = PoseEstimator(cfg, s.rig, model)
    joints, conf = est.estimate(pts, s.centres, s.pose2d, s.boxes)
    mob = est.mobility(conf)
    ids = list(range(len(s)))
    rng = np.random.default_rng(0)
    profiles = BodyProfileTracker(cfg.profile_min_frames)
    for _ in range(300):
        fit_frame(profiles, ids, joints + rng.normal(0, 0.01, joints.shape), conf, mob, cfg.bone_fit_min_frames, 0)
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        fit_frame(profiles, ids, joints, conf, mob, cfg.bone_fit_min_frames, cfg.bone_fit_iters)
        times.append(time.perf_counter() - t)
    ms = 1000 * float(np.median(times))
    print(f"bench pose: bone fit: {ms:.2f} ms per frame of {len(s)} players", file=sys.stderr)
    return {"estimator": "bone fit (pose.bone_fit, per frame after the network)", "ms_per_player": round(ms / len(s), 3),
            "ms_per_frame": round(ms, 3), "players": len(s), "repeats": repeats}


def _targets(device="cpu") -> list[tuple[str, object]]:
    """Triangulation and each shipped network (a random-weights stand-in where a checkpoint is missing)."""
    from perception.pose.config import NetConfig
    from perception.pose.estimator import shipped_checkpoint
    from perception.pose.model import PoseModel

    targets: list[tuple[str, object]] = [("triangulation", None)]
    for variant in ("fast", "full", "points"):
        path = shipped_checkpoint(variant)
        if path is not None:
            targets.append((variant, PoseModel.load(path, device)))
        else:
            nc = NetConfig(variant="full" if variant == "full" else "fast", resolution=24,
                           channels=(8, 16, 32, 48) if variant == "full" else (8, 8, 16, 24),
                           mode="points" if variant == "points" else "both", heat_skip=variant != "points")
            targets.append((f"{variant} (random weights)", PoseModel(nc).to(device)))
    return targets


def _estimator_row(name: str, est, s, pts: list, repeats: int) -> dict:
    """Median milliseconds per player of one estimator over ``repeats`` runs on the frame (after a warm-up)."""
    from perception.pose.nets import count_parameters

    est.estimate(pts, s.centres, s.pose2d, s.boxes)  # warm-up
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        est.estimate(pts, s.centres, s.pose2d, s.boxes)
        times.append(time.perf_counter() - t)
    ms = 1000 * float(np.median(times)) / len(s)
    row = {"estimator": name, "ms_per_player": round(ms, 2), "players": len(s), "repeats": repeats}
    if est.model is not None:
        row.update({"resolution": est.model.cfg.resolution, "parameters": count_parameters(est.model.net),
                    "variant": est.model.cfg.variant})
    print(f"bench pose: {name}: {ms:.2f} ms per player", file=sys.stderr)
    return row


def _paper_rows(cfg, s, pts: list, device) -> list[dict]:
    """One forward of the paper-size networks (R = 32, 64; random weights) for one player."""
    from perception.pose.estimator import PoseEstimator
    from perception.pose.model import PoseModel
    from perception.pose.nets import count_parameters

    rows = []
    for res in (32, 64):
        model = PoseModel(paper_net_config(res)).to(device)
        est = PoseEstimator(cfg, s.rig, model)
        t = time.perf_counter()
        est.estimate(pts[:1], s.centres[:1], s.pose2d[:1], s.boxes[:1])
        ms = 1000 * (time.perf_counter() - t)
        rows.append({"estimator": f"paper-size R={res} (random weights, 1 forward)", "ms_per_player": round(ms, 1),
                     "players": 1, "repeats": 1, "resolution": res, "parameters": count_parameters(model.net)})
        print(f"bench pose: paper-size R={res}: {ms:.0f} ms per player", file=sys.stderr)
    return rows


def run(args: argparse.Namespace) -> int:
    import torch

    from perception.pose.config import PoseConfig
    from perception.pose.estimator import PoseEstimator

    device = apply(args)
    cfg = PoseConfig()
    print("bench pose: simulating a frame ...", file=sys.stderr)
    s = _frame(args.players)
    pts = [s.player_points(i) for i in range(len(s))]
    targets = _targets(device)
    rows = [_estimator_row(name, PoseEstimator(cfg, s.rig, model), s, pts, args.repeats) for name, model in targets]
    rows.append(_bone_fit_row(targets[1][1], cfg, s, pts, max(args.repeats, 20)))
    rows.append(_plausibility_row(targets[1][1], cfg, s, pts, max(args.repeats, 20)))
    if args.paper:
        rows += _paper_rows(cfg, s, pts, device)
    import os

    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    summary = {"threads": torch.get_num_threads(), "device": str(device), "cpu_count": os.cpu_count(), "load_avg_1min": round(load, 2),
               "rows": rows}
    print("bench pose: " + ", ".join(f"{r['estimator']} {r['ms_per_player']} ms" for r in rows)
          + f" per player (load {load:.1f})", file=sys.stderr)
    if args.json:
        print(json.dumps(summary))
    return 0
