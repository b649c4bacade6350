"""How well a football rig covers the pitch, its edges and the run-off (the figures of docs/bench/history/simulate.md).

    python scripts/rig_coverage.py estimate soccer-8 soccer-16          # fast, no occlusion (~20 s per rig)
    python scripts/rig_coverage.py probe soccer-16 --out /tmp/p16.json  # full scanner + detector (minutes)

``estimate``: every Mid-40 ray of two 0.1 s frames is followed through the height band of a standing player
(0.1-1.8 m); the number of rays crossing each 0.5 m ground cell, times 0.48 (fitted against ``probe`` on
soccer-8: correlation 0.96), estimates the returns a player standing there gets, all nodes together.
``probe``: one standing player at each point of a grid along the touchline and the goal line of one quadrant
(the presets are mirror-symmetric), 4 m inside to 3.5 m outside; the simulated scan (``MidScanner``) counts
the returns on the player per node, and the geometric detector is run on the frame (found: a box, inside or in
the outer band, within 0.7 m). Regions: inside (> 2 m in), strip (the inner 2 m), line (0-1 m out), band
(1-4 m out).
"""

from __future__ import annotations

import argparse
import json
import sys

import numpy as np

from perception.geometry.courts import get_court
from perception.progress import progress
from perception.sim.lidar import rosette_directions
from perception.sim.rig import load_rig, unit_rotations

CELL, X0, Y0, NX, NY = 0.5, -60.0, -42.0, 240, 168
RAYS_TO_POINTS = 0.48


def estimate(rig, frames: int = 2, band: tuple[float, float] = (0.1, 1.8)) -> np.ndarray:
    """Estimated returns on a standing player per 0.5 m cell, (NX, NY), all nodes together."""
    grid = np.zeros(NX * NY)
    rng = np.random.default_rng(0)
    for node in rig.nodes:
        rots = np.einsum("ij,ujk->uik", node.rotation, unit_rotations(node.units))
        o = node.translation
        for f in range(frames):
            for rot in rots:
                d = rosette_directions(f * 10_000, 10_000, rng.uniform(0, 2 * np.pi)) @ rot.T
                d = d[d[:, 2] < -1e-6]
                t0 = np.maximum((band[1] - o[2]) / d[:, 2], 0.0)
                t1 = np.minimum((band[0] - o[2]) / d[:, 2], 120.0)
                ok = t1 > t0
                d, t0, t1 = d[ok], t0[ok], t1[ok]
                n = np.ceil((t1 - t0) * np.hypot(d[:, 0], d[:, 1]) / 0.15).astype(int) + 1
                ray = np.repeat(np.arange(len(d)), n)
                s = (np.arange(n.sum()) - np.repeat(np.cumsum(n) - n, n)) / np.maximum(np.repeat(n - 1, n), 1)
                t = np.repeat(t0, n) + s * np.repeat(t1 - t0, n)
                ix = ((o[0] + t * d[ray, 0] - X0) / CELL).astype(int)
                iy = ((o[1] + t * d[ray, 1] - Y0) / CELL).astype(int)
                ok = (ix >= 0) & (ix < NX) & (iy >= 0) & (iy < NY)
                cells = np.unique(ray[ok] * (NX * NY) + ix[ok] * NY + iy[ok]) % (NX * NY)
                np.add.at(grid, cells, 1)
    return (grid / frames * RAYS_TO_POINTS).reshape(NX, NY)


def regions(hl: float, hw: float) -> dict[str, np.ndarray]:
    """Masks (NX, NY) of the cells: core (> 2 m inside), strip (inner 2 m), band (1-4 m outside)."""
    x = np.abs(X0 + (np.arange(NX) + 0.5) * CELL)[:, None]
    y = np.abs(Y0 + (np.arange(NY) + 0.5) * CELL)[None, :]
    inside = (x <= hl) & (y <= hw)
    core = (x <= hl - 2) & (y <= hw - 2)
    return {"core": core, "strip": inside & ~core,
            "band": ~((x <= hl + 1) & (y <= hw + 1)) & (x <= hl + 4) & (y <= hw + 4)}


def run_estimate(specs: list[str]) -> dict:
    out = {}
    for spec in specs:
        rig = load_rig(spec)
        court = get_court(rig.court)
        g = estimate(rig)
        out[spec] = {}
        for name, m in regions(court.half_length, court.half_width).items():
            v = g[m]
            out[spec][name] = {"median": round(float(np.median(v)), 1), "p10": round(float(np.percentile(v, 10)), 1),
                               "pct_below_25": round(float(np.mean(v < 25) * 100), 1)}
        print(spec, json.dumps(out[spec]), file=sys.stderr)
    return out


def run_probe(spec: str, out_path: str) -> dict:
    from perception.detection.geometric import GeometricDetector
    from perception.sim.bodies import BodyAnimator, body_capsules, make_profiles
    from perception.sim.lidar import BodyVolumes, MidScanner
    from perception.sim.motion import ACTION_STAND, MotionState, PlayerInfo
    from perception.types import SensorFrame

    rig = load_rig(spec)
    court = get_court(rig.court)
    scanner, det = MidScanner(rig.nodes, court, seed=5), GeometricDetector(rig, court)
    prof = make_profiles([PlayerInfo(1, 0, 7)], 3, court=rig.court)
    anim = BodyAnimator(prof, 3)
    hl, hw, offs = court.half_length, court.half_width, (-4.0, -2.0, -1.0, 0.0, 1.0, 2.0, 3.5)
    pos = [(x, hw + o) for x in np.arange(0, hl + 4.01, 3.0) for o in offs]
    pos += [(hl + o, y) for y in np.arange(0, hw + 0.01, 3.0) for o in offs]
    rows = []
    bar = progress(total=len(pos), desc=spec, unit="spot")
    for k, p in enumerate(np.array(pos)):
        st = MotionState(0.0, np.array([1]), p[None], np.zeros((1, 2)), np.array([np.arctan2(-p[1], -p[0])]),
                         np.ones(1, bool), np.array([ACTION_STAND]))
        clouds, labels = scanner.scan(k, BodyVolumes.from_capsules(body_capsules(prof, anim.step(st, 0.0))))
        pts = {n.node_id: int((labels[n.node_id] == 1).sum()) for n in rig.nodes}
        upper = sum(int(((n.to_court(clouds[n.node_id])[:, 2] >= 0.9) & (labels[n.node_id] == 1)).sum())
                    for n in rig.nodes)
        d = det.step(SensorFrame(frame_id=k, t_capture_us=k * 100_000, clouds=clouds, images={}, rig=rig))
        boxes = np.concatenate([d.boxes[:, :2], d.outside_boxes[:, :2]])
        found = bool(len(boxes) and np.hypot(*(boxes - p).T).min() < 0.7)
        off = max(abs(p[0]) - hl, abs(p[1]) - hw)
        region = "inside" if off < -2 else "strip" if off <= 0 else "line" if off <= 1 else "band"
        rows.append({"x": float(p[0]), "y": float(p[1]), "region": region, "points": pts,
                     "total": sum(pts.values()), "upper": upper, "found": found})
        bar.update(1)
    bar.close()
    with open(out_path, "w") as fh:
        json.dump(rows, fh)
    summary = {}
    for region in ("inside", "strip", "line", "band"):
        rs = [r for r in rows if r["region"] == region]
        tot = np.array([r["total"] for r in rs])
        summary[region] = {"positions": len(rs), "points_median": float(np.median(tot)),
                           "points_p10": float(np.percentile(tot, 10)),
                           "pct_below_25": round(float(np.mean(tot < 25) * 100), 1),
                           "found_pct": round(float(np.mean([r["found"] for r in rs]) * 100), 1)}
    return {spec: summary}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    e = sub.add_parser("estimate", help="fast ray-cell estimate per rig")
    e.add_argument("rigs", nargs="+")
    p = sub.add_parser("probe", help="one standing player per edge position: scan + detector")
    p.add_argument("rig")
    p.add_argument("--out", required=True, help="per-position JSON rows")
    args = ap.parse_args()
    result = run_estimate(args.rigs) if args.cmd == "estimate" else run_probe(args.rig, args.out)
    print(json.dumps(result, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
