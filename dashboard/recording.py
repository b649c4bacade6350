"""Recorded mode: a server recording (``server.recorder``) or a sequence directory as a `Recorded` game.

    game = load_recorded("game.csrec")        # or a sequence directory
    game.history, game.roster, game.court, game.rate_hz
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from dashboard.history import ON_COURT_STATUSES, PositionHistory
from dashboard.stream_client import court_of, roster_of
from perception.errors import DataSourceError, SensorFileError

__all__ = ["Recorded", "load_recorded"]


@dataclass
class Recorded:
    """A whole recorded game in memory."""

    source: str
    history: PositionHistory
    roster: dict[int, dict]  # player_id -> {"team", "number", "name"}
    court: dict  # see dashboard.stream_client.court_of
    rate_hz: float
    skipped: int = 0  # unreadable frames skipped


def _from_recording(path: Path) -> Recorded:
    from server import codec
    from server.recorder import RecordingReader

    reader = RecordingReader(path)
    try:
        court = court_of(reader.hello)
        hist = PositionHistory((court["length"], court["width"]))
        skipped, period = 0, -1  # the game clock's period of the frames (v5 Stats; -1: no clock)
        for env in reader.envelopes():
            kind = env.WhichOneof("payload")
            if kind == "stats":
                period = _clock_period(codec, env, period)
            if kind != "frame":
                continue
            try:
                a = codec.decode_frame(env.frame)
            except Exception:  # noqa: BLE001 - a bad frame is counted and skipped
                skipped += 1
                continue
            keep = np.isin(a.status, ON_COURT_STATUSES)
            hist.append(env.capture_time_us, a.frame_id, a.ids[keep], a.position[keep, :2], period)
        rate = float(reader.hello.rate_hz) or 10.0
        return Recorded(str(path), hist, roster_of(reader.hello), court, rate, skipped)
    finally:
        reader.close()


def _clock_period(codec, env, last: int) -> int:
    """The period in play of a recorded Stats' game clock (0: out of play); ``last`` when it has none or a bad one."""
    try:
        clock = codec.decode_clock(env.stats, env.capture_time_us)
    except Exception:  # noqa: BLE001 - a bad clock keeps the last period
        return last
    if clock is None:
        return last
    return clock.period if clock.in_play else 0


def _from_sequence(path: Path) -> Recorded:
    from perception.geometry.courts import get_court
    from perception.io.dataset import open_dataset

    ds = open_dataset(path)
    try:
        c = get_court(ds.rig.court)
        court = {"name": c.name, "length": float(c.length), "width": float(c.width),
                 "lines": [np.asarray(pl, np.float64)[:, :2] for pl in c.lines]}
    except Exception:  # noqa: BLE001 - an unknown court name: a default basketball rectangle
        court = court_of(None)
    hist = PositionHistory((court["length"], court["width"]))
    roster: dict[int, dict] = {}
    skipped = 0
    for i in range(len(ds)):
        try:
            gt = ds.ground_truth(i)
        except SensorFileError:
            skipped += 1
            continue
        if gt is None:
            continue
        ids = np.asarray(gt.player_ids, np.int64)
        if gt.teams is not None:
            for pid, team in zip(ids.tolist(), np.asarray(gt.teams).tolist(), strict=False):
                roster.setdefault(pid, {"team": int(team), "number": pid, "name": ""})
        hist.append(int(gt.t_capture_us), i, ids, np.asarray(gt.boxes)[:, :2])
    if not len(hist):
        raise DataSourceError(str(path), "the sequence has no ground-truth tracks")
    return Recorded(str(path), hist, roster, court, float(ds.rig.rate_hz or 10.0), skipped)


def load_recorded(path: str | Path) -> Recorded:
    """Open a recording file or a sequence directory.

    Raises:
        DataSourceError: missing path or no player frames; SensorFileError: not a recording.
    """
    p = Path(path)
    if not p.exists():
        raise DataSourceError(str(p), "no such file or directory")
    rec = _from_sequence(p) if p.is_dir() else _from_recording(p)
    if not len(rec.history):
        raise DataSourceError(str(p), "no player frames")
    return rec
