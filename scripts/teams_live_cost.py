"""What the live kit-colour teams cost a frame (``perception.analytics.teams_live``), for 10 and 25 tracks.

    python scripts/teams_live_cost.py [--players 10 25] [--frames 60] [--seed 2] [--json]

A procedural game is simulated on ``--rig`` (images at the demo's 0.25 scale) and its frames kept; the
tracks are the simulator's true boxes (one track per person, its 2D boxes and views from the truth:
visible >= 0.5), so the figure is the classifier's alone. Each mode then runs ``LiveTeams`` unthreaded over
the same frames and reports per frame the frame thread's part (``sample``: cutting the due crops) and the
worker's (``observe``: torso colours + ``TeamClassifier.observe``), as thread CPU ms (median, p90; the first
``--warmup`` frames left out). Modes: ``default`` (the config's sampling: each track every 3rd frame, one
view), ``every`` (every track every frame, one view), ``all`` (every track every frame, every unhidden
view: what the recorded evaluations feed the classifier).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from perception.argtypes import int_in  # noqa: E402
from perception.errors import CourtsideError  # noqa: E402
from perception.jsonout import dumps  # noqa: E402

MODES = {"default": {}, "every": {"sample_every": 1}, "all": {"sample_every": 1, "views": 64}}


def _frames(rig: str, players: int, frames: int, seed: int) -> list:
    """(frame, tracks, detections) of the simulated game's first ``frames`` frames, tracks from the truth."""
    from perception.sim import SimConfig, Simulator
    from perception.types import Detections, Track, Tracks, TrackStatus

    sim = Simulator(SimConfig(rig=rig, players=players, seconds=frames / 10.0 + 1.0, seed=seed, image_scale=0.25,
                              render_images=True, pose2d=False))
    out = []
    for k, (frame, gt) in enumerate(sim.frames()):
        if k >= frames:
            break
        cams = tuple(sorted(gt.boxes2d))
        b2 = np.stack([gt.boxes2d[c] for c in cams], axis=1)
        valid = np.stack([np.asarray(gt.visibility.get(c, np.ones(len(gt.player_ids)))) >= 0.5 for c in cams], axis=1)
        dets = Detections(frame.frame_id, frame.t_capture_us, np.asarray(gt.boxes), np.ones(len(gt.boxes)),
                          camera_ids=cams, boxes2d=b2, valid2d=valid)
        tracks = Tracks(frame.frame_id, frame.t_capture_us,
                        [Track(int(pid), np.asarray(gt.boxes[i]), np.zeros(3), TrackStatus.CONFIRMED,
                               detection_index=i) for i, pid in enumerate(gt.player_ids)])
        out.append((frame, tracks, dets))
        if (k + 1) % 20 == 0:
            print(f"simulated {k + 1} / {frames} frames ({players} people)", file=sys.stderr, flush=True)
    return out


def _cost(frames: list, mode: dict, warmup: int) -> dict:
    """Thread CPU ms a frame of ``sample`` and ``observe`` in one mode."""
    from perception.analytics.teams_live import LiveTeams
    from perception.analytics.teams_live_config import LiveTeamsConfig

    live = LiveTeams(LiveTeamsConfig(**mode), frames[0][0].rig, threaded=False)
    cut, obs = [], []
    for frame, tracks, dets in frames:
        t0 = time.thread_time()
        job = live.sample(frame, tracks, dets)
        t1 = time.thread_time()
        live.observe(job)
        cut.append((t1 - t0) * 1000.0)
        obs.append((time.thread_time() - t1) * 1000.0)
    cut, obs = np.array(cut[warmup:]), np.array(obs[warmup:])
    return {"sample_ms_median": round(float(np.median(cut)), 3), "sample_ms_p90": round(float(np.percentile(cut, 90)), 3),
            "observe_ms_median": round(float(np.median(obs)), 3), "observe_ms_p90": round(float(np.percentile(obs, 90)), 3),
            "total_ms_median": round(float(np.median(cut + obs)), 3),
            "crops_per_frame": round(live.counts["crops"] / len(frames), 2),
            "teams_known": sum(t >= 0 for t in live.classifier.teams().values())}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0], formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--players", type=int_in(1, 64), nargs="+", default=[10, 25], help="people per game (default 10 25)")
    ap.add_argument("--frames", type=int, default=60, help="frames per game (default 60)")
    ap.add_argument("--warmup", type=int, default=5, help="first frames left out of the figures (default 5)")
    ap.add_argument("--seed", type=int, default=2, help="simulation seed (default 2)")
    ap.add_argument("--rig", default="basketball-4", help="simulated rig (default basketball-4)")
    ap.add_argument("--json", action="store_true", help="print JSON")
    args = ap.parse_args(argv)
    if args.frames <= args.warmup:
        print(f"teams_live_cost: --frames must exceed --warmup ({args.warmup}), got {args.frames}", file=sys.stderr)
        return 2
    rows = []
    for players in args.players:
        try:
            frames = _frames(args.rig, players, args.frames, args.seed)
        except CourtsideError as exc:  # a bad --players or --rig: one line
            print(f"teams_live_cost: {exc}", file=sys.stderr)
            return 2
        for name, mode in MODES.items():
            rows.append({"players": players, "mode": name, **_cost(frames, mode, args.warmup)})
            print(f"{players} people, {name}: {rows[-1]}", file=sys.stderr, flush=True)
    if args.json:
        print(dumps({"rig": args.rig, "seed": args.seed, "frames": args.frames, "rows": rows}))
    else:
        for r in rows:
            print(f"{r['players']:3d} people {r['mode']:8s} sample {r['sample_ms_median']:.2f} ms, observe "
                  f"{r['observe_ms_median']:.2f} ms (p90 {r['observe_ms_p90']:.2f}), {r['crops_per_frame']} crops a frame")
    return 0


if __name__ == "__main__":
    sys.exit(main())
