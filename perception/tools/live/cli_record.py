"""``courtside record-raw RIG.yaml --out DIR``: live sensors written to our sequence format and to .lvx.

Every assembled 100 ms window of the live rig (``LiveRig``; the rig file's ``live:`` section names the
units and streams) becomes one frame of a Courtside sequence in ``DIR`` (no ground truth), so a live
session replays through ``serve --source DIR`` or ``courtside emulate``; the LiDAR also goes to
``DIR/lidar.lvx`` (one .lvx device per node: its points in the node frame, the node's pose as the
device extrinsic, reflectivity 0..255). A window without a sensor is written without it, as it came.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

import numpy as np

from perception.io.lvx import LvxDevice, LvxFrame, LvxWriter
from perception.io.sequence import SequenceWriter
from perception.live.rigconfig import read_live_rig
from perception.live.source import LiveRig
from perception.progress import progress

__all__ = ["add_arguments", "run", "rpy_deg"]


def rpy_deg(r: np.ndarray) -> tuple[float, float, float]:
    """Roll, pitch, yaw (degrees) of ``R = Rz(yaw) Ry(pitch) Rx(roll)`` (Livox's extrinsic convention)."""
    roll = math.atan2(r[2, 1], r[2, 2])
    pitch = -math.asin(max(-1.0, min(1.0, r[2, 0])))
    yaw = math.atan2(r[1, 0], r[0, 0])
    return math.degrees(roll), math.degrees(pitch), math.degrees(yaw)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("rig", help="a rig file with a live section (docs/FORMAT.md §3)")
    parser.add_argument("--out", required=True, help="the sequence directory to write")
    parser.add_argument("--seconds", type=float, default=0.0, help="stop after this long (0 = until ^C)")
    parser.add_argument("--no-lvx", action="store_true", help="do not write DIR/lidar.lvx")
    parser.add_argument("--json", action="store_true", help="print a JSON summary")


def run(args: argparse.Namespace) -> int:
    rig, live_cfg = read_live_rig(args.rig)
    live = LiveRig(rig, live_cfg)
    out = Path(args.out)
    first_serial = {}
    for u in live_cfg.units:
        first_serial.setdefault(u.node, u.serial)
    index = {n.node_id: k for k, n in enumerate(rig.nodes)}
    devices = [LvxDevice(k, first_serial.get(n.node_id, ""), extrinsic_enable=True, rpy_deg=rpy_deg(n.rotation),
                         xyz_m=tuple(float(v) for v in n.translation)) for k, n in enumerate(rig.nodes)]
    until = time.time() + args.seconds if args.seconds > 0 else None
    frames = 0
    bar = progress(desc="record-raw", unit="frame")
    t0 = time.time()
    lvx = None
    try:
        with SequenceWriter(out, rig, meta={"source": f"live:{args.rig}"}) as writer:
            lvx = None if args.no_lvx else LvxWriter(out / "lidar.lvx", devices, frame_duration_ms=100)
            for frame in live.frames(until):
                writer.write(frame)
                if lvx is not None:
                    pts = {index[n]: np.c_[c[:, :3], c[:, 3] * 255.0] for n, c in frame.clouds.items()}
                    lvx.write(LvxFrame(frame.frame_id, pts, frame.t_capture_us * 1000))
                frames += 1
                bar.update(1)
    except KeyboardInterrupt:
        pass
    finally:
        bar.close()
        live.stop()
        if lvx is not None:
            lvx.close()
    res = {"out": str(out), "frames": frames, "seconds": round(time.time() - t0, 2),
           "missing": {**live.assembler.missing_node, **live.assembler.missing_camera},
           "late_packets": live.assembler.late_packets}
    if args.json:
        print(json.dumps(res))
    print(f"\nrecord-raw: {frames} frames -> {out}", file=sys.stderr)
    return 0
