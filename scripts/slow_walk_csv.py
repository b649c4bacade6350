"""Slow random walks on a court as a ``csv:FILE`` motion source (``courtside simulate --motion csv:FILE``).

Every person stays under 1.5 m/s, the speed below which the simulator's bodies play motion clips
(``--body-motion cmu:test@1.0``): with it every simulated player shows the clips, none the gait model.

    python scripts/slow_walk_csv.py --players 10 --seconds 20 --seed 83 --out /tmp/slow83.csv

Each person heads for random points of the court (inside 1 m of the lines) at 0.2-1.2 m/s and pauses
0-3 s at each; samples at 10 Hz. Prints a JSON summary.
"""

from __future__ import annotations

import argparse
import csv
import json
import sys
from pathlib import Path

import numpy as np

from perception.geometry.courts import get_court


def walk(rng: np.random.Generator, half: np.ndarray, seconds: float, dt: float) -> np.ndarray:
    """(T, 2) positions of one person."""
    pos = rng.uniform(-half, half)
    goal, speed, pause = rng.uniform(-half, half), rng.uniform(0.2, 1.2), 0.0
    out = []
    for _ in range(int(round(seconds / dt)) + 1):
        out.append(pos.copy())
        if pause > 0:
            pause -= dt
            continue
        step = goal - pos
        dist = float(np.linalg.norm(step))
        if dist <= speed * dt:
            pos = goal
            goal, speed, pause = rng.uniform(-half, half), rng.uniform(0.2, 1.2), rng.uniform(0.0, 3.0)
        else:
            pos = pos + step / dist * speed * dt
    return np.array(out)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--players", type=int, default=10)
    ap.add_argument("--seconds", type=float, default=20.0)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--court", default="basketball")
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument("--json", action="store_true", help="(the summary is always JSON)")
    a = ap.parse_args(argv)
    court = get_court(a.court)
    half = np.array([court.length / 2 - 1.0, court.width / 2 - 1.0])
    rng = np.random.default_rng(a.seed)
    dt = 0.1
    a.out.parent.mkdir(parents=True, exist_ok=True)
    top = 0.0
    with a.out.open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["t", "player_id", "x", "y", "team"])
        for pid in range(1, a.players + 1):
            xy = walk(rng, half, a.seconds, dt)
            top = max(top, float(np.linalg.norm(np.diff(xy, axis=0), axis=1).max() / dt))
            for k, (x, y) in enumerate(xy):
                w.writerow([f"{k * dt:.2f}", pid, f"{x:.3f}", f"{y:.3f}", pid % 2])
    print(json.dumps({"out": str(a.out), "players": a.players, "seconds": a.seconds, "max_speed_mps": round(top, 3)}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
