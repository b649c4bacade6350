"""``courtside bench io``: how fast the sequence format and the point-cloud readers are.

Simulates a few frames in memory first (untimed), then times ``SequenceWriter.write`` and
``SequenceDataset.frame`` / ``ground_truth`` on them, and the single-file readers on clouds of the
simulator's size (binary / ascii / binary_compressed PCD, binary PLY, .lvx), and the Livox SDK 1 packet
decoder's rate in points per second on one thread.
"""

from __future__ import annotations

import argparse
import json
import platform
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from perception.progress import progress as show_progress

__all__ = ["add_arguments", "run", "bench_io", "bench_livox_decode"]


def _timeit(fn, repeat: int) -> float:
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def bench_basketball(root: str | Path, repeat: int = 3) -> dict:
    """Time opening the paper's layout (calibration, timecodes, floor / court fit) and reading frame 0."""
    from perception.io.basketball import BasketballDataset

    open_s = _timeit(lambda: BasketballDataset(root), repeat)
    ds = BasketballDataset(root)
    frame_s = _timeit(lambda: ds.frame(0), repeat)
    return {"basketball_open_ms": round(1e3 * open_s, 1), "basketball_frame_ms": round(1e3 * frame_s, 1),
            "basketball_points": int(sum(len(c) for c in ds.frame(0).clouds.values()))}


def bench_livox_decode(points: int = 1_000_000, repeat: int = 3) -> dict:
    """Decode rate of SDK 1 point packets (data type 0 and dual-return 4), one thread, best of ``repeat``
    (points per CPU second of the thread, and per wall-clock second).

    The datagrams are built first (untimed); the timed part joins them and runs ``decode_packets``, as the
    live receiver does with each batch it reads.
    """
    from perception.io.livox.packets import POINT_LAYOUT, decode_packets, encode_packet, packet_records

    rng = np.random.default_rng(0)
    out = {}
    for dt in (0, 4):
        n = POINT_LAYOUT[dt][0]
        rec = np.zeros(n, packet_records(dt))
        for name in rec.dtype.names:
            rec[name] = rng.integers(0, 100, n)
        pkt = encode_packet(dt, rec, 1_000_000)
        per = n * POINT_LAYOUT[dt][2]
        grams = [pkt] * (points // per)

        def run(grams=grams):
            lengths = np.fromiter((len(g) for g in grams), np.int64, len(grams))
            offsets = np.zeros(len(grams), np.int64)
            np.cumsum(lengths[:-1], out=offsets[1:])
            return decode_packets(b"".join(grams), offsets, lengths)

        cpu = float("inf")
        for _ in range(repeat):  # CPU time of this thread: the rate on one core, even on a busy machine
            c0 = time.thread_time()
            run()
            cpu = min(cpu, time.thread_time() - c0)
        out[f"livox_decode_type{dt}_mpts_s"] = round(len(grams) * per / cpu / 1e6, 2)
        out[f"livox_decode_type{dt}_wall_mpts_s"] = round(len(grams) * per / _timeit(run, repeat) / 1e6, 2)
    return out


def bench_io(frames: int = 10, players: int = 10, image_scale: float = 0.5, seed: int = 1,
             progress: bool = True) -> dict:
    """Run the benchmark and return its JSON-able result (seconds are best-of / per frame; ``run`` sets one
    torch thread)."""
    from perception.sim import SimConfig, Simulator

    sim = Simulator(SimConfig(rig="basketball-4", players=players, seconds=frames / 10.0, seed=seed,
                              image_scale=image_scale, render_images=True, pose2d=True))
    data = []
    for frame, gt in show_progress(sim.frames(), total=frames, desc="simulating", unit="frame", quiet=not progress):
        data.append((frame, gt))
    result: dict = {"machine": f"{platform.machine()} {platform.processor() or ''}".strip(),
                    "frames": len(data), "players": players, "image_scale": image_scale,
                    "points_per_frame": int(np.mean([sum(len(c) for c in f.clouds.values()) for f, _ in data]))}
    with tempfile.TemporaryDirectory() as tmp:
        result.update(_bench_sequence(Path(tmp) / "seq", sim.rig, data, seed))
        result.update(_bench_cloud_files(Path(tmp), data[0][0].clouds[sim.rig.nodes[0].node_id]))
    return result


def _bench_sequence(out: Path, rig, data: list, seed: int) -> dict:
    """Sequence write and read frames per second, megabytes per frame."""
    from perception.io.sequence import SequenceDataset, SequenceWriter

    t0 = time.perf_counter()
    with SequenceWriter(out, rig, meta={"seed": seed}) as writer:
        for frame, gt in data:
            writer.write(frame, gt)
    write_s = time.perf_counter() - t0
    size = sum(p.stat().st_size for p in out.rglob("*") if p.is_file())
    ds = SequenceDataset(out)
    t0 = time.perf_counter()
    for i in range(len(ds)):
        ds.frame(i)
        ds.ground_truth(i)
    read_s = time.perf_counter() - t0
    return {"sequence_write_fps": round(len(data) / write_s, 2),
            "sequence_read_fps": round(len(ds) / read_s, 2),
            "sequence_mb_per_frame": round(size / len(data) / 1e6, 3)}


def _bench_cloud_files(tmp: Path, pts: np.ndarray) -> dict:
    """Read / write milliseconds of one node's cloud as PCD (3 encodings), PLY and .lvx."""
    from perception.io.lvx import LvxDevice, LvxFrame, read_lvx, write_lvx
    from perception.io.pcd import read_pcd, write_pcd
    from perception.io.ply import read_ply, write_ply

    files = {}
    for kind in ("binary", "ascii", "binary_compressed"):
        files[kind] = tmp / f"c_{kind}.pcd"
        write_pcd(files[kind], pts, data=kind)
    ply = tmp / "c.ply"
    write_ply(ply, pts)
    lvx = tmp / "c.lvx"
    write_lvx(lvx, [LvxDevice(0)], [LvxFrame(0, {0: np.c_[pts[:, :3], pts[:, 3] * 255]})])
    result: dict = {"cloud_points": len(pts)}
    result["read_ms"] = {
        "pcd_binary": round(1e3 * _timeit(lambda: read_pcd(files["binary"]), 5), 2),
        "pcd_ascii": round(1e3 * _timeit(lambda: read_pcd(files["ascii"]), 3), 2),
        "pcd_binary_compressed": round(1e3 * _timeit(lambda: read_pcd(files["binary_compressed"]), 3), 2),
        "ply_binary": round(1e3 * _timeit(lambda: read_ply(ply), 5), 2),
        "lvx": round(1e3 * _timeit(lambda: read_lvx(lvx), 5), 2),
    }
    result["write_ms"] = {
        "pcd_binary": round(1e3 * _timeit(lambda: write_pcd(files["binary"], pts), 5), 2),
        "pcd_ascii": round(1e3 * _timeit(lambda: write_pcd(files["ascii"], pts, data="ascii"), 2), 2),
        "pcd_binary_compressed": round(1e3 * _timeit(
            lambda: write_pcd(files["binary_compressed"], pts, data="binary_compressed"), 1), 2),
    }
    return result


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--frames", type=int, default=10, help="frames to simulate and write (default 10)")
    parser.add_argument("--players", type=int, default=10, help="players (default 10)")
    parser.add_argument("--image-scale", type=float, default=0.5, help="camera image scale (default 0.5)")
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--basketball", default=None, metavar="DIR",
                        help="also time the paper's BasketBall layout in DIR (open + frame 0)")
    parser.add_argument("--json", action="store_true", help="print the result as JSON")


def run(args: argparse.Namespace) -> int:
    from perception.device import set_threads

    set_threads(1)
    res = bench_io(args.frames, args.players, args.image_scale, args.seed, progress=True)
    res.update(bench_livox_decode())
    if args.basketball:
        res.update(bench_basketball(args.basketball))
    if args.json:
        print(json.dumps(res))
    print(f"sequence write {res['sequence_write_fps']} frames/s, read {res['sequence_read_fps']} frames/s, "
          f"{res['sequence_mb_per_frame']} MB/frame; binary PCD read {res['read_ms']['pcd_binary']} ms for "
          f"{res['cloud_points']} points; Livox packets {res['livox_decode_type0_mpts_s']} M points/s", file=sys.stderr)
    return 0
