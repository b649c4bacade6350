"""Split boxes on players with arms spread: simulate, detect, count (issue I, the detection criterion).

    python scripts/arms_spread_splits.py --frames 100 --seed 5 --json

Simulates ``--frames`` frames (5 Hz, basketball-4, 10 players) with ``--body-motion poses:arms_out@1.0``
(every slow player spreads its arms: `perception.sim.pose_generator`, span up to the body's), runs the
geometric detector and, for every ground-truth player whose wrists are more than ``--min-span`` apart,
on the court (within 0.5 m of its lines; the detector's region of interest is the court + 1 m),
counts the detections nearer to it than to any other player whose centre falls inside its box footprint
grown by 0.3 m: 0 = missed, 1 = one box, 2+ = split. Prints progress on stderr and a one-line summary (``--json``: a JSON object).
"""

from __future__ import annotations

import argparse
import json
import sys
import time

import numpy as np


def count(frames: int, seed: int, min_span: float, spec: str) -> dict:
    from perception.detection import make_detector
    from perception.geometry.courts import get_court
    from perception.sim.simulator import SimConfig, Simulator
    from perception.skeleton import J

    sim = Simulator(SimConfig(players=10, seconds=frames / 5.0, seed=seed, rate_hz=5.0, render_images=False,
                              pose2d=False, body_motion=spec))
    court = get_court(sim.rig.court)
    det = make_detector("geometric", sim.rig, court)
    out = {"frames": 0, "spread_players": 0, "one_box": 0, "split": 0, "missed": 0, "max_span_m": 0.0}
    t0 = time.perf_counter()
    for i, (frame, gt) in enumerate(sim.frames()):
        boxes = det.step(frame).boxes.reshape(-1, 7)
        gxy = np.asarray(gt.boxes)[:, :2]
        nearest = np.argmin(np.linalg.norm(boxes[:, None, :2] - gxy[None], axis=2), axis=1) if len(gxy) else []
        for g, (box, jt) in enumerate(zip(gt.boxes, gt.joints, strict=True)):
            span = float(np.linalg.norm(jt[J["l_wrist"]] - jt[J["r_wrist"]]))
            if span < min_span or abs(box[0]) > court.half_length + 0.5 or abs(box[1]) > court.half_width + 0.5:
                continue  # not spread, or outside the detector's region of interest (court + 1 m)
            out["spread_players"] += 1
            out["max_span_m"] = max(out["max_span_m"], round(span, 3))
            c, s = np.cos(box[6]), np.sin(box[6])
            d = boxes[:, :2] - box[:2]
            u, v = d @ np.array([c, s]), d @ np.array([-s, c])
            n = int(((np.abs(u) <= box[3] / 2 + 0.3) & (np.abs(v) <= box[4] / 2 + 0.3) & (nearest == g)).sum())
            out["missed" if n == 0 else "one_box" if n == 1 else "split"] += 1
        out["frames"] = i + 1
        if (i + 1) % 20 == 0:
            print(f"arms spread: frame {i + 1}/{frames}, {out['spread_players']} spread players, "
                  f"{out['split']} split, {out['missed']} missed  {time.perf_counter() - t0:.0f} s", file=sys.stderr)
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--frames", type=int, default=100)
    ap.add_argument("--seed", type=int, default=5)
    ap.add_argument("--min-span", type=float, default=1.5, help="wrist-to-wrist distance that counts as spread (m)")
    ap.add_argument("--body-motion", default="poses:arms_out@1.0")
    ap.add_argument("--json", action="store_true")
    a = ap.parse_args()
    res = count(a.frames, a.seed, a.min_span, a.body_motion)
    res.update({"seed": a.seed, "min_span_m": a.min_span, "body_motion": a.body_motion})
    if a.json:
        print(json.dumps(res))
    print(f"arms spread: {res['spread_players']} player-frames with wrists > {a.min_span} m apart in {res['frames']} "
          f"frames: {res['one_box']} one box, {res['split']} split, {res['missed']} missed", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
