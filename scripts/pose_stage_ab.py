"""Side-by-side CPU time and outputs of the pose stage (``PoseEstimator.step``) of two source trees.

    python scripts/pose_stage_ab.py --rig soccer-16 --players 22 --frames 20 --trees /tmp/OS16-base,. --rounds 3

The inputs of every pose step of a one-thread pipeline run of the first tree over ``scripts/pipeline_ab.py``'s
simulated frames (the same pickle; simulated when missing) are recorded (the frame, its tracks and detections,
the detector's cloud); then each tree replays them in a child process of its own (``PYTHONPATH`` = the tree,
one torch / numba / BLAS thread), a fresh body-profile history each pass, the trees alternating and each round
starting with the other tree so a load trend hits both alike. Reported: the pose stage's CPU ms a frame (the
least of ``--passes`` passes, process CPU, after ``--warmup`` untimed frames) and a SHA-256 of every pose
(joints, confidences, states), equal when the two trees compute the same floats.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import pickle
import sys
import time
from pathlib import Path

from ab_common import frame_parser, frames_file, missing_trees, run_in_tree


def record(frames_file: Path, out: Path) -> None:
    """Run this tree's one-thread pipeline on the frames, recording every pose step's inputs."""
    import numba
    import torch

    from perception.pipeline import Pipeline, PipelineOptions

    torch.set_num_threads(1)
    numba.set_num_threads(1)
    data = pickle.loads(frames_file.read_bytes())
    steps = []
    pipe = Pipeline(data["rig"], data["court"], options=PipelineOptions(pose="fast", pose_process=False))
    real = pipe._back

    def recorded(o, frame, cloud, prep=None):
        steps.append(pickle.dumps((frame, o.tracks, o.detections, cloud)))
        return real(o, frame, cloud, prep)

    pipe._back = recorded
    for _ in pipe.run(f for f, _g in data["pairs"]):
        pass
    out.write_bytes(pickle.dumps({"rig": data["rig"], "court": data["court"], "steps": steps}))


def replay(steps_file: Path, passes: int, warmup: int) -> dict:
    """This tree's pose stage on the recorded inputs: CPU ms a frame (least of ``passes``) and the poses' digest."""
    import numpy as np

    from perception.pipeline import Pipeline, PipelineOptions
    from perception.pose.profile import BodyProfileTracker

    d = pickle.loads(steps_file.read_bytes())
    est = Pipeline(d["rig"], d["court"], options=PipelineOptions(pose="fast", pose_process=False)).pose
    steps = [pickle.loads(s) for s in d["steps"]]
    best, digest = float("inf"), ""
    for _ in range(passes):
        est.profile_tracker = BodyProfileTracker(est.config.profile_min_frames)
        h = hashlib.sha256()
        t0 = 0.0
        for k, (frame, tracks, dets, cloud) in enumerate(steps):
            if k == warmup:
                t0 = time.process_time()
            poses = est.step(frame, tracks, dets, cloud=cloud)
            for tid in sorted(poses.poses):
                p = poses.poses[tid]
                h.update(np.asarray([tid, int(p.state)], np.int64).tobytes())
                h.update(np.asarray(p.joints, np.float64).tobytes() + np.asarray(p.confidence, np.float64).tobytes())
        best = min(best, time.process_time() - t0)
        digest = h.hexdigest()[:16]
    timed = max(len(steps) - warmup, 1)
    return {"cpu_ms_per_frame": round(1000 * best / timed, 2), "frames": timed, "poses_sha256": digest}


def _parser() -> argparse.ArgumentParser:
    p = frame_parser(__doc__, "/tmp/OS16-base,.", 3, warmup_help="untimed frames at the start of each pass")
    p.add_argument("--passes", type=int, default=2, help="replays of the frames per run; the least CPU counts")
    return p


def main() -> int:
    args = _parser().parse_args()
    if args.record:
        record(Path(args.record.split(",")[0]), Path(args.record.split(",")[1]))
        return 0
    if args.replay:
        print(json.dumps(replay(Path(args.replay), args.passes, args.warmup)))
        return 0
    trees = args.trees.split(",")
    bad = missing_trees(trees)
    if len(trees) != 2 or bad or args.rounds < 1 or args.passes < 1 or args.warmup < 0:
        print(f"pose_stage_ab: --trees must name two source trees (not found: {', '.join(bad) or '-'}); "
              "--rounds and --passes at least 1, --warmup at least 0", file=sys.stderr)
        return 2
    frames = frames_file(args)
    steps = Path(f"/tmp/pose_stage_ab_{frames.stem}.steps.pkl")
    print(f"recording the pose steps of {trees[0]} on {frames}", file=sys.stderr)
    run_in_tree(__file__, trees[0], "--record", f"{frames},{steps}")
    rounds = []
    for r in range(args.rounds):
        row = {"load_avg_1m": os.getloadavg()[0]}
        order = (("old", trees[0]), ("new", trees[1]))
        for name, tree in order if r % 2 == 0 else order[::-1]:
            row[name] = json.loads(run_in_tree(__file__, tree, "--replay", str(steps), "--passes", str(args.passes),
                                          "--warmup", str(args.warmup)))
            print(f"round {r + 1} {name}: {row[name]}", file=sys.stderr)
        row["cpu_ratio"] = row["old"]["cpu_ms_per_frame"] / max(row["new"]["cpu_ms_per_frame"], 1e-9)
        row["same_poses"] = row["old"]["poses_sha256"] == row["new"]["poses_sha256"]
        rounds.append(row)
    ratios = sorted(r["cpu_ratio"] for r in rounds)
    summary = {"rig": args.rig, "players": args.players, "frames": args.frames, "trees": trees, "rounds": rounds,
               "median_cpu_ratio": ratios[len(ratios) // 2], "same_poses": all(r["same_poses"] for r in rounds)}
    print(json.dumps(summary, indent=2) if args.json else
          f"pose stage old/new CPU a frame: median {summary['median_cpu_ratio']:.3f}, same poses: {summary['same_poses']}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
