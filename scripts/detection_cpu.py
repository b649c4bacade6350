"""CPU time a frame of the geometric detector and of the tracker on a pickle of `scripts/pipeline_ab.py`'s
frames, with SHA-256 digests of their outputs (to check that two source trees give the same detections).

    PYTHONPATH=/tmp/OL-base python scripts/detection_cpu.py /tmp/pipeline_ab_soccer-16_22_30_11.pkl --reps 3
    PYTHONPATH=. python scripts/detection_cpu.py /tmp/pipeline_ab_soccer-16_22_30_11.pkl --reps 3

Detection runs ``--reps`` times over every frame after three untimed ones (the figure is the least CPU ms a
frame of the passes, one torch / BLAS thread); the tracker then runs once over the last pass's detections.
The digests cover the detections' boxes, scores, 2D boxes, view flags and outside boxes, and each track's id
and box.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import pickle
import sys
import time
from pathlib import Path


def _detections_digest(dets: list) -> str:
    import numpy as np

    h = hashlib.sha256()
    for d in dets:
        for a in (d.boxes, d.scores, d.boxes2d, d.valid2d, d.outside_boxes):
            h.update(np.ascontiguousarray(a).tobytes())
    return h.hexdigest()


def measure(path: Path, reps: int) -> dict:
    """Detection and tracking CPU ms a frame and the outputs' digests on the pickled frames."""
    import numpy as np
    import torch

    from perception.config import CourtsideConfig
    from perception.detection import make_detector
    from perception.tracking.tracker import Tracker

    torch.set_num_threads(1)
    data = pickle.loads(path.read_bytes())
    frames = [f for f, _gt in data["pairs"]]
    cfg = CourtsideConfig()
    det = make_detector("geometric", data["rig"], data["court"], cfg.detection, None, device="cpu")
    for f in frames[:3]:
        det.step(f)
    best, dets = float("inf"), []
    for _ in range(reps):
        c0 = time.process_time()
        dets = [det.step(f) for f in frames]
        best = min(best, 1000 * (time.process_time() - c0) / len(frames))
    tracker = Tracker(cfg.tracking, data["rig"], data["court"], device="cpu")
    h = hashlib.sha256()
    c0 = time.process_time()
    for f, d in zip(frames, dets, strict=True):
        for t in tracker.step(d, f).tracks:
            h.update(np.asarray(t.box).tobytes())
            h.update(str(t.track_id).encode())
    tracking = 1000 * (time.process_time() - c0) / len(frames)
    return {"frames": len(frames), "detection_cpu_ms": round(best, 2), "tracking_cpu_ms": round(tracking, 2),
            "detections_sha256": _detections_digest(dets), "tracks_sha256": h.hexdigest()}


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("frames", help="a pickle written by scripts/pipeline_ab.py (/tmp/pipeline_ab_*.pkl)")
    p.add_argument("--reps", type=int, default=3, help="detection passes over the frames (default 3)")
    p.add_argument("--json", action="store_true", help="print the result as JSON")
    args = p.parse_args()
    path = Path(args.frames)
    if not path.is_file():
        print(f"detection_cpu: frames file '{path}' not found (write one with scripts/pipeline_ab.py)", file=sys.stderr)
        return 2
    if args.reps < 1:
        print(f"detection_cpu: --reps must be >= 1, got {args.reps}", file=sys.stderr)
        return 2
    try:
        res = measure(path, args.reps)
    except (pickle.UnpicklingError, KeyError, EOFError) as exc:
        print(f"detection_cpu: '{path}' is not a pipeline_ab frames file ({type(exc).__name__})", file=sys.stderr)
        return 2
    if args.json:
        print(json.dumps(res, indent=2))
    else:
        print(f"detection {res['detection_cpu_ms']} CPU ms/frame, tracking {res['tracking_cpu_ms']} CPU ms/frame, "
              f"detections {res['detections_sha256'][:16]}, tracks {res['tracks_sha256'][:16]}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
