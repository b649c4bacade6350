"""Recorded football trajectories fitted onto a smaller court (``hawkeye:FILE:fit``).

Real tracking data of basketball is not public; Hawk-Eye football tracking is (kloppy's samples). A
fit puts ``players`` of the recorded people (half from each team; officials are left out) on the
target court by one **uniform scale** of space about the centre, ``x' = s x`` with
``s = min(court length / pitch length, court width / pitch width)`` (football 105 x 68 m onto
basketball 28 x 15 m: s = 0.221), and a **time scale** ``t' = k t`` chosen by the mode:

| mode | k | speeds | accelerations | court seconds per data second |
|---|---|---|---|---|
| ``speed`` (default) | s | kept (v' = s/k v = v) | x 1/s (4.5x) | s (0.22) |
| ``froude`` | sqrt(s) | x sqrt(s) (0.47) | kept (a' = s/k^2 a = a) | sqrt(s) (0.47) |
| ``clock`` | 1 | x s (0.22) | x s | 1 |

No uniform scale keeps both speed and acceleration (that needs s = 1). ``speed`` is the default
because the body animator's gait and the LiDAR's motion blur depend on speed, and the speeds of a
football game (mean ~2.3 m/s, peaks 7-8 m/s) are those of basketball; its accelerations are not
(the cuts become 4.5 x sharper than the data's). Slowing time by 1/s would *not* keep speeds: it
multiplies them by s^2 (0.05). The 60 s Hawk-Eye samples give 13 s of court motion in ``speed``
mode, 28 s in ``froude`` mode.

Scaling shrinks the gaps between players too (1 m in football -> 0.22 m), which bodies cannot do.
So the picked players keep at least ``min_separation_m`` (0.4 m) from each other on the court over
the whole window: a seeded greedy pick over random orders of the roster (the seed chooses which
players; different seeds give different line-ups of the same game). Positions, speeds and the ball
(what slow players face) are otherwise the data's, scaled.

Speeds, accelerations and close players of any motion spec, as the 10 Hz simulator sees them:

    python -m perception.sim.court_fit "hawkeye:FILE:fit" "hawkeye:FILE:fit=froude" procedural --seed 41
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from perception.errors import DataSourceError
from perception.geometry.courts import Court
from perception.sim.motion import TEAM_OFFICIAL
from perception.sim.sampled import SampledMotion

__all__ = ["CourtFit", "TIME_MODES", "fit_to_court", "parse_fit_suffix", "time_scale", "motion_statistics"]

TIME_MODES = ("speed", "froude", "clock")
_ORDERS = 400  # random roster orders tried by the pick


@dataclass(frozen=True)
class CourtFit:
    """How a recording was fitted onto a court."""

    scale: float  # s: court metres per data metre
    time_scale: float  # k: court seconds per data second
    mode: str  # one of TIME_MODES
    player_ids: tuple[int, ...]  # the picked people (ids of the recording)
    min_separation_m: float  # the smallest distance between two picked players on the court (over the window)

    @property
    def speed_factor(self) -> float:
        """v' / v = s / k."""
        return self.scale / self.time_scale

    @property
    def acceleration_factor(self) -> float:
        """a' / a = s / k^2."""
        return self.scale / self.time_scale ** 2


def time_scale(scale: float, mode: str) -> float:
    """k for a space scale and a mode (see the module docstring).

    Raises:
        DataSourceError: an unknown mode.
    """
    if mode == "speed":
        return scale
    if mode == "froude":
        return math.sqrt(scale)
    if mode == "clock":
        return 1.0
    raise DataSourceError("fit", f"unknown fit mode '{mode}'; known: {', '.join(TIME_MODES)}")


def parse_fit_suffix(arg: str) -> tuple[str, str | None]:
    """Split ``FILE:fit`` / ``FILE:fit=MODE`` -> (FILE, MODE); no suffix -> (arg, None).

    Raises:
        DataSourceError: an unknown mode.
    """
    head, sep, tail = arg.rpartition(":")
    if not sep or not (tail == "fit" or tail.startswith("fit=")):
        return arg, None
    mode = tail.partition("=")[2] or "speed"
    if mode not in TIME_MODES:
        raise DataSourceError(arg, f"unknown fit mode '{mode}'; known: {', '.join(TIME_MODES)}")
    return head, mode


def _pair_min_distance(xy: np.ndarray) -> np.ndarray:
    """(T, P, 2) with NaN gaps -> (P, P) smallest distance over the times both are present (inf if never)."""
    p = xy.shape[1]
    out = np.full((p, p), np.inf)
    for i in range(p):
        d = np.linalg.norm(xy[:, i:i + 1] - xy, axis=2)  # (T, P)
        m = np.nanmin(np.where(np.isfinite(d), d, np.inf), axis=0)
        out[i] = m
    np.fill_diagonal(out, np.inf)
    return np.minimum(out, out.T)


def _pick(dist: np.ndarray, teams: np.ndarray, quota: dict[int, int], min_sep: float,
          rng: np.random.Generator) -> list[int] | None:
    """Columns of a line-up filling ``quota`` with pairwise distance >= min_sep (None: not found)."""
    cand = np.flatnonzero(np.isin(teams, list(quota)))
    for _ in range(_ORDERS):
        chosen: list[int] = []
        left = dict(quota)
        for c in rng.permutation(cand):
            if left[int(teams[c])] == 0:
                continue
            if chosen and dist[c, chosen].min() < min_sep:
                continue
            chosen.append(int(c))
            left[int(teams[c])] -= 1
        if not any(left.values()):
            return chosen
    return None


def fit_to_court(src: SampledMotion, court: Court, players: int = 10, seed: int = 0, mode: str = "speed",
                 min_separation_m: float = 0.4) -> tuple[SampledMotion, CourtFit]:
    """Fit a recording onto ``court`` (see the module docstring).

    Args:
        src: the recording (e.g. ``load_kloppy_motion("hawkeye", ...)``) on its own pitch.
        court: the target court.
        players: how many to pick (half from each team, the odd one from team 0).
        seed: chooses the line-up (and seeds the simulated jumps / arms-up).
        mode: time scale, one of ``TIME_MODES``.
        min_separation_m: picked players never come closer than this on the court.

    Returns:
        (the fitted motion on ``court``, what was done).

    Raises:
        DataSourceError: an unknown mode, too few players in a team, or no line-up that keeps apart.
    """
    pitch = src.court
    s = min(court.length / pitch.length, court.width / pitch.width)
    k = time_scale(s, mode)
    teams = np.array([p.team for p in src.players])
    quota = {0: players - players // 2, 1: players // 2}
    for team, n in quota.items():
        have = int(np.sum(teams == team))
        if have < n:
            raise DataSourceError(src.source, f"fit needs {n} players of team {team}, the data has {have}")
    xy = src.positions * s  # (T, P, 2), NaN gaps kept
    dist = _pair_min_distance(np.where(teams[None, :, None] == TEAM_OFFICIAL, np.nan, xy))
    cols = _pick(dist, teams, quota, min_separation_m, np.random.default_rng([int(seed), 0xF17]))
    if cols is None:
        raise DataSourceError(src.source, f"no line-up of {players} players stays {min_separation_m} m apart "
                                          f"on the {court.name} court (scale {s:.3f}); lower the count")
    cols = sorted(cols)
    focus = None if src.focus is None else src.focus * s
    roster = tuple(src.players[c] for c in cols)
    fitted = SampledMotion(court, roster, src.times * k, xy[:, cols], source=f"{src.source}:fit={mode}",
                           max_speed=12.0 * s / k, action_seed=seed, focus=focus)
    sep = float(dist[np.ix_(cols, cols)].min()) if len(cols) > 1 else float("inf")
    return fitted, CourtFit(s, k, mode, tuple(p.player_id for p in roster), sep)


def motion_statistics(src, rate_hz: float = 10.0, close_m: float = 0.8) -> dict:
    """What a simulator at ``rate_hz`` sees of a motion source.

    Args:
        src: a motion source (``load_motion``).
        rate_hz: sampling rate; close_m: "close" distance between two people.

    Returns:
        seconds, speed mean / max (m/s), acceleration p50 / p99 (m/s^2, central differences of the
        velocity over 2 frames), person-frames within ``close_m`` of another, and frames x people.
    """
    ts = np.arange(0.0, src.duration_s, 1.0 / rate_hz)
    states = [src.state(float(t)) for t in ts]
    v = np.stack([st.velocity for st in states])
    present = np.stack([st.present for st in states])
    speed = np.hypot(v[..., 0], v[..., 1])
    acc = np.linalg.norm(v[2:] - v[:-2], axis=2) * rate_hz / 2
    ok = present[2:] & present[1:-1] & present[:-2]
    xy = np.stack([np.where(st.present[:, None], st.xy, np.nan) for st in states])
    d = np.linalg.norm(xy[:, :, None] - xy[:, None], axis=3)
    n = d.shape[1]
    d[:, np.arange(n), np.arange(n)] = np.inf
    close = np.nanmin(np.where(np.isfinite(d), d, np.inf), axis=2) < close_m
    return {"seconds": round(float(src.duration_s), 2), "speed_mean": round(float(speed[present].mean()), 2),
            "speed_max": round(float(speed[present].max()), 2),
            "accel_p50": round(float(np.median(acc[ok])), 2), "accel_p99": round(float(np.percentile(acc[ok], 99)), 2),
            "close_person_frames": int(close.sum()), "person_frames": int(present.sum())}


def _main(argv: list[str] | None = None) -> int:
    import argparse
    import json

    from perception.sim.motion import load_motion

    ap = argparse.ArgumentParser(prog="python -m perception.sim.court_fit",
                                 description="speeds, accelerations and close players of motion specs at 10 Hz")
    ap.add_argument("specs", nargs="+", help="motion specs, e.g. 'hawkeye:FILE:fit' or procedural")
    ap.add_argument("--court", default="basketball")
    ap.add_argument("--players", type=int, default=10)
    ap.add_argument("--seconds", type=float, default=30.0, help="length of a procedural source")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--json", action="store_true", help="print the result as JSON")
    args = ap.parse_args(argv)
    out = {}
    for spec in args.specs:
        src = load_motion(spec, court=args.court, players=args.players, seconds=0 if ":" in spec else args.seconds,
                          seed=args.seed)
        out[spec] = motion_statistics(src)
        if not args.json:
            print(f"{spec}: {out[spec]}")
    if args.json:
        print(json.dumps(out, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(_main())
