"""How many identities the perception loop's tracks become over a simulated game (the demo's setting).

    python -m perception.tools.identity.measure --players 10 --seconds 600 --seed 1 --json

The simulator (``basketball-4``, procedural, the demo's defaults), the geometric detector and our tracker
(with its camera-appearance term, as in ``perception.pipeline``) run frame by frame; the identity layer maps
the tracks to identities with the roster size of the team sheet (the number of simulated players), gated by
the kit-colour teams (``perception.analytics.teams``) when there are images. Every
``--every`` simulated seconds it reports track ids, identities and how pure they are against the
simulator's ground truth (frames of each identity on its main person).
"""

from __future__ import annotations

import argparse
import json
import sys
import time

import numpy as np
from scipy.optimize import linear_sum_assignment

from perception.analytics.teams import TeamClassifier
from perception.analytics.teams_eval import frame_colours
from perception.identity.layer import IdentityConfig, IdentityLayer

__all__ = ["measure", "main"]


def _colours(tracks, dets, frame) -> dict[int, list[np.ndarray]]:
    """track id -> the torso colours of its detection's crops this frame."""
    from perception.tracking.appearance import detection_crops

    _, _, crops = detection_crops(dets, frame)
    return frame_colours(tracks, crops)


def _count(counts: dict, ids: dict[int, int], tracks, gt, match_m: float = 1.0) -> None:
    obs = [(ids[t.track_id], t.box[:2]) for t in tracks.tracks if t.track_id in ids]
    if not obs or len(gt.player_ids) == 0:
        return
    d = np.linalg.norm(np.array([o[1] for o in obs])[:, None] - np.asarray(gt.boxes)[None, :, :2], axis=2)
    for r, c in zip(*linear_sum_assignment(np.where(d <= match_m, d, 1e6)), strict=True):
        if d[r, c] <= match_m:
            per = counts.setdefault(obs[r][0], {})
            per[int(gt.player_ids[c])] = per.get(int(gt.player_ids[c]), 0) + 1


def _purity(counts: dict) -> float | None:
    total = sum(sum(p.values()) for p in counts.values())
    return round(sum(max(p.values()) for p in counts.values()) / total, 4) if total else None


def _report(t_s: float, layer: IdentityLayer, counts: dict, track_counts: dict, wall: float) -> dict:
    people = {max(p.items(), key=lambda kv: kv[1])[0] for p in counts.values()}
    return {"t_s": round(t_s, 1), "track_ids": len(layer.mapping()), "identities": layer.count,
            "people_covered": len(people), "identity_purity": _purity(counts), "track_purity": _purity(track_counts),
            "wall_s": round(wall, 1)}


def measure(players: int = 10, seconds: float = 600.0, seed: int = 1, images: bool = True, every_s: float = 60.0,
            progress=None) -> list[dict]:
    """Reports (dicts) every ``every_s`` simulated seconds and at the end."""
    from perception.detection import make_detector
    from perception.sim import SimConfig, Simulator
    from perception.tracking.config import TrackingConfig
    from perception.tracking.tracker import Tracker

    sim = Simulator(SimConfig(rig="basketball-4", players=players, seconds=seconds, seed=seed, image_scale=0.25,
                              render_images=images, pose2d=False))
    detector = make_detector("geometric", sim.rig, sim.court)
    tracker = Tracker(TrackingConfig(encoder="histogram" if images else "none"), sim.rig, sim.court)
    layer = IdentityLayer(IdentityConfig(roster_size=players))
    counts: dict[int, dict[int, int]] = {}
    track_counts: dict[int, dict[int, int]] = {}
    teams = TeamClassifier() if images else None
    reports, t0, next_s = [], time.perf_counter(), every_s
    for k, (frame, gt) in enumerate(sim.frames()):
        dets = detector.step(frame)
        tracks = tracker.step(dets, frame if images else None)
        t_s = (k + 1) / sim.rig.rate_hz
        team_of = teams.observe(_colours(tracks, dets, frame)) if teams is not None else {}
        _count(counts, layer.step_tracks(t_s, tracks, team_of), tracks, gt)
        _count(track_counts, {t.track_id: t.track_id for t in tracks.tracks}, tracks, gt)
        if t_s >= next_s - 1e-9:
            reports.append(_report(t_s, layer, counts, track_counts, time.perf_counter() - t0))
            next_s += every_s
            if progress:
                progress(json.dumps(reports[-1]))
    if not reports or reports[-1]["t_s"] < t_s:
        reports.append(_report(t_s, layer, counts, track_counts, time.perf_counter() - t0))
    return reports


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--players", type=int, default=10, help="simulated players (default 10, as the demo)")
    ap.add_argument("--seconds", type=float, default=600.0, help="simulated seconds (default 600)")
    ap.add_argument("--seed", type=int, default=1, help="simulation seed (default 1, as the demo)")
    ap.add_argument("--no-images", action="store_true", help="no camera images: the tracker on geometry alone")
    ap.add_argument("--every", type=float, default=60.0, help="report every this many simulated seconds")
    ap.add_argument("--json", action="store_true", help="print the reports as JSON")
    args = ap.parse_args(argv)
    if args.players < 1 or not args.seconds > 0 or not args.every > 0:
        print("measure: error: --players >= 1, --seconds > 0 and --every > 0 are required", file=sys.stderr)
        return 2
    reports = measure(args.players, args.seconds, args.seed, not args.no_images, args.every,
                      lambda m: print(m, file=sys.stderr, flush=True))
    print(json.dumps(reports, indent=1) if args.json else "\n".join(json.dumps(r) for r in reports))
    return 0


if __name__ == "__main__":
    sys.exit(main())
