"""Redo the 2D flip fix on poses `courtside pose2d` wrote before, without running MediaPipe again.

    python scripts/pose2d_reflip.py SEQ POSE2D_OUT NEW_OUT [--facing-check body|nose|none] [--json]

``resolve_left_right`` searches every flip of a player's views relative to the first one and then decides the
whole body's labels, so its answer does not depend on which views were flipped on the way in: run on poses
an older flip fix already wrote, it gives what today's ``courtside pose2d`` writes from MediaPipe's raw poses
(views it leaves out as outliers are the raw ones in both). SEQ gives the rig; POSE2D_OUT holds
``pose_2d_ped/<camera>/<frame:06d>_<player:03d>.json``; NEW_OUT gets the same layout.
"""

from __future__ import annotations

import argparse
import json
import re
import sys
from pathlib import Path

import numpy as np

from perception.errors import SensorFileError
from perception.io.dataset import open_dataset
from perception.pose.pose2d_flips import resolve_left_right_by_id
from perception.tools.pose.cli_pose2d import write_pose_json

_NAME = re.compile(r"^(\d{6})_(\d+)\.json$")


def read_ped(ped: Path) -> dict[int, dict[str, list[tuple[int, np.ndarray]]]]:
    """frame -> camera -> [(player id, (15, 3) pose)] of a pose_2d_ped directory."""
    frames: dict[int, dict[str, list[tuple[int, np.ndarray]]]] = {}
    for cam_dir in sorted(p for p in ped.iterdir() if p.is_dir()):
        for f in sorted(cam_dir.glob("*.json")):
            m = _NAME.match(f.name)
            if m:
                pose = np.asarray(json.loads(f.read_text()), np.float64).reshape(15, 3)
                frames.setdefault(int(m.group(1)), {}).setdefault(cam_dir.name, []).append((int(m.group(2)), pose))
    return frames


def reflip(frames: dict, cameras, facing_check: str) -> tuple[dict, int]:
    """The flip fix over every frame of ``read_ped``'s output; returns the new frames and views flipped."""
    out, flips = {}, 0
    for i, cams in frames.items():
        poses = {c: np.stack([r[1] for r in rows]) for c, rows in cams.items()}
        ids = {c: np.array([r[0] for r in rows], np.int64) for c, rows in cams.items()}
        fixed, n = resolve_left_right_by_id(poses, ids, cameras, facing_check)
        flips += n
        out[i] = {c: list(zip(ids[c].tolist(), fixed[c], strict=True)) for c in cams}
    return out, flips


def main(argv: list[str]) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("seq", help="the sequence the poses were made from (its rig)")
    ap.add_argument("pose2d_out", help="what courtside pose2d SEQ --out wrote (holds pose_2d_ped/)")
    ap.add_argument("new_out", help="where to write NEW_OUT/pose_2d_ped (must not exist)")
    ap.add_argument("--facing-check", choices=("body", "nose", "none"), default="body",
                    help="how the flip fix tells a whole-body mirror (as courtside pose2d)")
    ap.add_argument("--json", action="store_true", help="print a JSON summary")
    a = ap.parse_args(argv)
    src, dst = Path(a.pose2d_out) / "pose_2d_ped", Path(a.new_out) / "pose_2d_ped"
    if not src.is_dir():
        print(f"pose2d_reflip: {src} is not a directory (run courtside pose2d first)", file=sys.stderr)
        return 1
    if dst.exists():
        print(f"pose2d_reflip: {dst} already exists", file=sys.stderr)
        return 1
    try:
        cameras = open_dataset(a.seq).rig.cameras
    except (SensorFileError, OSError, ValueError) as e:
        print(f"pose2d_reflip: {a.seq}: {e}", file=sys.stderr)
        return 1
    frames, flips = reflip(read_ped(src), cameras, a.facing_check)
    written = 0
    for i, cams in frames.items():
        for cid, rows in cams.items():
            (dst / cid).mkdir(parents=True, exist_ok=True)
            for pid, pose in rows:
                write_pose_json(dst / cid / f"{i:06d}_{pid:03d}.json", pose)
                written += 1
    summary = {"seq": a.seq, "in": str(src), "out": str(dst), "frames": len(frames), "poses": written,
               "views_flipped": flips, "facing_check": a.facing_check}
    print(json.dumps(summary) if a.json else f"pose2d_reflip: {written} poses of {len(frames)} frames, "
          f"{flips} views flipped, in {dst}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
