"""Digest of the tracker's output on cached sequences, to check that a change leaves tracking unchanged.

Runs the tracker (``3d`` and ``full`` ablations) over every ``courtside eval tracking --cache DIR`` entry
and prints, per sequence and ablation, a SHA-1 of every frame's tracks (ids, boxes rounded to 1e-12 m,
states), gap fills and merges. Run it on two checkouts and compare the lines::

    PYTHONPATH=/path/to/old python scripts/tracker_digest.py /tmp/cs_cache3 > old.txt
    PYTHONPATH=/path/to/new python scripts/tracker_digest.py /tmp/cs_cache3 > new.txt
    diff old.txt new.txt && echo identical
"""

from __future__ import annotations

import argparse
import hashlib
import pickle
import sys
from pathlib import Path

import numpy as np

from perception.tracking.config import ablation_config
from perception.tracking.tracker import Tracker


def digest(run, ablation: str) -> str:
    """SHA-1 of the tracker's whole output on one cached sequence."""
    h = hashlib.sha1()
    tracker = Tracker(ablation_config(ablation), run.rig, run.court)
    for det in run.detections:
        out = tracker.step(det)
        for t in out.tracks:
            h.update(repr((t.track_id, np.round(t.box, 12).tolist(), int(t.status))).encode())
        for k in sorted(out.gap_fills):
            h.update(repr((k, np.round(out.gap_fills[k], 12).tolist())).encode())
        h.update(repr(sorted(out.merged.items())).encode())
    return h.hexdigest()


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("cache", help="a courtside eval tracking --cache directory")
    ap.add_argument("--ablation", default="3d,full", help="comma list of ablations (default 3d,full)")
    args = ap.parse_args(argv)
    files = sorted(Path(args.cache).glob("*.pkl"))
    if not files:
        print(f"tracker_digest: no cached sequences (*.pkl) in {args.cache}", file=sys.stderr)
        return 1
    for i, f in enumerate(files):
        with open(f, "rb") as fh:
            run = pickle.load(fh)
        for ab in args.ablation.split(","):
            print(f"{f.name} {ab} {digest(run, ab)} {run.name}", flush=True)
        print(f"tracker_digest: {i + 1}/{len(files)} {run.name}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
