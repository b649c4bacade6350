"""Make a copy of a Courtside sequence whose 2D-pose input is another source's pose_2d_ped JSON.

    python scripts/pose2d_into_sequence.py SEQ POSE2D_OUT NEW_SEQ [--json]

``courtside pose2d SEQ --out POSE2D_OUT`` writes MediaPipe's poses as ``POSE2D_OUT/pose_2d_ped/<camera>/
<frame:06d>_<player:03d>.json``; this links SEQ's clouds, images, ground truth and rig into NEW_SEQ and
writes those poses (with their player ids) as NEW_SEQ's ``pose2d/<frame>.npz``, so ``courtside eval pose
NEW_SEQ`` scores the 3D pose from MediaPipe's 2D instead of the simulated detector's.
"""

from __future__ import annotations

import argparse
import json
import re
import shutil
import sys
from pathlib import Path

import numpy as np

from perception.pose.samples import CACHE

_NAME = re.compile(r"^(\d{6})_(\d+)\.json$")


def main(argv: list[str]) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("seq", help="a Courtside sequence (courtside simulate --out)")
    ap.add_argument("pose2d_out", help="what courtside pose2d SEQ --out wrote (holds pose_2d_ped/)")
    ap.add_argument("new_seq", help="the sequence to write (must not exist)")
    ap.add_argument("--json", action="store_true", help="print a JSON summary")
    a = ap.parse_args(argv)
    seq, src, out = Path(a.seq), Path(a.pose2d_out), Path(a.new_seq)
    if not (src / "pose_2d_ped").is_dir() or not (seq / "frames.jsonl").is_file():
        print(f"pose2d_into_sequence: {seq} needs frames.jsonl and {src} needs pose_2d_ped/", file=sys.stderr)
        return 1
    if out.exists():
        print(f"pose2d_into_sequence: {out} already exists", file=sys.stderr)
        return 1
    out.mkdir(parents=True)
    for entry in seq.iterdir():
        if entry.name not in ("pose2d", CACHE):  # the samples cache holds SEQ's own 2D poses
            (out / entry.name).symlink_to(entry.resolve())
    frames: dict[int, dict[str, list]] = {}
    for cam_dir in sorted((src / "pose_2d_ped").iterdir()):
        for f in sorted(cam_dir.glob("*.json")):
            m = _NAME.match(f.name)
            if m:
                frames.setdefault(int(m.group(1)), {}).setdefault(cam_dir.name, []).append(
                    (int(m.group(2)), np.asarray(json.loads(f.read_text()), np.float32)))
    (out / "pose2d").mkdir()
    n = sum(1 for _ in open(seq / "frames.jsonl"))
    for i in range(n):
        arrays = {}
        for cam, rows in frames.get(i, {}).items():
            arrays[f"pose2d/{cam}"] = np.stack([r[1] for r in rows]).reshape(-1, 15, 3)
            arrays[f"ids/{cam}"] = np.array([r[0] for r in rows], np.int64)
        np.savez(out / "pose2d" / f"{i:06d}.npz", **arrays)
    shutil.copystat(seq, out)
    views = sum(len(v) for v in frames.values())
    print(f"{out}: {n} frames, 2D poses of {views} camera-frames from {src}", file=sys.stderr)
    if a.json:
        print(json.dumps({"out": str(out), "frames": n, "camera_frames": views}))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
