"""``courtside bench motion``: cost of the motion source, the body animator and the capsules per frame.

    courtside bench motion --players 10 --frames 600 --json
    courtside bench motion --game-seeds 20 --json      # realism statistics of the procedural game

Measures, for a motion source at 10 Hz: the source's set-up time, then per frame the time of
``state(t)``, ``BodyAnimator.step`` and ``body_capsules`` (median and mean over the frames, ms). The
procedural source simulates its whole duration when it is created: ``setup_per_frame_ms`` is that
set-up spread over the frames; ``cpu_ms_per_frame`` is the process CPU time of the timed loop per
frame (less disturbed than wall time when the machine is shared).
"""

from __future__ import annotations

import argparse
import json
import sys
import time

import numpy as np

from perception.progress import progress

__all__ = ["add_arguments", "run", "measure", "game_statistics"]


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--motion", default="procedural", help="motion spec (default: procedural)")
    parser.add_argument("--court", default="basketball", help="court of the procedural source")
    parser.add_argument("--players", type=int, default=10, help="players of the procedural source")
    parser.add_argument("--frames", type=int, default=600, help="frames to time (10 Hz)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--game-seeds", type=int, default=0, metavar="N",
                        help="instead of timing: realism statistics of N procedural games (seeds 0..N-1)")
    parser.add_argument("--seconds", type=float, default=60.0, help="length of each game for --game-seeds")
    parser.add_argument("--json", action="store_true", help="print the result as JSON")


def measure(motion: str, court: str, players: int, frames: int, seed: int, progress=None) -> dict:
    """Time the motion pipeline; returns the result dict printed by the command."""
    from perception.sim.bodies import BodyAnimator, body_capsules, make_profiles
    from perception.sim.motion import load_motion

    rate = 10.0
    t0, c0 = time.perf_counter(), time.process_time()
    src = load_motion(motion, court=court, players=players, seconds=frames / rate, seed=seed)
    setup, setup_cpu = time.perf_counter() - t0, time.process_time() - c0
    profiles = make_profiles(src.players, seed)
    anim = BodyAnimator(profiles, seed)
    t_state, t_step, t_caps, people = [], [], [], []
    cpu0 = time.process_time()
    for i in range(frames):
        a = time.perf_counter()
        st = src.state(i / rate)
        b = time.perf_counter()
        joints = anim.step(st, 1 / rate if i else 0.0)
        c = time.perf_counter()
        body_capsules(profiles, joints)
        d = time.perf_counter()
        t_state.append(b - a)
        t_step.append(c - b)
        t_caps.append(d - c)
        people.append(len(joints))
        if progress and (i + 1) % 100 == 0:
            progress(i + 1, frames)
    cpu = time.process_time() - cpu0
    total = np.array(t_state) + np.array(t_step) + np.array(t_caps)

    def ms(x):
        return {"median_ms": round(float(np.median(x)) * 1e3, 3), "mean_ms": round(float(np.mean(x)) * 1e3, 3)}

    return {"bench": "motion", "motion": motion, "court": src.court.name, "people_mean": float(np.mean(people)),
            "frames": frames, "setup_s": round(setup, 3), "state": ms(t_state), "step": ms(t_step),
            "capsules": ms(t_caps), "total": ms(total),
            "setup_per_frame_ms": round(setup / frames * 1e3, 3), "setup_cpu_s": round(setup_cpu, 3),
            "cpu_ms_per_frame": round(cpu / frames * 1e3, 3)}


def game_statistics(src, seconds: float, rate: float = 10.0) -> dict:
    """Speeds, accelerations, exits and close encounters of a motion source sampled at ``rate``.

    An exit is a run of samples off the court reaching >= 1 m beyond the line; its edges are the
    court's nearest edge at the first and last sample outside.
    """
    ts = np.arange(0.0, seconds, 1.0 / rate)
    states = [src.state(t) for t in ts]
    xy = np.stack([s.xy for s in states])
    court = src.court
    speed = np.linalg.norm(np.diff(xy, axis=0), axis=2) * rate
    acc = np.linalg.norm(np.diff(xy, 2, axis=0), axis=2) * rate**2
    on = np.stack([court.contains(x) for x in xy])
    same = other = 0
    beyond_max, out_s = 0.0, []
    for p in range(xy.shape[1]):
        start = None
        for k in range(1, len(ts)):
            if on[k - 1, p] and not on[k, p]:
                start = k
            elif start is not None and not on[k - 1, p] and on[k, p]:
                seg = xy[start:k, p]
                beyond = float(np.max(np.maximum(np.abs(seg[:, 0]) - court.half_length,
                                                 np.abs(seg[:, 1]) - court.half_width)))
                if beyond >= 1.0:
                    e0 = int(court.nearest_edge(xy[start, p])[0])
                    e1 = int(court.nearest_edge(xy[k - 1, p])[0])
                    same += e0 == e1
                    other += e0 != e1
                    beyond_max = max(beyond_max, beyond)
                    out_s.append((k - start) / rate)
                start = None
    n = xy.shape[1]
    d = np.linalg.norm(xy[:, :, None] - xy[:, None], axis=3)
    d[:, np.arange(n), np.arange(n)] = np.inf
    return {"speed_max": round(float(speed.max()), 2), "speed_mean": round(float(speed.mean()), 2),
            "acc_max": round(float(acc.max()), 2), "exits_same_edge": same, "exits_other_edge": other,
            "exit_beyond_max_m": round(beyond_max, 2), "exit_time_max_s": round(max(out_s, default=0.0), 1),
            "frames_with_pair_below_0.8m": int((d.min(axis=(1, 2)) < 0.8).sum()),
            "pair_distance_min_m": round(float(d.min()), 2), "frames": len(ts)}


def _game_seeds(args: argparse.Namespace) -> int:
    from perception.sim.motion import load_motion

    rows = []
    for seed in progress(range(args.game_seeds), desc="bench motion: games", unit="game"):
        src = load_motion(args.motion, court=args.court, players=args.players, seconds=args.seconds, seed=seed)
        rows.append({"seed": seed, **game_statistics(src, args.seconds)})
    keys = [k for k in rows[0] if k not in ("seed", "frames")]
    summary = {k: [min(r[k] for r in rows), max(r[k] for r in rows)] for k in keys}
    if args.json:
        print(json.dumps({"bench": "motion-game", "motion": args.motion, "court": args.court,
                          "players": args.players, "seconds": args.seconds, "range": summary, "games": rows}))
    print("bench motion: " + ", ".join(f"{k} {v[0]}..{v[1]}" for k, v in summary.items()), file=sys.stderr)
    return 0


def run(args: argparse.Namespace) -> int:
    if args.game_seeds > 0:
        return _game_seeds(args)

    with progress(total=args.frames, desc="bench motion", unit="frame") as bar:
        res = measure(args.motion, args.court, args.players, args.frames, args.seed,
                      lambda i, n: bar.update(i - bar.n))
    if args.json:
        print(json.dumps(res))
    print(f"bench motion: {res['people_mean']:.0f} people, state+step+capsules {res['total']['median_ms']} ms "
          f"median per frame (state {res['state']['median_ms']}, step {res['step']['median_ms']}, capsules "
          f"{res['capsules']['median_ms']}), set-up {res['setup_s']} s = {res['setup_per_frame_ms']} ms per frame",
          file=sys.stderr)
    return 0
