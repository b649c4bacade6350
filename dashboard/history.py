"""The position history a dashboard keeps: one record per received frame (confirmed players only).

    hist = PositionHistory(court_size=(28.0, 15.0))
    hist.append(t_us, frame_id, ids, xy)          # from a decoded Frame
    hist.track_frames()                           # -> list[TrackFrame] for perception.analytics

Times are int64 microseconds (capture time); the analytics get seconds since the first frame.
"""

from __future__ import annotations

import threading
from dataclasses import dataclass

import numpy as np

from perception.analytics.engine import TrackFrame
from perception.errors import ProtocolError

__all__ = ["FrameRecord", "PositionHistory", "ON_COURT_STATUSES"]

ON_COURT_STATUSES = (1, 3)  # TrackStatus CONFIRMED, REGAINED (the ones the analytics count)


@dataclass(frozen=True)
class FrameRecord:
    """One frame of player positions."""

    t_us: int  # capture time, microseconds
    frame_id: int
    ids: np.ndarray  # (P,) int64 player ids (confirmed / regained only)
    xy: np.ndarray  # (P, 2) float64 court frame, metres
    on_field: np.ndarray  # (P,) bool: inside the court rectangle
    period: int = -1  # the game clock's period in play; 0 = out of play (before, breaks, after); -1 = no clock


class PositionHistory:
    """A thread-safe, bounded list of `FrameRecord` (the reader appends, views read copies).

    Args:
        court_size: (length, width) metres; a player is on the field inside that centred rectangle.
        max_frames: oldest frames are dropped beyond this (10 Hz: 216 000 = 6 hours).
    """

    def __init__(self, court_size: tuple[float, float] = (28.0, 15.0), max_frames: int = 216_000):
        self.court_size = (float(court_size[0]), float(court_size[1]))
        self.max_frames = int(max_frames)
        self._frames: list[FrameRecord] = []
        self._lock = threading.Lock()
        self.generation = 0  # +1 on every reset (a new game / time going backwards)
        self.dropped = 0  # frames refused (repeated time)
        self.trimmed = 0  # frames dropped at the front (max_frames)

    def __len__(self) -> int:
        return len(self._frames)

    def reset(self, court_size: tuple[float, float] | None = None) -> None:
        """Forget everything (a new game)."""
        with self._lock:
            self._frames = []
            if court_size is not None:
                self.court_size = (float(court_size[0]), float(court_size[1]))
            self.generation += 1

    def append(self, t_us: int, frame_id: int, ids, xy, period: int = -1) -> bool:
        """Add one frame.

        Args:
            t_us: capture time (microseconds); a time before the last one starts a new history.
            frame_id: the frame's id.
            ids: (P,) player ids; xy: (P, 2) positions in metres.
            period: the game clock's period then (0: out of play; -1: the stream has no clock).
        Returns:
            True when stored, False when refused (the same capture time as the last frame).
        Raises:
            ProtocolError: shapes disagree or positions are not finite.
        """
        ids = np.asarray(ids, dtype=np.int64).reshape(-1)
        xy = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
        if len(ids) != len(xy):
            raise ProtocolError("frame.players", f"{len(ids)} ids but {len(xy)} positions")
        if not np.all(np.isfinite(xy)):
            raise ProtocolError("frame.players.position_mm", "non-finite position")
        hl, hw = self.court_size[0] / 2, self.court_size[1] / 2
        on = (np.abs(xy[:, 0]) <= hl) & (np.abs(xy[:, 1]) <= hw)
        rec = FrameRecord(int(t_us), int(frame_id), ids, xy, on, int(period))
        with self._lock:
            if self._frames and rec.t_us <= self._frames[-1].t_us:
                if rec.t_us == self._frames[-1].t_us:
                    self.dropped += 1
                    return False
                self._frames = []  # time went backwards: a new game or a replay restarting
                self.generation += 1
            self._frames.append(rec)
            if len(self._frames) > self.max_frames:
                cut = len(self._frames) - self.max_frames
                del self._frames[:cut]
                self.trimmed += cut
                self.generation += 1  # the analytics must restart from the new first frame
        return True

    def frames(self, upto: int | None = None, period: int | None = None) -> list[FrameRecord]:
        """A copy of the records (the first ``upto`` when given; only those of clock ``period`` when given)."""
        with self._lock:
            out = list(self._frames if upto is None else self._frames[:upto])
        return out if period is None else [r for r in out if r.period == period]

    def periods(self) -> list[int]:
        """The game clock's periods in play seen in the records, in order (empty: no clock)."""
        return sorted({r.period for r in self.frames() if r.period > 0})

    @property
    def t0_us(self) -> int | None:
        """Capture time of the first record (the analytics' time origin)."""
        with self._lock:
            return self._frames[0].t_us if self._frames else None

    def player_ids(self) -> list[int]:
        """Every player id seen, sorted."""
        seen: set[int] = set()
        for rec in self.frames():
            seen.update(rec.ids.tolist())
        return sorted(seen)

    def track_frames(self, upto: int | None = None, start: int = 0, period_s: float = 0.0) -> list[TrackFrame]:
        """The records as analytics input (seconds since the first record).

        Args:
            upto: use only the first ``upto`` records (None: all).
            start: skip the first ``start`` records (incremental feeding).
            period_s: > 0 splits a game without a clock into periods of this length (period 1, 2, ...); records
                with the game clock's period keep it (0 for the time out of play).
        """
        frames = self.frames(upto)
        if not frames:
            return []
        t0 = frames[0].t_us
        out = []
        for rec in frames[start:]:
            t = (rec.t_us - t0) / 1e6
            per = rec.period if rec.period >= 0 else int(t // period_s) + 1 if period_s > 0 else 1
            out.append(TrackFrame(t=t, ids=rec.ids, xy=rec.xy, on_field=rec.on_field, period=per))
        return out

    def samples(self, upto: int | None = None, since_s: float | None = None,
                period: int | None = None) -> dict[str, np.ndarray]:
        """Column arrays (t seconds, player_id, x, y, on_field) for `perception.analytics.batch_stats`.

        Args:
            upto: the first ``upto`` records only.
            since_s: only records at or after this time (seconds since the first record).
            period: only the records of this clock period.
        """
        frames = self.frames(upto)
        t0 = frames[0].t_us if frames else 0  # times stay relative to the game's first record
        if period is not None:
            frames = [r for r in frames if r.period == period]
        if since_s is not None:  # records are in time order: find the first one from the end
            cut = t0 + since_s * 1e6 - 1e-3
            i = len(frames)
            while i > 0 and frames[i - 1].t_us >= cut:
                i -= 1
            frames = frames[i:]
        n = [len(r.ids) for r in frames]
        t = np.repeat([(r.t_us - t0) / 1e6 for r in frames], n) if frames else np.zeros(0)
        if not frames:
            return {"t": t, "player_id": np.zeros(0, np.int64), "x": np.zeros(0), "y": np.zeros(0),
                    "on_field": np.zeros(0, bool)}
        xy = np.concatenate([r.xy for r in frames])
        return {"t": t, "player_id": np.concatenate([r.ids for r in frames]), "x": xy[:, 0], "y": xy[:, 1],
                "on_field": np.concatenate([r.on_field for r in frames])}

    def trails(self, seconds: float = 5.0, upto: int | None = None, period: int | None = None) -> dict[int, np.ndarray]:
        """Each player's last ``seconds`` of positions (of clock ``period`` when given): id -> (K, 2), oldest first."""
        frames = self.frames(upto, period)
        if not frames:
            return {}
        t_end = frames[-1].t_us - int(seconds * 1e6)
        out: dict[int, list] = {}
        for rec in frames[::-1]:
            if rec.t_us < t_end:
                break
            for pid, p in zip(rec.ids.tolist(), rec.xy, strict=True):
                out.setdefault(pid, []).append(p)
        return {pid: np.asarray(v[::-1]) for pid, v in out.items()}
