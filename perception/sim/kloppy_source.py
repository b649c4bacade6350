"""Real recorded trajectories through kloppy (Hawk-Eye, SkillCorner, TRACAB, Metrica).

Every provider is loaded with kloppy's ``secondspectrum`` coordinate system: origin at the centre
of the pitch, x along the long axis, y across (bottom to top), metres — which is our court frame.
Only the first period in the data is used (the direction of play flips at half time). Home players
are team 0, away players team 1, officials team 2; ids are 1..N in the order of the metadata roster
(home, then away, then officials) and stay stable. The court is ``football`` (105 x 68 m); a pitch of
a different size in the data keeps its own metric coordinates (e.g. Hawk-Eye's 104 x 67 m).

Spec forms (``load_motion``):

- ``hawkeye:<x.football.samples.centroids>``: the ball feed ``<x>.football.samples.ball`` and the meta
  file (``hawkeye_meta.json`` / ``.xml`` or any ``*meta*.json|xml``) are found beside it. kloppy drops
  the officials; they are read from the same centroids file (roles Referee, AssistantReferee*).
- ``skillcorner:<structured_data.json>``: meta ``*match_data*.json`` beside it (or ``raw,meta``).
  kloppy skips the referees; the identified ones (meta ``referees``) are read from the raw file.
- ``tracab:<raw.dat|raw.json>``: meta ``*meta*.xml|json`` beside it (or ``raw,meta``).
- ``metrica:<tracking.txt>`` (EPTS, meta ``*metadata*.xml`` beside it) or
  ``metrica:<home.csv>`` (the away CSV found by replacing ``home`` with ``away``).
"""

from __future__ import annotations

import json
import logging
from pathlib import Path

import numpy as np

from perception.errors import DataSourceError
from perception.geometry.courts import get_court
from perception.sim.motion import TEAM_OFFICIAL, PlayerInfo
from perception.sim.sampled import SampledMotion

__all__ = ["load_kloppy_motion", "NOMINAL_RATE_HZ"]

log = logging.getLogger(__name__)

try:  # optional: 3-5x faster on the big provider JSON files
    from orjson import loads as _json_loads
except ImportError:  # pragma: no cover - depends on the environment
    _json_loads = json.loads

NOMINAL_RATE_HZ = {"hawkeye": 50.0, "skillcorner": 10.0, "tracab": 25.0, "metrica": 25.0}


def _beside(path: Path, names: tuple[str, ...], patterns: tuple[str, ...], what: str, spec: str) -> Path:
    for name in names:
        cand = path.parent / name
        if cand.is_file():
            return cand
    for pattern in patterns:
        found = sorted(p for p in path.parent.glob(pattern) if p.is_file() and p != path)
        if found:
            return found[0]
    raise DataSourceError(spec, f"no {what} found beside {path} (looked for {', '.join(names + patterns)})")


def _split(arg: str) -> tuple[Path, Path | None]:
    if "," in arg:
        a, b = arg.split(",", 1)
        return Path(a), Path(b)
    return Path(arg), None


def load_kloppy_motion(provider: str, arg: str, seconds: float = 0.0, seed: int = 0) -> SampledMotion:
    """Load recorded trajectories of one provider through kloppy.

    Args:
        provider: "hawkeye", "skillcorner", "tracab" or "metrica".
        arg: the file part of the spec (see the module docstring).
        seconds: load at least this much (frames limited to ``(seconds + 5) * nominal rate``); <= 0: all.
        seed: seed of the simulated actions (jumps, arms up; see ``perception.sim.sampled``).

    Returns:
        A ``SampledMotion`` on the football pitch.

    Raises:
        DataSourceError: a missing file, or kloppy cannot read the data.
    """
    spec = f"{provider}:{arg}"
    main, extra = _split(arg)
    if not main.is_file():
        raise DataSourceError(spec, f"file not found: {main}")
    limit = int((seconds + 5.0) * NOMINAL_RATE_HZ[provider]) if seconds and seconds > 0 else None
    try:
        import kloppy  # noqa: F401
    except ImportError:
        raise DataSourceError(spec, "kloppy is not installed (pip install kloppy==3.19.1)") from None
    try:
        ds, officials = _load_dataset(provider, main, extra, limit, spec)
    except DataSourceError:
        raise
    except Exception as exc:  # kloppy raises many kinds
        raise DataSourceError(spec, f"kloppy could not read it: {type(exc).__name__}: {exc}") from None
    return _to_motion(ds, spec, officials, seed)


def _load_dataset(provider: str, main: Path, extra: Path | None, limit: int | None, spec: str):
    """(kloppy dataset, officials or None) of one provider's files."""
    if provider == "hawkeye":
        return _load_hawkeye(main, extra, limit, spec)
    if provider == "skillcorner":
        from kloppy import skillcorner

        meta = extra or _beside(main, (main.name.replace("structured_data", "match_data"),),
                                ("*match_data*.json", "*meta*.json"), "SkillCorner match data", spec)
        ds = skillcorner.load(meta_data=str(meta), raw_data=str(main), coordinates="secondspectrum", limit=limit)
        return ds, _skillcorner_officials(main, meta, spec)
    if provider == "tracab":
        from kloppy import tracab

        pref = ("tracab_meta.json", "tracab_meta.xml") if main.suffix == ".json" else ("tracab_meta.xml",
                                                                                     "tracab_meta.json")
        meta = extra or _beside(main, pref, ("*meta*.xml", "*meta*.json"), "TRACAB meta file", spec)
        return tracab.load(meta_data=str(meta), raw_data=str(main), coordinates="secondspectrum", limit=limit), None
    return _load_metrica(main, extra, limit, spec), None


def _load_hawkeye(main: Path, extra: Path | None, limit: int | None, spec: str):
    from kloppy import hawkeye

    name = main.name
    if not name.endswith(".centroids"):
        raise DataSourceError(spec, "expected a Hawk-Eye '*.samples.centroids' file")
    ball = main.with_name(name[: -len(".centroids")] + ".ball")
    if not ball.is_file():
        raise DataSourceError(spec, f"the ball feed {ball.name} is not beside {main}")
    meta = extra or _beside(main, ("hawkeye_meta.json", "hawkeye_meta.xml"), ("*meta*.json", "*meta*.xml"),
                            "Hawk-Eye meta file", spec)
    ds = hawkeye.load(ball_feeds=str(ball), player_centroid_feeds=str(main), meta_data=str(meta),
                      coordinates="secondspectrum", limit=limit)
    return ds, _hawkeye_officials(main, spec)


def _load_metrica(main: Path, extra: Path | None, limit: int | None, spec: str):
    from kloppy import metrica

    if main.suffix.lower() == ".csv":
        away = extra or main.with_name(main.name.replace("home", "away"))
        if away == main or not away.is_file():
            raise DataSourceError(spec, f"the away-team CSV ({away.name}) is not beside {main}")
        return metrica.load_tracking_csv(home_data=str(main), away_data=str(away), coordinates="secondspectrum",
                                         limit=limit)
    meta = extra or _beside(main, (), ("*metadata*.xml", "*meta*.xml"), "Metrica EPTS metadata", spec)
    return metrica.load_tracking_epts(meta_data=str(meta), raw_data=str(main), coordinates="secondspectrum",
                                      limit=limit)


def _hawkeye_officials(path: Path, spec: str) -> dict[str, tuple[str, np.ndarray, np.ndarray]]:
    """Officials' tracks from a Hawk-Eye centroids file: key -> (role, times (N,), xy (N, 2))."""
    try:
        data = _json_loads(path.read_bytes())
        people = data["samples"]["people"]
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise DataSourceError(spec, f"cannot read the officials from {path}: {exc}") from None
    tracks: dict[str, tuple[str, list, list]] = {}
    for person in people:
        role = str(person.get("role", {}).get("name", ""))
        if "referee" not in role.lower():
            continue
        key = str(person.get("personId", {}).get("heId") or person.get("trackId"))
        entry = tracks.setdefault(key, (role, [], []))
        for c in person.get("centroid", []):
            pos = c.get("pos")
            if pos is None or len(pos) < 2 or c.get("time") is None:
                continue
            entry[1].append(float(c["time"]))
            entry[2].append((float(pos[0]), float(pos[1])))
    out = {}
    for key, (role, ts, ps) in tracks.items():
        order = np.argsort(ts)
        out[key] = (role, np.asarray(ts)[order], np.asarray(ps, np.float64).reshape(-1, 2)[order])
    return out


def _clock(text) -> float | None:
    """'m:ss.xx' or 'h:mm:ss.xx' -> seconds (None when empty or malformed)."""
    if not text:
        return None
    try:
        total = 0.0
        for part in str(text).split(":"):
            total = total * 60.0 + float(part)
        return total
    except ValueError:
        return None


def _skillcorner_officials(raw: Path, meta: Path, spec: str) -> dict[str, tuple[str, np.ndarray, np.ndarray]]:
    """Identified referees' tracks of the first period from SkillCorner files (kloppy skips them)."""
    try:
        refs = {int(r["trackable_object"]): r for r in _json_loads(meta.read_bytes()).get("referees", [])
                if r.get("trackable_object") is not None}
        frames = _json_loads(raw.read_bytes())
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise DataSourceError(spec, f"cannot read the referees from {raw}: {exc}") from None
    if not refs or not isinstance(frames, list):
        return {}
    first = next((f.get("period") for f in frames if f.get("period") is not None and f.get("data")), None)
    tracks: dict[str, tuple[str, list, list]] = {}
    for fr in frames:
        if fr.get("period") != first:
            continue
        t = _clock(fr.get("time"))
        if t is None:
            continue
        for obj in fr.get("data") or []:
            ref = refs.get(obj.get("trackable_object"))
            if ref is None or obj.get("x") is None or obj.get("y") is None:
                continue
            role = "Referee" if ref.get("referee_role", 0) == 0 else f"AssistantReferee{ref.get('referee_role')}"
            entry = tracks.setdefault(str(obj["trackable_object"]), (role, [], []))
            entry[1].append(t)
            entry[2].append((float(obj["x"]), float(obj["y"])))
    out = {}
    for key, (role, ts, ps) in tracks.items():
        order = np.argsort(ts)
        out[key] = (role, np.asarray(ts)[order], np.asarray(ps, np.float64).reshape(-1, 2)[order])
    return out


def _to_motion(ds, spec: str, officials, seed: int = 0) -> SampledMotion:
    frames = list(ds.frames)
    if len(frames) < 2:
        raise DataSourceError(spec, f"only {len(frames)} frame(s) of tracking data")
    period = frames[0].period.id
    frames = [f for f in frames if f.period.id == period]
    times = np.array([f.timestamp.total_seconds() for f in frames], np.float64)
    keep = np.concatenate([[True], np.diff(times) > 0])  # drop duplicated timestamps
    frames = [f for f, k in zip(frames, keep, strict=True) if k]
    times = times[keep]
    teams = list(ds.metadata.teams)
    home = next((t for t in teams if str(getattr(t.ground, "value", t.ground)).lower() == "home"), teams[0])
    order = [home] + [t for t in teams if t is not home]
    roster_objs = [(p, 0 if team is home else 1) for team in order for p in team.players]
    column = {p.player_id: k for k, (p, _) in enumerate(roster_objs)}
    xy = np.full((len(frames), len(roster_objs), 2), np.nan)
    ball = np.full((len(frames), 2), np.nan)
    for i, fr in enumerate(frames):
        b = getattr(fr, "ball_coordinates", None)
        if b is not None and b.x is not None and b.y is not None:
            ball[i] = (b.x, b.y)
        for player, pdata in fr.players_data.items():
            k = column.get(player.player_id)
            c = pdata.coordinates
            if k is None or c is None or c.x is None or c.y is None:
                continue
            xy[i, k] = (c.x, c.y)
    seen = np.any(np.isfinite(xy[..., 0]), axis=0)
    players, cols = [], []
    for k, (p, team) in enumerate(roster_objs):
        if not seen[k]:
            continue
        try:
            number = int(p.jersey_no)
        except (TypeError, ValueError):
            number = 0
        cols.append(k)
        players.append(PlayerInfo(player_id=len(players) + 1, team=team, number=number,
                                  name=str(p.name or p.player_id)))
    xy = xy[:, cols]
    if officials:
        dt = float(np.median(np.diff(times)))
        extra = []
        for role, ts, ps in officials.values():
            col = np.full((len(times), 2), np.nan)
            idx = np.clip(np.searchsorted(ts, times), 0, len(ts) - 1)
            idx_prev = np.clip(idx - 1, 0, len(ts) - 1)
            best = np.where(np.abs(ts[idx_prev] - times) < np.abs(ts[idx] - times), idx_prev, idx)
            ok = np.abs(ts[best] - times) <= 0.5 * dt
            col[ok] = ps[best[ok]]
            if ok.any():
                extra.append(col)
                players.append(PlayerInfo(player_id=len(players) + 1, team=TEAM_OFFICIAL, number=0, name=role))
        if extra:
            xy = np.concatenate([xy, np.stack(extra, axis=1)], axis=1)
    if not players:
        raise DataSourceError(spec, "no player positions in the data")
    log.info("%s: %d people, %d samples over %.1f s", spec, len(players), len(times), times[-1] - times[0])
    return SampledMotion(get_court("football"), tuple(players), times, xy, source=spec, action_seed=seed,
                         focus=ball if np.isfinite(ball).any() else None)
