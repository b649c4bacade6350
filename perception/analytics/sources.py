"""Readers that turn tracking data into the analytics samples table (one reader per source kind).

The samples table has columns ``t`` (s), ``player_id`` (int64), ``x``, ``y`` (metres, field-centred,
x along the long axis, y across, right-handed), ``on_field``, ``period``, ``team`` and, where the
provider gives them, ``speed`` / ``distance`` (the provider's own values, for comparison).

Sources:

- Hawk-Eye ``*.samples.centroids`` files (read directly: kloppy leaves out the officials and we
  need every person's own speed and per-sample distance);
- any tracking data kloppy 3.19 loads (tracab, skillcorner, metrica, secondspectrum, sportec,
  statsperform, pff, signality): native coordinates converted to metres about the pitch centre;
- a Courtside sequence directory (its ground truth, via `perception.io.dataset.open_dataset`);
- a Courtside server recording (``server.recorder``; its confirmed tracks);
- a samples table as CSV or Parquet.
"""

from __future__ import annotations

import json
import logging
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from perception.errors import CourtsideError, DataSourceError, SensorFileError

__all__ = ["Samples", "load_hawkeye_centroids", "samples_from_kloppy", "load_kloppy", "load_sequence",
           "load_recording", "load_table", "load_source", "KLOPPY_PROVIDERS", "OFFICIAL_TEAM"]

log = logging.getLogger(__name__)

OFFICIAL_TEAM = 2  # team index of referees / officials (as in perception.sim.motion.PlayerInfo)

KLOPPY_PROVIDERS = ("tracab", "skillcorner", "metrica", "secondspectrum", "sportec", "statsperform", "pff",
                    "signality", "hawkeye-kloppy")


@dataclass
class Samples:
    """A samples table and what is known about it."""

    frame: pd.DataFrame  # the samples table (module docstring)
    provider: str | None  # "hawkeye", "tracab", ... or None for Courtside tracks
    field_size: tuple[float, float]  # (length, width) metres
    source: str  # what was read
    names: dict[int, str] = field(default_factory=dict)  # player_id -> provider id / name
    roles: dict[int, str] = field(default_factory=dict)  # player_id -> role ("Referee", "Goalkeeper", ...)
    rate_hz: float | None = None  # the provider's frame rate when it says

    @property
    def teams(self) -> dict[int, int]:
        if "team" not in self.frame.columns:
            return {}
        first = self.frame.groupby("player_id")["team"].first()
        return {int(k): int(v) for k, v in first.items() if pd.notna(v)}


def _int_id(key: str, table: dict[str, int]) -> int:
    if key not in table:
        table[key] = int(key) if key.isdigit() else 1_000_000 + len(table)
    return table[key]


# --- Hawk-Eye ----------------------------------------------------------------------------------
def _hawkeye_files(source: str | Path) -> list[Path]:
    p = Path(source)
    if p.is_dir():
        files = sorted(p.glob("*.samples.centroids"))
        if not files:
            raise DataSourceError(str(p), "no *.samples.centroids files in this directory")
        return files
    if not p.exists():
        raise DataSourceError(str(p), "no such file")
    return [p]


def load_hawkeye_centroids(source: str | Path | list, meta: str | Path | None = None) -> Samples:
    """Read Hawk-Eye person centroids (players and officials) with the provider's speed and distance.

    Args:
        source: a ``*.samples.centroids`` file, a list of them, or a directory holding them.
        meta: optional ``hawkeye_meta.json`` (pitch size); default pitch 105 x 68 m.

    Returns:
        Samples with columns t, player_id, x, y, on_field, period, team, speed, distance, role.
        ``t`` = (match minute - 1) x 60 s + the sample's time in its minute file.

    Raises:
        DataSourceError: a file is missing or not Hawk-Eye centroids JSON.
    """
    files = [Path(f) for f in source] if isinstance(source, (list, tuple)) else _hawkeye_files(source)
    rows: dict[str, list] = {k: [] for k in ("t", "id", "x", "y", "s", "d", "p")}
    ids: dict[str, int] = {}
    roles: dict[int, str] = {}
    team_of: dict[int, int] = {}
    team_ids: dict[str, int] = {}
    for f in files:
        _read_hawkeye_file(Path(f), rows, ids, roles, team_of, team_ids)
    length, width = _hawkeye_pitch(meta)
    rows_t, rows_id, rows_x, rows_y = rows["t"], rows["id"], rows["x"], rows["y"]
    rows_s, rows_d, rows_p = rows["s"], rows["d"], rows["p"]
    df = pd.DataFrame({"t": np.array(rows_t), "player_id": np.array(rows_id, np.int64), "x": rows_x,
                       "y": rows_y, "on_field": True, "period": np.array(rows_p, np.int64),
                       "speed": rows_s, "distance": rows_d})
    df["team"] = df["player_id"].map(team_of).astype(np.int64)
    df["role"] = df["player_id"].map(roles)
    names = {v: k for k, v in ids.items()}
    steps = np.diff(np.unique(df["t"].to_numpy()))
    steps = steps[steps > 0]
    rate = float(1.0 / np.median(steps)) if len(steps) else None  # measured (50 Hz in kloppy's samples)
    return Samples(df, "hawkeye", (length, width), ", ".join(str(f) for f in files), names, roles, rate)


def _read_hawkeye_file(f: Path, rows: dict[str, list], ids: dict[str, int], roles: dict[int, str],
                       team_of: dict[int, int], team_ids: dict[str, int]) -> None:
    """Append one centroids file's samples to ``rows`` (t, id, x, y, s, d, p) and its people to the maps."""
    try:
        doc = json.loads(f.read_text())
        people = doc["samples"]["people"]
    except FileNotFoundError:
        raise DataSourceError(str(f), "no such file") from None
    except (json.JSONDecodeError, KeyError, TypeError) as exc:
        raise DataSourceError(str(f), f"not Hawk-Eye centroids JSON ({exc})") from None
    seq = doc.get("sequences", {}) or {}
    minute = int(seq.get("match-minute", 1))
    period = int(seq.get("segment", 1))
    he_team = {}
    for pl in (doc.get("details", {}) or {}).get("players", []):
        try:
            he_team[pl["id"]["heId"]] = pl["teamId"]["heId"]
        except (KeyError, TypeError):
            continue
    for person in people:
        try:
            pid_info = person["personId"]
            key = str(pid_info.get("fifaId") or pid_info.get("heId") or person["trackId"])
            pid = _int_id(key, ids)
            roles[pid] = str(person.get("role", {}).get("name", ""))
            team_key = he_team.get(pid_info.get("heId"))
            team_of[pid] = OFFICIAL_TEAM if team_key is None else team_ids.setdefault(team_key, len(team_ids))
            for c in person["centroid"]:
                rows["t"].append((minute - 1) * 60.0 + float(c["time"]))
                rows["id"].append(pid)
                rows["x"].append(float(c["pos"][0]))
                rows["y"].append(float(c["pos"][1]))
                rows["s"].append(float(c["speed"]["mps"]))
                rows["d"].append(float(c["distance"]["metres"]))
                rows["p"].append(period)
        except (KeyError, TypeError, IndexError, ValueError) as exc:
            raise DataSourceError(str(f), f"malformed person entry ({exc!r})") from None


def _hawkeye_pitch(meta: str | Path | None) -> tuple[float, float]:
    """(length, width) from a ``hawkeye_meta.json`` (105 x 68 m without one)."""
    if meta is None:
        return 105.0, 68.0
    try:
        m = json.loads(Path(meta).read_text())
        return float(m["Stadium"]["PitchLength"]), float(m["Stadium"]["PitchWidth"])
    except FileNotFoundError:
        raise DataSourceError(str(meta), "no such file") from None
    except (json.JSONDecodeError, KeyError, TypeError, ValueError) as exc:
        raise DataSourceError(str(meta), f"no Stadium.PitchLength / PitchWidth ({exc!r})") from None


# --- kloppy ------------------------------------------------------------------------------------
def _period_offsets(dataset) -> dict[int, float]:
    offsets: dict[int, float] = {}
    periods = list(dataset.metadata.periods)
    first = periods[0].start_timestamp if periods else None
    for i, per in enumerate(periods):
        try:
            off = (per.start_timestamp - first).total_seconds()
        except (TypeError, AttributeError):
            off = None
        if off is None or (i and off <= max(offsets.values())):
            off = 10_000.0 * i
        offsets[per.id] = float(off)
    return offsets


def _kloppy_scale(dims, source: str) -> tuple[float, float, float, float, float, float]:
    """(length, width, x scale, y scale, x centre, y centre) of a kloppy pitch: native units -> metres."""
    unit = str(getattr(dims.unit, "name", dims.unit)).upper()
    length = float(dims.pitch_length or 105.0)
    width = float(dims.pitch_width or 68.0)
    xmin, xmax = float(dims.x_dim.min), float(dims.x_dim.max)
    ymin, ymax = float(dims.y_dim.min), float(dims.y_dim.max)
    if unit in ("METERS", "METER"):
        sx = sy = 1.0
    elif unit in ("CENTIMETERS", "CENTIMETER"):
        sx = sy = 0.01
    elif unit in ("NORMED", "NORMALIZED"):
        sx, sy = length / (xmax - xmin), width / (ymax - ymin)
    elif unit in ("YARDS", "YARD"):
        sx = sy = 0.9144
    else:
        raise DataSourceError(source, f"coordinate unit {unit!r} not understood")
    return length, width, sx, sy, (xmin + xmax) / 2.0, (ymin + ymax) / 2.0


def samples_from_kloppy(dataset, provider: str, source: str = "kloppy") -> Samples:
    """Convert a kloppy ``TrackingDataset`` (in its provider's native coordinates) to Samples.

    Positions are scaled to metres (centimetre and normalised systems too) and moved to the pitch
    centre; a top-to-bottom y axis is flipped so the frame stays right-handed.

    Raises:
        DataSourceError: the dataset's coordinate unit is not understood.
    """
    meta = dataset.metadata
    length, width, sx, sy, cx, cy = _kloppy_scale(meta.pitch_dimensions, source)
    flip = "TOP_TO_BOTTOM" in str(getattr(meta.coordinate_system, "vertical_orientation", ""))
    offsets = _period_offsets(dataset)
    ids: dict[str, int] = {}
    team_of: dict[int, int] = {}
    for ti, team in enumerate(meta.teams or []):
        for p in team.players:
            team_of[_int_id(str(p.player_id), ids)] = ti
    cols = {k: [] for k in ("t", "player_id", "x", "y", "period", "speed")}
    for frame in dataset.frames:
        per = frame.period.id if frame.period is not None else 1
        t = offsets.get(per, 0.0) + frame.timestamp.total_seconds()
        for player, pdata in frame.players_data.items():
            c = pdata.coordinates
            if c is None or c.x is None or c.y is None:
                continue
            pid = _int_id(str(player.player_id), ids)
            cols["t"].append(t)
            cols["player_id"].append(pid)
            cols["x"].append((float(c.x) - cx) * sx)
            y = (float(c.y) - cy) * sy
            cols["y"].append(-y if flip else y)
            cols["period"].append(per)
            cols["speed"].append(np.nan if pdata.speed is None else float(pdata.speed))
    df = pd.DataFrame(cols)
    if len(df) == 0:
        raise DataSourceError(source, "the dataset holds no player positions")
    df["player_id"] = df["player_id"].astype(np.int64)
    df["on_field"] = True
    df["team"] = df["player_id"].map(team_of).fillna(-1).astype(np.int64)
    if df["speed"].isna().all():
        df = df.drop(columns="speed")
    names = {v: k for k, v in ids.items()}
    rate = float(meta.frame_rate) if getattr(meta, "frame_rate", None) else None
    return Samples(df, provider, (length, width), source, names, {}, rate)


def load_kloppy(provider: str, source: str, meta: str | None = None, extra: str | None = None) -> Samples:
    """Load ``source`` with kloppy's loader for ``provider`` and convert it (native coordinates).

    Args:
        provider: one of `KLOPPY_PROVIDERS`.
        source: the raw tracking file (metrica CSV: the home file).
        meta: the metadata file (statsperform: MA1; metrica: EPTS metadata, else CSV mode).
        extra: metrica CSV: the away file; pff: the roster file; signality: the venue file;
            hawkeye-kloppy: the ball feed.

    Raises:
        DataSourceError: unknown provider, a missing argument, or kloppy cannot read the files.
    """
    import importlib
    from types import SimpleNamespace

    prov = provider.lower()
    names = ("tracab", "skillcorner", "metrica", "secondspectrum", "sportec", "statsperform", "pff", "signality",
             "hawkeye")
    mod = prov.replace("-kloppy", "")
    if mod not in names:
        raise DataSourceError(source, f"unknown provider {provider!r}; known: hawkeye, " + ", ".join(KLOPPY_PROVIDERS))
    kloppy = SimpleNamespace(**{mod: importlib.import_module(f"kloppy.{mod}")})
    try:
        if prov == "tracab":
            ds = kloppy.tracab.load(meta_data=_need(meta, prov, "--meta"), raw_data=source, coordinates="tracab")
        elif prov == "skillcorner":
            ds = kloppy.skillcorner.load(meta_data=_need(meta, prov, "--meta"), raw_data=source,
                                         coordinates="skillcorner")
        elif prov == "metrica":
            if meta:
                ds = kloppy.metrica.load_tracking_epts(meta_data=meta, raw_data=source, coordinates="metrica")
            else:
                ds = kloppy.metrica.load_tracking_csv(home_data=source, away_data=_need(extra, prov, "--extra"),
                                                      coordinates="metrica")
        elif prov == "secondspectrum":
            ds = kloppy.secondspectrum.load(meta_data=_need(meta, prov, "--meta"), raw_data=source,
                                            coordinates="secondspectrum")
        elif prov == "sportec":
            ds = kloppy.sportec.load_tracking(meta_data=_need(meta, prov, "--meta"), raw_data=source,
                                              coordinates="sportec")
        elif prov == "statsperform":
            ds = kloppy.statsperform.load_tracking(ma1_data=_need(meta, prov, "--meta"), ma25_data=source)
        elif prov == "pff":
            ds = kloppy.pff.load_tracking(meta_data=_need(meta, prov, "--meta"),
                                          roster_meta_data=_need(extra, prov, "--extra"), raw_data=source)
        elif prov == "signality":
            ds = kloppy.signality.load(meta_data=_need(meta, prov, "--meta"), raw_data_feeds=[source],
                                       venue_information=_need(extra, prov, "--extra"))
        elif prov == "hawkeye-kloppy":
            ds = kloppy.hawkeye.load(ball_feeds=_need(extra, prov, "--extra"), player_centroid_feeds=source,
                                     meta_data=meta, coordinates="hawkeye")
        else:
            raise DataSourceError(source, f"unknown provider {provider!r}; known: hawkeye, "
                                  + ", ".join(KLOPPY_PROVIDERS))
    except CourtsideError:
        raise
    except Exception as exc:  # kloppy raises many kinds; name the file and the reason
        raise DataSourceError(source, f"kloppy could not read it as {prov}: {exc}") from None
    return samples_from_kloppy(ds, "hawkeye" if prov == "hawkeye-kloppy" else prov, source)


def _need(value: str | None, provider: str, flag: str) -> str:
    if not value:
        raise DataSourceError(provider, f"this provider needs {flag} FILE")
    return value


# --- Courtside ---------------------------------------------------------------------------------
def load_sequence(path: str | Path) -> Samples:
    """The ground-truth tracks of a Courtside sequence directory (or any `open_dataset` format).

    Raises:
        DataSourceError: the dataset reader is not available or the sequence has no ground truth.
    """
    try:
        from perception.io.dataset import open_dataset
    except ImportError as exc:
        raise DataSourceError(str(path), f"perception.io.dataset is not available ({exc})") from None
    from perception.geometry.courts import get_court

    ds = open_dataset(path)
    cols = {k: [] for k in ("t", "player_id", "x", "y", "on_field", "team")}
    skipped = 0
    t0_us = None
    for i in range(len(ds)):
        try:
            gt = ds.ground_truth(i)  # ground truth only: the clouds and images are not read
        except SensorFileError as exc:
            log.warning("skipping frame %d: %s", i, exc)
            skipped += 1
            continue
        if gt is None:
            continue
        n = len(gt.player_ids)
        if t0_us is None:
            t0_us = int(gt.t_capture_us)
        cols["t"].extend([(int(gt.t_capture_us) - t0_us) / 1e6] * n)  # seconds since the first frame
        cols["player_id"].extend(np.asarray(gt.player_ids, np.int64).tolist())
        cols["x"].extend(gt.boxes[:, 0].tolist())
        cols["y"].extend(gt.boxes[:, 1].tolist())
        cols["on_field"].extend(np.asarray(gt.on_court, bool).tolist())
        teams = gt.teams if gt.teams is not None else np.full(n, -1)
        cols["team"].extend(np.asarray(teams, np.int64).tolist())
    if not cols["t"]:
        raise DataSourceError(str(path), "the sequence has no ground-truth tracks")
    df = pd.DataFrame(cols)
    try:
        court = get_court(ds.rig.court)
        size = (court.length, court.width)
    except Exception:  # an unknown court name: fall back to the players' extent
        size = (float(np.ptp(df["x"]) + 2), float(np.ptp(df["y"]) + 2))
    if skipped:
        log.warning("%s: %d frame(s) with unreadable ground truth skipped", path, skipped)
    return Samples(df, None, size, str(path), rate_hz=float(ds.rig.rate_hz))


def _recorded_clock(codec, env, path):
    """The game clock of a recorded Stats envelope (schema v5), None without one; a bad one is logged and skipped."""
    from perception.errors import ProtocolError

    try:
        return codec.decode_clock(env.stats, env.capture_time_us)
    except ProtocolError as exc:  # a bad clock: one line, the last period is kept
        log.warning("%s: a recorded game clock at %d us skipped: %s", path, env.capture_time_us, exc)
        return None


def load_recording(path: str | Path) -> Samples:
    """The confirmed / regained tracks of a Courtside server recording (``perception.io.recording``).

    A player is on the field while inside the recorded court's rectangle. The period of each sample is the
    recorded game clock's (v5 Stats: the period in play, 0 out of play: before the game, the breaks, after
    its end); a recording without a clock is one period.

    Raises:
        SensorFileError: not a recording; DataSourceError: it holds no player frames.
    """
    from perception.io import wire as codec
    from perception.io.recording import RecordingReader

    reader = RecordingReader(path)
    try:
        hello = reader.hello
        length, width = float(hello.court.length_m or 28.0), float(hello.court.width_m or 15.0)
        teams = {int(p.player_id): int(p.team) for p in hello.roster if hasattr(p, "team")}
        cols = {k: [] for k in ("t", "player_id", "x", "y", "period")}
        t0_us, period, clocked = None, 1, False
        for env in reader.envelopes():
            kind = env.WhichOneof("payload")
            if kind == "stats":
                clock = _recorded_clock(codec, env, path)
                if clock is not None:
                    period, clocked = (clock.period if clock.in_play else 0), True
            if kind != "frame":
                continue
            tracks, _poses = codec.frame_to_tracks_poses(env.frame, env.capture_time_us)
            if t0_us is None:
                t0_us = int(env.capture_time_us)
            t = (int(env.capture_time_us) - t0_us) / 1e6
            for tr in tracks.confirmed():
                cols["t"].append(t)
                cols["player_id"].append(int(tr.track_id))
                cols["x"].append(float(tr.box[0]))
                cols["y"].append(float(tr.box[1]))
                cols["period"].append(period)
        rate = float(hello.rate_hz) or None
    finally:
        reader.close()
    if not cols["t"]:
        raise DataSourceError(str(path), "the recording holds no player frames")
    df = pd.DataFrame(cols)
    if clocked:
        log.info("%s: periods from the recorded game clock: %s", path, sorted(set(cols["period"])))
    df["on_field"] = (df["x"].abs() <= length / 2) & (df["y"].abs() <= width / 2)
    if teams:
        df["team"] = df["player_id"].map(teams).fillna(-1).astype(np.int64)
    return Samples(df, None, (length, width), str(path), rate_hz=rate)


def load_table(path: str | Path, provider: str | None = None,
               field_size: tuple[float, float] = (28.0, 15.0)) -> Samples:
    """A samples table from CSV or Parquet (columns as in the module docstring).

    Raises:
        DataSourceError: unreadable file or missing columns.
    """
    p = Path(path)
    try:
        df = pd.read_parquet(p) if p.suffix.lower() in (".parquet", ".pq") else pd.read_csv(p)
    except FileNotFoundError:
        raise DataSourceError(str(p), "no such file") from None
    except Exception as exc:
        raise DataSourceError(str(p), f"not a readable table ({exc})") from None
    missing = [c for c in ("t", "player_id", "x", "y") if c not in df.columns]
    if missing:
        raise DataSourceError(str(p), f"missing column(s) {missing}")
    return Samples(df, provider, field_size, str(p))


def load_source(source: str | Path, provider: str | None = None, meta: str | None = None,
                extra: str | None = None) -> Samples:
    """Load any supported source (see the module docstring); ``provider`` picks a provider reader.

    Raises:
        DataSourceError: the source cannot be read.
    """
    p = Path(source)
    prov = (provider or "").lower() or None
    if prov == "hawkeye" or (prov is None and (p.name.endswith(".samples.centroids")
                                               or (p.is_dir() and any(p.glob("*.samples.centroids"))))):
        return load_hawkeye_centroids(p, meta)
    if prov is not None and prov not in ("courtside", "table"):
        return load_kloppy(prov, str(p), meta, extra)
    if p.is_dir():
        return load_sequence(p)
    if p.suffix.lower() in (".csv", ".parquet", ".pq"):
        return load_table(p)
    if p.is_file():
        with open(p, "rb") as f:
            head = f.read(8)
        if head == b"CSREC\x00\x01\n":  # server.recorder.MAGIC
            return load_recording(p)
    if not p.exists():
        raise DataSourceError(str(p), "no such file or directory")
    raise DataSourceError(str(p), "unknown source: give --provider, a sequence directory or a .csv/.parquet table")
