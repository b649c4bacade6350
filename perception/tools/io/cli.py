"""``courtside dataset``: inspect a dataset directory (ours or the paper's BasketBall layout).

    courtside dataset info DIR [--json]

prints ``{"format", "frames", "nodes", "cameras", "players", "points_per_node_mean", "duration_s"}``:
``players`` is the number of distinct ground-truth ids (0 without ground truth), ``points_per_node_mean``
the mean point count per node and frame (from the index / PCD headers, no point data is read), and
``duration_s`` the capture-time span plus one frame period (``frames / rate`` for an even rate).
"""

from __future__ import annotations

import argparse
import sys
import time

import numpy as np

from perception import jsonout
from perception.io.dataset import Dataset, open_dataset

__all__ = ["add_arguments", "run", "dataset_info"]


def dataset_info(ds: Dataset) -> dict:
    """The summary of a dataset (see the module docstring)."""
    n = len(ds)
    counts = []
    for i in range(n):
        counts.extend(ds.point_counts(i).values())
    if hasattr(ds, "player_ids"):
        players = int(len(ds.player_ids()))
    elif ds.has_ground_truth:
        ids: set[int] = set()
        for i in range(n):
            gt = ds.ground_truth(i)
            if gt is not None:
                ids.update(int(v) for v in gt.player_ids)
        players = len(ids)
    else:
        players = 0
    duration = 0.0
    if n:
        t0, t1 = ds.frame_time_us(0), ds.frame_time_us(n - 1)
        duration = (t1 - t0) / 1e6 + 1.0 / ds.rig.rate_hz
    info = {
        "format": ds.format,
        "frames": n,
        "nodes": len(ds.rig.nodes),
        "cameras": len(ds.rig.cameras),
        "players": players,
        "points_per_node_mean": round(float(np.mean(counts)), 1) if counts else 0.0,
        "duration_s": round(duration, 3),
        "rig": ds.rig.name,
        "court": ds.rig.court,
        "rate_hz": ds.rig.rate_hz,
    }
    transform = getattr(ds, "court_transform", None)
    if transform is not None:
        info["court_transform"] = {"method": transform.method, "floor_rms_m": round(transform.floor_rms_m, 4),
                                   "floor_inliers": transform.floor_inliers}
    return info


def add_arguments(parser: argparse.ArgumentParser) -> None:
    sub = parser.add_subparsers(dest="action", metavar="ACTION", required=True)
    info = sub.add_parser("info", help="frames, sensors, players, points and duration of a dataset",
                          description="Summarise a dataset directory (Courtside sequence or the paper's "
                          "BasketBall layout).")
    info.add_argument("dir", help="the dataset directory")
    info.add_argument("--json", action="store_true", help="print the summary as one JSON object")


def run(args: argparse.Namespace) -> int:
    t0 = time.perf_counter()
    ds = open_dataset(args.dir)
    info = dataset_info(ds)
    if args.json:
        print(jsonout.dumps(info))
    else:
        for key, value in info.items():
            print(f"{key:>22}: {value}")
        print(f"{args.dir}: {info['format']}, {info['frames']} frames, {info['players']} players "
              f"({time.perf_counter() - t0:.2f} s)", file=sys.stderr)
    return 0
