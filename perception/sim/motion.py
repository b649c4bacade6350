"""Motion sources of the simulator: who is where, how fast, facing where, at any time t.

A motion source knows its court, its roster (``PlayerInfo``) and answers ``state(t)`` with a
``MotionState`` for everybody it knows. Sources:

- ``procedural`` (default): a simulated game on the court (``perception.sim.procedural``);
- ``hawkeye:<centroids>``, ``skillcorner:<file>``, ``tracab:<file>``, ``metrica:<file>``: real
  recorded trajectories read through kloppy (``perception.sim.kloppy_source``), on their football pitch;
- the same with a ``:fit`` or ``:fit=speed|froude|clock`` suffix (``hawkeye:<centroids>:fit``): fitted
  onto the rig's court (default basketball) by a uniform scale, ``players`` of them kept apart
  (``perception.sim.court_fit``);
- ``csv:<file>``: columns ``t`` (s), ``player_id``, ``x``, ``y`` (court frame, metres), optional ``team``.

    src = load_motion("procedural", court="basketball", players=10, seconds=60, seed=7)
    st = src.state(1.25)          # MotionState at t = 1.25 s
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np

from perception.errors import DataSourceError
from perception.geometry.courts import Court

__all__ = [
    "PlayerInfo",
    "MotionState",
    "MotionSource",
    "ACTION_LOCOMOTION",
    "ACTION_STAND",
    "ACTION_JUMP",
    "ACTION_ARMS_UP",
    "ACTION_TURN",
    "TEAM_OFFICIAL",
    "PROVIDERS",
    "load_motion",
]
# ``ProceduralMotion`` and ``SampledMotion`` are importable from here too (lazily, see __getattr__).

# MotionState.action values: hints for the body animator.
ACTION_LOCOMOTION = 0
ACTION_STAND = 1
ACTION_JUMP = 2
ACTION_ARMS_UP = 3
ACTION_TURN = 4

TEAM_OFFICIAL = 2  # PlayerInfo.team of referees / officials

# spec prefixes read through kloppy
PROVIDERS = ("hawkeye", "skillcorner", "tracab", "metrica")


@dataclass(frozen=True)
class PlayerInfo:
    """One person a motion source knows."""

    player_id: int  # stable id, >= 0
    team: int  # 0, 1; 2 = referee / official
    number: int  # jersey number
    name: str = ""


@dataclass
class MotionState:
    """Everybody known to the source at time t (rows in the order of ``ids``)."""

    t: float  # seconds from the start of the source
    ids: np.ndarray  # (P,) int64
    xy: np.ndarray  # (P, 2) float64 court frame, metres
    velocity: np.ndarray  # (P, 2) float64 m/s
    heading: np.ndarray  # (P,) float64 rad, facing direction (not always the velocity direction)
    present: np.ndarray  # (P,) bool: in the scene (near the court); on-court is court.contains(xy)
    action: np.ndarray  # (P,) int64: ACTION_* hint (0 locomotion, 1 stand, 2 jump, 3 arms up, 4 turn)

    @property
    def speed(self) -> np.ndarray:
        """(P,) speed in m/s."""
        return np.hypot(self.velocity[:, 0], self.velocity[:, 1])


class MotionSource(Protocol):
    """What the simulator needs from a motion source."""

    court: Court
    players: tuple[PlayerInfo, ...]
    duration_s: float

    def state(self, t: float) -> MotionState: ...


def load_motion(spec: str, *, court: str | None, players: int, seconds: float, seed: int) -> MotionSource:
    """Open a motion source from its spec string.

    Args:
        spec: ``"procedural"``, ``"<provider>:<file>"`` with provider in ``PROVIDERS`` (optionally
            ``":fit"`` / ``":fit=MODE"`` after the file), or ``"csv:<file>"``.
        court: court name for the procedural and csv sources and the target of a fit (None: basketball);
            a kloppy source without ``:fit`` always uses its own pitch (``football``).
        players: number of players of the procedural source and of a fit (ignored by other recorded sources).
        seconds: how long the simulation will run; recorded sources load at least this much
            (<= 0: all of it).
        seed: random seed of the procedural source (and of the simulated actions of recorded ones).

    Returns:
        A ``MotionSource``.

    Raises:
        DataSourceError: unknown spec, missing or unreadable file, or bad values.
    """
    spec = (spec or "procedural").strip()
    kind, _, arg = spec.partition(":")
    kind = kind.lower()
    if kind == "procedural":
        from perception.sim.procedural import ProceduralMotion

        return ProceduralMotion(court=court or "basketball", players=players, seconds=seconds, seed=seed,
                                options=arg)
    if not arg:
        raise DataSourceError(spec, f"'{kind}' needs a file: '{kind}:<path>'")
    if kind == "csv":
        from perception.sim.sampled import load_csv_motion

        return load_csv_motion(arg, court=court, seed=seed)
    if kind in PROVIDERS:
        from perception.sim.court_fit import fit_to_court, parse_fit_suffix, time_scale
        from perception.sim.kloppy_source import load_kloppy_motion

        path, mode = parse_fit_suffix(arg)
        if mode is None:
            return load_kloppy_motion(kind, arg, seconds=seconds, seed=seed)
        from perception.geometry.courts import get_court

        try:
            target = get_court(court or "basketball")
        except KeyError as exc:
            raise DataSourceError(spec, str(exc)) from None
        pitch = get_court("football")
        k = time_scale(min(target.length / pitch.length, target.width / pitch.width), mode)
        src = load_kloppy_motion(kind, path, seconds=seconds / k if seconds and seconds > 0 else 0.0, seed=seed)
        return fit_to_court(src, target, players=players or 10, seed=seed, mode=mode)[0]
    raise DataSourceError(spec, f"unknown motion source '{kind}'; known: procedural, csv, {', '.join(PROVIDERS)}")


def __getattr__(name: str):
    # Lazy re-exports (the implementations import this module's types).
    if name == "ProceduralMotion":
        from perception.sim.procedural import ProceduralMotion

        return ProceduralMotion
    if name == "SampledMotion":
        from perception.sim.sampled import SampledMotion

        return SampledMotion
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
