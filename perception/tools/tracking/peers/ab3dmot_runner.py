"""Run pure-ab-3d-mot (AB3DMOT) on detections in KITTI camera coordinates: a standalone script.

Runs under its own virtualenv (pure-ab-3d-mot pins numpy <= 2.3.4) and imports nothing of Courtside:

    .venv-ab3d/bin/python ab3dmot_runner.py IN.npz OUT.npz [REPEATS]

IN holds ``frames`` (F,) int, ``counts`` (F,) int and ``dets`` (sum counts, 7) ``[h, w, l, x, y, z, ry]``
(KITTI camera frame: x right, y down, z forward; location = bottom centre) plus ``scores``.
OUT holds ``counts`` (F,), ``boxes`` (sum, 7) in the same KITTI format, ``ids`` (sum,) and ``step_s`` (F,)
and ``cpu_s`` (process CPU time) seconds spent in ``Ab3DMot.track`` per frame (the
fastest of REPEATS runs of the sequence; the outputs are those of the first run).
"""

import sys
import time

import numpy as np


def main(argv):
    from pure_ab_3d_mot.tracker import Ab3DMot

    data = np.load(argv[1])
    repeats = int(argv[3]) if len(argv) > 3 else 1
    counts, dets, scores = data["counts"], data["dets"], data["scores"]
    step_s = np.full(len(counts), np.inf)
    cpu_s = np.full(len(counts), np.inf)
    for rep in range(repeats):  # the outputs of the first run; per frame the fastest of the runs
        tracker = Ab3DMot()
        out_counts, out_boxes, out_ids = [], [], []
        start = 0
        for f, n in enumerate(counts):
            d = dets[start:start + n]
            info = np.c_[np.zeros((n, 1)), scores[start:start + n]]
            start += n
            t0, c0 = time.perf_counter(), time.process_time()
            res = tracker.track({"dets": d, "info": info})[0]
            step_s[f] = min(step_s[f], time.perf_counter() - t0)
            cpu_s[f] = min(cpu_s[f], time.process_time() - c0)
            out_counts.append(len(res))
            out_boxes.append(res[:, :7].reshape(-1, 7))
            out_ids.append(res[:, 7].astype(np.int64))
        if rep == 0:
            first = (out_counts, out_boxes, out_ids)
    out_counts, out_boxes, out_ids = first
    np.savez(argv[2], counts=np.array(out_counts, dtype=np.int64),
             boxes=np.concatenate(out_boxes) if out_boxes else np.zeros((0, 7)),
             ids=np.concatenate(out_ids) if out_ids else np.zeros(0, np.int64), step_s=step_s, cpu_s=cpu_s)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
