"""``courtside bench tracking [--players 10,22] [--seconds 30] --json``: tracker step time.

For each player count, on the same simulated detections (``perception.tools.tracking.simulated_scene``):
our tracker's step without the appearance CNN (geometry only, and the full method with pre-computed
appearance features: memory-bank matching and regain included), pure-ab-3d-mot's ``track`` call (in its
own virtualenv), and the appearance encoders' cost per frame (colour histogram; the CNN when its weights
exist) on crops of a typical size, one per player and view. Medians over frames; single-threaded numpy.
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # before numpy: tiny products must not spawn threads
os.environ.setdefault("OMP_NUM_THREADS", "1")

import argparse  # noqa: E402
import json  # noqa: E402
import platform  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402

__all__ = ["add_arguments", "run", "bench_tracker"]


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--players", default="10,22", help="comma list of player counts (default 10,22)")
    parser.add_argument("--seconds", type=float, default=30.0, help="simulated seconds per count (default 30)")
    parser.add_argument("--views", type=int, default=4, help="camera views per player for the encoders")
    parser.add_argument("--no-peer", action="store_true", help="skip pure-ab-3d-mot")
    parser.add_argument("--peer-repeats", type=int, default=1, help="runs of pure-ab-3d-mot (fastest per frame)")
    parser.add_argument("--json", action="store_true", help="print the result as JSON")


def _stats(ms: np.ndarray, cpu_ms: np.ndarray | None = None) -> dict:
    out = {"median_ms": round(float(np.median(ms)), 4), "mean_ms": round(float(np.mean(ms)), 4),
           "p90_ms": round(float(np.percentile(ms, 90)), 4)}
    if cpu_ms is not None:  # process CPU time: less sensitive to other jobs on a shared machine
        out["cpu_median_ms"] = round(float(np.median(cpu_ms)), 4)
    return out


def bench_tracker(detections, ablation: str, court: str, repeats: int = 3) -> tuple[np.ndarray, np.ndarray]:
    """Per-frame wall and process-CPU milliseconds of ``Tracker.step`` (the best of ``repeats`` runs per frame)."""
    from perception.tracking.config import ablation_config
    from perception.tracking.tracker import Tracker

    wall = np.full(len(detections), np.inf)
    cpu = np.full(len(detections), np.inf)
    for _ in range(repeats):
        tracker = Tracker(ablation_config(ablation), None, court)
        for i, det in enumerate(detections):
            t0, c0 = time.perf_counter(), time.process_time()
            tracker.step(det)
            wall[i] = min(wall[i], (time.perf_counter() - t0) * 1e3)
            cpu[i] = min(cpu[i], (time.process_time() - c0) * 1e3)
    return wall, cpu


def _encoder_ms(encoder, crops: list[np.ndarray], repeats: int = 20) -> float:
    encoder.encode(crops)
    ts = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        encoder.encode(crops)
        ts.append(time.perf_counter() - t0)
    return float(np.median(ts) * 1e3)


def run(args: argparse.Namespace) -> int:
    from perception.tools.tracking.simulated_scene import SceneSpec, simulated_scene
    from perception.tracking.appearance import HistogramEncoder

    counts = [int(x) for x in args.players.split(",") if x.strip()]
    rows = []
    rng = np.random.default_rng(0)
    for n in counts:
        court = "basketball" if n <= 12 else "football"
        print(f"bench tracking: {n} players, {args.seconds:g} s ...", file=sys.stderr, flush=True)
        dets = [d for d, _ in simulated_scene(SceneSpec(players=n, seconds=args.seconds, seed=1, court=court))]
        row = {"players": n, "frames": len(dets), "court": court}
        row["geometry_only"] = _stats(*bench_tracker(dets, "3d", court))
        row["full_without_cnn"] = _stats(*bench_tracker(dets, "full", court))
        crops = [np.clip(rng.normal(120, 40, (64, 26, 3)), 0, 255).astype(np.uint8) for _ in range(n * args.views)]
        row["histogram_encoder_ms_per_frame"] = round(_encoder_ms(HistogramEncoder(), crops), 3)
        try:
            from perception.tracking.reid import CnnEncoder

            enc = CnnEncoder.load(None)
            row["cnn_encoder_ms_per_frame"] = round(_encoder_ms(enc, crops, repeats=5), 3)
        except Exception as exc:  # no shipped weights yet: report it, do not fail the bench
            row["cnn_encoder_ms_per_frame"] = None
            row["cnn_encoder_error"] = str(exc)[:200]
        if not args.no_peer:
            from perception.tools.tracking.peers.ab3dmot import run_ab3dmot

            res = run_ab3dmot(dets, repeats=args.peer_repeats)
            row["ab3dmot"] = _stats(res.step_ms, res.cpu_ms)
            row["speedup_full_vs_ab3dmot"] = round(row["ab3dmot"]["median_ms"] / row["full_without_cnn"]["median_ms"], 1)
            if res.cpu_ms is not None:
                row["speedup_full_vs_ab3dmot_cpu"] = round(row["ab3dmot"]["cpu_median_ms"]
                                                           / row["full_without_cnn"]["cpu_median_ms"], 1)
        rows.append(row)
        print(f"  {n} players: full {row['full_without_cnn']['median_ms']:.3f} ms, geometry "
              f"{row['geometry_only']['median_ms']:.3f} ms" + (f", ab3dmot {row['ab3dmot']['median_ms']:.2f} ms"
                                                               if "ab3dmot" in row else ""), file=sys.stderr)
    result = {"machine": f"{platform.machine()} {os.cpu_count()} CPU cores", "python": platform.python_version(),
              "numpy": np.__version__, "load_average_1min": round(os.getloadavg()[0], 2),
              "timing": "per frame, the best of 3 runs of the same sequence; median over frames", "rows": rows}
    if args.json:
        print(json.dumps(result, indent=1))
    else:
        for r in rows:
            print(f"{r['players']:3d} players: tracker full {r['full_without_cnn']['median_ms']:.3f} ms, "
                  f"geometry-only {r['geometry_only']['median_ms']:.3f} ms, histogram {r['histogram_encoder_ms_per_frame']} ms, "
                  f"cnn {r['cnn_encoder_ms_per_frame']} ms"
                  + (f", ab3dmot {r['ab3dmot']['median_ms']:.2f} ms ({r['speedup_full_vs_ab3dmot']}x)" if "ab3dmot" in r else ""))
    summary = ", ".join(f"{r['players']}p {r['full_without_cnn']['median_ms']:.2f} ms" for r in rows)
    print(f"bench tracking: {summary}", file=sys.stderr)
    return 0
