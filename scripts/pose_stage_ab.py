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

import hashlib
import pickle
import time
from pathlib import Path

from ab_common import replay_ab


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


def main() -> int:
    return replay_ab(__file__, __doc__, "/tmp/OS16-base,.", record, replay, name="pose_stage_ab", what="the pose steps", digest="poses_sha256",
                     same="same_poses")


if __name__ == "__main__":
    raise SystemExit(main())
