"""Identities over a long simulated game, simulated in pieces: the demo's 10-minute question offline.

    python -m perception.tools.identity.long_game precompute --dir DIR --from 0 --to 200
    python -m perception.tools.identity.long_game precompute --dir DIR --from 200 --to 400   # any order
    python -m perception.tools.identity.long_game precompute --dir DIR --from 400 --to 600
    python -m perception.tools.identity.long_game measure --dir DIR --every 60 --json

``precompute`` simulates one stretch of the demo's game (``basketball-4``, procedural, 10 players, seed 1,
images at 0.25 scale, no 2D poses: the pose stage does not feed the tracker or the identities), runs the
geometric detector and the histogram appearance encoder, and keeps per frame the detections (with their
features), each detection's torso colours (``perception.analytics.teams.torso_colour``) and the ground
truth in ``DIR/piece_<from>.pkl`` (a frame from ``Simulator.frames(start)`` is the one a run from 0 yields).
``measure`` runs our tracker over the pieces in order (the demo's ``TrackingConfig``: appearance on,
``roster_size`` = the players) and three identity layers on its tracks — as the demo runs it (``plain``:
no kit teams, the appearance galleries on the tracker's ``Tracks.features``), with the kit-colour teams
(``kit_teams``) and without the galleries (``no_appearance``: position, reach and the roster cap only) — and reports every ``--every`` simulated seconds the track ids, identities,
people covered and purity (``perception.tools.identity.measure``; cumulative), and the purity, people
covered and each identity's main person over the frames since the last report (``window_*``).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import pickle
import sys
import time
from pathlib import Path

import numpy as np

from perception.tools.identity.measure import _count, _purity, _report

__all__ = ["precompute", "measure_pieces", "main"]

_RATE_HZ = 10.0


def _sim_config(players: int, seconds: float, seed: int):
    from perception.sim import SimConfig

    return SimConfig(rig="basketball-4", players=players, seconds=seconds, seed=seed, image_scale=0.25,
                     render_images=True, pose2d=False)


def precompute(out_dir: str, start_s: float, end_s: float, players: int = 10, seconds: float = 600.0,
               seed: int = 1, progress=None) -> Path:
    """Simulate, detect and encode frames [start_s, end_s) of the game; returns the piece's path."""
    from perception.analytics.teams import torso_colour
    from perception.detection import make_detector
    from perception.sim import Simulator
    from perception.tools.tracking.benchmark import make_encoder
    from perception.tracking.appearance import detection_crops, encode_crops

    sim = Simulator(_sim_config(players, seconds, seed))
    detector = make_detector("geometric", sim.rig, sim.court)
    enc = make_encoder("histogram")
    first, last = int(round(start_s * _RATE_HZ)), min(int(round(end_s * _RATE_HZ)), sim.n_frames)
    frames, t0 = [], time.perf_counter()
    for frame, gt in sim.frames(start=first):
        if frame.frame_id >= last:
            break
        det = detector.step(frame)
        cams, valid, crops = detection_crops(det, frame)
        det = dataclasses.replace(det, camera_ids=cams, valid2d=valid, features=encode_crops(len(det), len(cams),
                                                                                             crops, enc))
        colours: dict[int, list[np.ndarray]] = {}
        for r, _c, crop in crops:
            col = torso_colour(crop)
            if col is not None:
                colours.setdefault(int(r), []).append(col)
        frames.append((det, colours, (np.asarray(gt.player_ids), np.asarray(gt.boxes), np.asarray(gt.teams))))
        if progress and len(frames) % 500 == 0:
            progress(f"piece {start_s:g}-{end_s:g} s: {len(frames)} frames, {time.perf_counter() - t0:.0f} s")
    path = Path(out_dir) / f"piece_{first:06d}.pkl"
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path.with_suffix(".tmp"), "wb") as fh:
        pickle.dump({"players": players, "seconds": seconds, "seed": seed, "rig": sim.rig, "court": sim.court,
                     "first": first, "frames": frames}, fh, protocol=pickle.HIGHEST_PROTOCOL)
    path.with_suffix(".tmp").replace(path)
    return path


def _pieces(in_dir: str) -> list[dict]:
    """The pieces in order; one line naming the gap when they do not join up."""
    from perception.errors import DataSourceError

    pieces = []
    for path in sorted(Path(in_dir).glob("piece_*.pkl")):
        with open(path, "rb") as fh:
            pieces.append(pickle.load(fh))
    if not pieces:
        raise DataSourceError(in_dir, "no piece_*.pkl files (run precompute first)")
    nxt = 0
    for p in pieces:
        if p["first"] != nxt or (p["players"], p["seed"]) != (pieces[0]["players"], pieces[0]["seed"]):
            raise DataSourceError(in_dir, f"the pieces do not join up: expected frame {nxt}, a piece starts "
                                          f"at {p['first']} (or another game's players / seed)")
        nxt = p["first"] + len(p["frames"])
    return pieces


class _Gt:
    def __init__(self, ids, boxes):
        self.player_ids, self.boxes = ids, boxes


def measure_pieces(in_dir: str, every_s: float = 60.0, progress=None) -> list[dict]:
    """Reports every ``every_s`` simulated seconds: the demo's identities (``plain``), with kit teams and
    without the appearance galleries."""
    from perception.analytics.teams import TeamClassifier
    from perception.identity import IdentityConfig, IdentityLayer
    from perception.tracking.config import TrackingConfig
    from perception.tracking.tracker import Tracker
    from perception.types import OBSERVED_STATUSES

    pieces = _pieces(in_dir)
    players = pieces[0]["players"]
    tracker = Tracker(TrackingConfig(encoder="histogram", roster_size=players), pieces[0]["rig"], pieces[0]["court"])
    layers = {"plain": IdentityLayer(IdentityConfig(roster_size=players)),
              "kit_teams": IdentityLayer(IdentityConfig(roster_size=players)),
              "no_appearance": IdentityLayer(IdentityConfig(roster_size=players, appearance=False))}
    counts: dict[str, dict] = {k: {} for k in (*layers, "tracks")}
    window: dict[str, dict] = {k: {} for k in counts}  # the same since the last report
    teams, reports, t0, next_s, t_s = TeamClassifier(), [], time.perf_counter(), every_s, 0.0
    observed = OBSERVED_STATUSES
    for k, (det, colours, (ids, boxes, _teams)) in enumerate(f for p in pieces for f in p["frames"]):
        tracks = tracker.step(det, None)
        t_s = (k + 1) / _RATE_HZ
        team_of = teams.observe({int(t.track_id): colours.get(int(t.detection_index), []) for t in tracks.tracks
                                 if t.status in observed and t.time_since_update == 0})
        gt = _Gt(ids, boxes)
        for name, layer in layers.items():
            ids = layer.step_tracks(t_s, tracks, team_of if name == "kit_teams" else None)
            _count(counts[name], ids, tracks, gt)
            _count(window[name], ids, tracks, gt)
        _count(counts["tracks"], {t.track_id: t.track_id for t in tracks.tracks}, tracks, gt)
        _count(window["tracks"], {t.track_id: t.track_id for t in tracks.tracks}, tracks, gt)
        if t_s >= next_s - 1e-9:
            reports.append(_both(t_s, layers, counts, time.perf_counter() - t0, window))
            window = {k: {} for k in counts}
            next_s += every_s
            if progress:
                progress(json.dumps(reports[-1]))
    if not reports or reports[-1]["t_s"] < t_s:
        reports.append(_both(t_s, layers, counts, time.perf_counter() - t0, window))
    return reports


def _main_people(counts: dict) -> dict[int, int]:
    """identity -> the person it spent most frames on."""
    return {ident: max(per.items(), key=lambda kv: kv[1])[0] for ident, per in counts.items() if per}


def _both(t_s: float, layers: dict, counts: dict, wall: float, window: dict) -> dict:
    """One report: per layer the cumulative figures (``perception.tools.identity.measure``) and those of the
    frames since the last report (``window_*``: purity, people covered, the identity -> main person map)."""
    out = {}
    for name, layer in layers.items():
        rep = _report(t_s, layer, counts[name], counts["tracks"], wall)
        out.update({"t_s": rep.pop("t_s"), "wall_s": rep.pop("wall_s"), "track_ids": rep.pop("track_ids"),
                    "track_purity": rep.pop("track_purity"), "window_track_purity": _purity(window["tracks"])})
        main = _main_people(window[name])
        rep.update({"window_purity": _purity(window[name]), "window_people_covered": len(set(main.values())),
                    "window_main_person": {str(k): v for k, v in sorted(main.items())}})
        out[name] = rep
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    pre = sub.add_parser("precompute", help="simulate, detect and encode one stretch of the game")
    pre.add_argument("--dir", required=True, help="folder of the pieces")
    pre.add_argument("--from", dest="start", type=float, required=True, help="first simulated second")
    pre.add_argument("--to", dest="end", type=float, required=True, help="simulated second to stop before")
    pre.add_argument("--players", type=int, default=10, help="players (default 10, as the demo)")
    pre.add_argument("--seconds", type=float, default=600.0, help="the whole game's length (default 600)")
    pre.add_argument("--seed", type=int, default=1, help="simulation seed (default 1, as the demo)")
    mea = sub.add_parser("measure", help="track and identify over the pieces, in order")
    mea.add_argument("--dir", required=True, help="folder of the pieces")
    mea.add_argument("--every", type=float, default=60.0, help="report every this many simulated seconds")
    for p in (pre, mea):
        p.add_argument("--json", action="store_true", help="print the result as JSON")
    args = ap.parse_args(argv)
    say = lambda m: print(m, file=sys.stderr, flush=True)  # noqa: E731
    from perception.errors import CourtsideError

    try:
        if args.cmd == "precompute":
            if not (0 <= args.start < args.end) or args.players < 1:
                print("long_game: error: 0 <= --from < --to and --players >= 1 are required", file=sys.stderr)
                return 2
            path = precompute(args.dir, args.start, args.end, args.players, args.seconds, args.seed, say)
            print(json.dumps({"piece": str(path)}) if args.json else path)
            return 0
        if not args.every > 0:
            print("long_game: error: --every must be > 0", file=sys.stderr)
            return 2
        reports = measure_pieces(args.dir, args.every, say)
    except CourtsideError as exc:
        print(f"long_game: error: {exc}", file=sys.stderr)
        return 2
    print(json.dumps(reports, indent=1) if args.json else "\n".join(json.dumps(r) for r in reports))
    return 0


if __name__ == "__main__":
    sys.exit(main())
