"""Make a copy of a Courtside sequence whose 2D-pose input is another source's pose_2d_ped JSON.

    python scripts/pose2d_into_sequence.py SEQ POSE2D_OUT NEW_SEQ

``courtside pose2d SEQ --out POSE2D_OUT`` writes MediaPipe's poses as ``POSE2D_OUT/pose_2d_ped/<camera>/
<frame:06d>_<player:03d>.json``; this links SEQ's clouds, images, ground truth and rig into NEW_SEQ and
writes those poses (with their player ids) as NEW_SEQ's ``pose2d/<frame>.npz``, so ``courtside eval pose
NEW_SEQ`` scores the 3D pose from MediaPipe's 2D instead of the simulated detector's.
"""

from __future__ import annotations

import json
import re
import shutil
import sys
from pathlib import Path

import numpy as np

_NAME = re.compile(r"^(\d{6})_(\d+)\.json$")


def main(argv: list[str]) -> int:
    if len(argv) != 3:
        print(__doc__.strip().splitlines()[2].strip(), file=sys.stderr)
        return 2
    seq, src, out = (Path(a) for a in argv)
    out.mkdir(parents=True, exist_ok=False)
    for entry in seq.iterdir():
        if entry.name != "pose2d":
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
    print(f"{out}: {n} frames, 2D poses of {sum(len(v) for v in frames.values())} camera-frames from {src}",
          file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
