"""A track's team between the two teams as segments split at change points (a CUSUM on its kit evidence).

Each crop's colour is projected on the axis between the two teams' kit centres and scaled so that team 0's
kit reads -1 and team 1's +1 (``side_score``); a frame's evidence is the median over the track's crops,
clipped to ``±clip``. A new track has no team until its summed evidence reaches ``start`` either way (no
team until the evidence is sure). Then a one-sided CUSUM watches for the other team: ``S = max(0, S + x -
drift)`` with ``x`` the evidence towards the other team; when ``S`` reaches ``threshold`` the track changes
team, and the change is dated to the frame the run of contrary evidence began (where ``S`` last left 0).
Live, the team changes at the detection (the lag is the frames from the change point to the detection,
``lags``); a recorded game is relabelled backward from the change point (``team_at``), the first team
covers the frames before it was sure, and a segment shorter than ``min_segment`` between two of the other
team is undone (a few seconds of an occluding opponent's kit, not a tracker swap).
"""

from __future__ import annotations

from bisect import bisect_right
from dataclasses import dataclass, field

import numpy as np

__all__ = ["SegmentConfig", "SideSegments", "side_score"]

_UNKNOWN = -1


@dataclass(frozen=True)
class SegmentConfig:
    start: float = 3.0  # summed evidence (kit units) that gives a new track its first team
    drift: float = 0.3  # evidence per frame towards the other team that is not yet a change
    threshold: float = 2.5  # the CUSUM's alarm: summed evidence (less drift) towards the other team
    clip: float = 1.5  # a frame's evidence is clipped to this (one odd frame weighs at most this)
    min_segment: int = 40  # recorded: a segment this short between two of the other team is undone (frames)

    def __post_init__(self) -> None:
        from perception.errors import ConfigError

        if self.min_segment < 0:
            raise ConfigError("teams.segments.min_segment", f"must be >= 0, got {self.min_segment!r}")
        for name in ("start", "drift", "threshold", "clip"):
            if not getattr(self, name) > 0:
                raise ConfigError(f"teams.segments.{name}", f"must be > 0, got {getattr(self, name)!r}")


def side_score(cols: np.ndarray, c0: np.ndarray, c1: np.ndarray) -> np.ndarray:
    """(n, 3) colours -> their position on the axis from kit ``c0`` (-1) to kit ``c1`` (+1)."""
    axis = np.asarray(c1, np.float64) - np.asarray(c0, np.float64)
    half = float(np.dot(axis, axis)) / 2.0
    if half <= 0:
        return np.zeros(len(cols))
    mid = (np.asarray(c0, np.float64) + np.asarray(c1, np.float64)) / 2.0
    return (np.asarray(cols, np.float64) - mid) @ axis / half


@dataclass
class SideSegments:
    """One track's team (0 or 1) over time: its change points and the live decision."""

    team: int = _UNKNOWN
    first: int = -1  # the first frame with evidence
    total: float = 0.0  # evidence summed before the first team (+: team 1)
    cusum: float = 0.0
    since: int = -1  # the frame the current run of contrary evidence began
    starts: list[int] = field(default_factory=list)  # frame each segment starts (recorded: backdated)
    teams: list[int] = field(default_factory=list)  # ... and its team
    lags: list[int] = field(default_factory=list)  # frames from each change point to its detection

    def update(self, frame: int, scores: np.ndarray, cfg: SegmentConfig) -> int:
        """Add one frame's crop scores (``side_score``); returns the live team."""
        if len(scores) == 0:
            return self.team
        e = float(np.clip(np.median(scores), -cfg.clip, cfg.clip))
        if self.first < 0:
            self.first = frame
        if self.team == _UNKNOWN:
            self.total += e
            if abs(self.total) >= cfg.start:
                self.team = int(self.total > 0)
                self.starts, self.teams = [self.first], [self.team]
            return self.team
        x = e if self.team == 0 else -e
        if self.cusum == 0.0:
            self.since = frame
        self.cusum = max(0.0, self.cusum + x - cfg.drift)
        if self.cusum >= cfg.threshold:
            self.team = 1 - self.team
            self.starts.append(self.since)
            self.teams.append(self.team)
            self.lags.append(frame - self.since)
            self.cusum = 0.0
        return self.team

    def recorded(self, min_segment: int = 0) -> tuple[list[int], list[int]]:
        """(starts, teams) of the recorded segments: an inner segment shorter than ``min_segment`` frames (a
        few seconds of the other kit between two of the same team) is undone with the change after it; the
        first segment stays whatever its length."""
        starts, teams = self.starts[:1], self.teams[:1]
        i = 1
        while i < len(self.starts):
            if i + 1 < len(self.starts) and self.starts[i + 1] - self.starts[i] < min_segment:
                i += 2  # the segment after it is the team before it again
                continue
            starts.append(self.starts[i])
            teams.append(self.teams[i])
            i += 1
        return starts, teams

    def team_at(self, frame: int, min_segment: int = 0) -> int:
        """The recorded team at ``frame``: relabelled backward from each change point (``recorded``)."""
        if not self.starts:
            return _UNKNOWN
        starts, teams = self.recorded(min_segment) if min_segment > 0 else (self.starts, self.teams)
        return teams[max(0, bisect_right(starts, frame) - 1)]
