"""Side-by-side run time of pose checkpoints, and the plausibility of each pose of the paper's real frame.

    python scripts/pose_checkpoint_ab.py time OLD.pt perception/pose/weights/points.pt --rounds 3 --json
    python scripts/pose_checkpoint_ab.py real /work/shared/data/basketball-sample --json

``time``: each checkpoint as the model of a ``PoseEstimator`` on `courtside bench pose`'s simulated frame
(10 players), milliseconds per player (median of ``--repeats`` frames after a warm-up), the checkpoints
alternating for ``--rounds`` rounds so a load change on a shared machine hits both alike; 1 torch thread.

``real``: `courtside view --poses`'s pipeline on frame 0 of a dataset, and per track its pose state, the
largest relative bone deviation from the nominal body of its box height and which bone
(`perception.pose.plausibility`), whether a joint lies outside its box, and the shoulder width.
"""

from __future__ import annotations

import argparse
import json
import os
import sys

import numpy as np


def time_checkpoints(paths: list[str], rounds: int, repeats: int) -> list[dict]:
    import torch

    from perception.errors import CourtsideError
    from perception.pose.config import PoseConfig
    from perception.pose.estimator import PoseEstimator
    from perception.pose.model import PoseModel
    from perception.tools.pose.bench import _estimator_row, _frame

    torch.set_num_threads(1)
    s = _frame(10)
    pts = [s.player_points(i) for i in range(len(s))]
    try:
        models = {p: PoseModel.load(p) for p in paths}
    except CourtsideError as exc:
        raise SystemExit(f"pose_checkpoint_ab: {exc}") from None
    rows = []
    for r in range(rounds):
        for p, m in models.items():
            row = _estimator_row(p, PoseEstimator(PoseConfig(), s.rig, m), s, pts, repeats)
            rows.append({"round": r, "checkpoint": p, "ms_per_player": row["ms_per_player"],
                         "parameters": row.get("parameters")})
    return rows


def real_frame(directory: str) -> list[dict]:
    from perception.io.dataset import open_dataset
    from perception.pose.plausibility import bone_deviation, nominal_lengths, outside_box
    from perception.skeleton import BONES, JOINT_NAMES
    from perception.viewer import run_poses

    ds = open_dataset(directory)
    out = run_poses(ds, 0, "fast")
    boxes = {t.track_id: np.asarray(t.box, np.float64) for t in out.tracks.tracks}
    j = {n: i for i, n in enumerate(JOINT_NAMES)}
    rows = []
    for tid, pose in sorted(out.poses.poses.items()):
        row = {"track": int(tid), "state": pose.state.name}
        box, x = boxes.get(tid), pose.joints
        if box is not None and np.isfinite(x).all():
            d = bone_deviation(x[None], nominal_lengths(box[5]))[0]
            k = int(np.nanargmax(d))
            row.update({"max_bone_deviation": round(float(d[k]), 3),
                        "bone": f"{JOINT_NAMES[BONES[k][0]]}-{JOINT_NAMES[BONES[k][1]]}",
                        "outside_box": bool(outside_box(x[None], box[None])[0]),
                        "shoulder_width_m": round(float(np.linalg.norm(x[j["l_shoulder"]] - x[j["r_shoulder"]])), 3)})
        rows.append(row)
    return rows


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    t = sub.add_parser("time", help="milliseconds per player of checkpoints, side by side")
    t.add_argument("checkpoints", nargs="+")
    t.add_argument("--rounds", type=int, default=3)
    t.add_argument("--repeats", type=int, default=7)
    t.add_argument("--json", action="store_true")
    r = sub.add_parser("real", help="per-player plausibility of a dataset's frame 0 (courtside view --poses)")
    r.add_argument("dir")
    r.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)
    if args.cmd == "time":
        if args.rounds < 1 or args.repeats < 1:
            print("pose_checkpoint_ab: --rounds and --repeats must be >= 1", file=sys.stderr)
            return 2
        rows = time_checkpoints(args.checkpoints, args.rounds, args.repeats)
    else:
        if not os.path.isdir(args.dir):
            print(f"pose_checkpoint_ab: {args.dir}: no such directory", file=sys.stderr)
            return 2
        rows = real_frame(args.dir)
    if args.json:
        print(json.dumps({"command": args.cmd, "rows": rows}))
    else:
        for row in rows:
            print(" ".join(f"{k}={v}" for k, v in row.items()))
    return 0


if __name__ == "__main__":
    sys.exit(main())
