"""Motion from sampled trajectories (recorded tracking data, CSV files).

``SampledMotion`` holds positions on a common time grid with gaps (NaN = not in the data) and
answers ``state(t)`` by linear interpolation between the two samples around t. A person is present
at t only when both samples exist, are at most ``max_gap_s`` apart and imply no jump faster than
``max_speed`` (12 m/s) (so people who are missing in
the data are absent in the simulation). Velocities come from the data by central differences
(one-sided at the ends of a run of samples); the heading follows the velocity when the person moves
faster than 2 m/s and turns towards the focus (the ball, where the data has it) below, blending in
between, at most ``TURN_RATE`` = 7 rad/s; without a focus a slow person's heading is held.

Actions (hints for the body animator; the data has none, so they are simulated): stand below
0.3 m/s, turn while the heading swings faster than 1.5 rad/s below 2.5 m/s, and — seeded, about every
40 s per person for each — a jump (0.8 s, below 4 m/s) and arms up (1.2 s, below 2.5 m/s).

CSV format (``csv:<file>``): a header row with ``t`` (seconds), ``player_id`` (integer), ``x``, ``y``
(court frame, metres) and optionally ``team`` (0, 1, 2 = official); one row per person and sample.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from perception.errors import DataSourceError
from perception.geometry.courts import Court, get_court
from perception.sim.motion import (
    ACTION_ARMS_UP,
    ACTION_JUMP,
    ACTION_LOCOMOTION,
    ACTION_STAND,
    ACTION_TURN,
    MotionState,
    PlayerInfo,
)

__all__ = ["SampledMotion", "load_csv_motion", "TURN_RATE"]

TURN_RATE = 7.0  # rad/s, fastest change of a heading


class SampledMotion:
    """Trajectories sampled on a time grid.

    Args:
        court: the court the positions are on.
        players: roster, one entry per column of ``xy``.
        times: (T,) float64 sample times, strictly increasing (s; rebased so the first is 0).
        xy: (T, P, 2) float64 court-frame positions, NaN where a person is not in the data.
        max_gap_s: samples further apart than this are not interpolated (None: 2.5 x the median step).
        source: name for error messages.
        max_speed: consecutive samples implying a faster move (m/s) are not linked (counted in
            ``glitches``), as providers sometimes jump when a player re-enters their view.
        action_seed: seed of the simulated jumps / arms-up (None: no simulated actions).
        focus: (T, 2) what slow people face (the ball), NaN where unknown; None: hold the heading.

    Raises:
        DataSourceError: shapes disagree, fewer than two samples, or times not increasing.
    """

    def __init__(self, court: Court, players: tuple[PlayerInfo, ...], times: np.ndarray, xy: np.ndarray,
                 max_gap_s: float | None = None, source: str = "samples", max_speed: float = 12.0,
                 action_seed: int | None = 0, focus: np.ndarray | None = None):
        times = np.asarray(times, np.float64)
        xy = np.asarray(xy, np.float64)
        if xy.ndim != 3 or xy.shape[0] != times.shape[0] or xy.shape[1] != len(players) or xy.shape[2] != 2:
            raise DataSourceError(source, f"positions of shape {xy.shape} do not match {times.shape[0]} times x "
                                          f"{len(players)} players x 2")
        if times.shape[0] < 2:
            raise DataSourceError(source, "needs at least two samples")
        if np.any(np.diff(times) <= 0):
            raise DataSourceError(source, "sample times must be strictly increasing")
        self.court = court
        self.players = tuple(players)
        self.source = source
        self._t = times - times[0]
        self._xy = xy
        self.duration_s = float(self._t[-1])
        steps = np.diff(self._t)
        self.max_gap_s = float(max_gap_s if max_gap_s is not None else 2.5 * np.median(steps))
        self._ids = np.array([p.player_id for p in self.players], np.int64)
        self._valid = np.all(np.isfinite(xy), axis=2)  # (T, P)
        # a pair of samples (k, k+1) can be interpolated when both exist and are close in time
        self._link = self._valid[:-1] & self._valid[1:] & (steps <= self.max_gap_s + 1e-9)[:, None]
        # a jump faster than max_speed between two samples is a tracking glitch: not interpolated
        jump = np.linalg.norm(np.nan_to_num(xy[1:] - xy[:-1]), axis=2) / steps[:, None]
        self.glitches = int(np.sum(self._link & (jump > max_speed)))
        self._link &= jump <= max_speed
        self._vel = self._velocities()
        self._focus = None if focus is None else np.asarray(focus, np.float64).reshape(-1, 2)
        if self._focus is not None and self._focus.shape[0] != times.shape[0]:
            raise DataSourceError(source, f"focus track of {self._focus.shape[0]} samples for {times.shape[0]} times")
        self._head = self._headings(self._focus)
        rate = np.abs((np.diff(self._head, axis=0) + np.pi) % (2 * np.pi) - np.pi) / steps[:, None]
        self._turn = np.zeros_like(self._valid)
        self._turn[1:] = rate > 1.5
        self._events = self._simulated_events(action_seed)

    @property
    def times(self) -> np.ndarray:
        """(T,) sample times, s from the first sample."""
        return self._t

    @property
    def positions(self) -> np.ndarray:
        """(T, P, 2) the sampled positions, NaN where a person is not in the data."""
        return self._xy

    @property
    def focus(self) -> np.ndarray | None:
        """(T, 2) what slow people face (the ball), NaN where unknown; None when there is none."""
        return self._focus

    def _velocities(self) -> np.ndarray:
        """(T, P, 2) central differences over linked neighbours, one-sided at run ends, 0 if isolated."""
        t, xy = self._t, np.nan_to_num(self._xy)
        T, P = self._valid.shape
        prev_ok = np.zeros((T, P), bool)
        next_ok = np.zeros((T, P), bool)
        prev_ok[1:] = self._link
        next_ok[:-1] = self._link
        i = np.arange(T)
        lo = np.where(prev_ok, i[:, None] - 1, i[:, None])
        hi = np.where(next_ok, i[:, None] + 1, i[:, None])
        cols = np.arange(P)[None, :]
        dt = t[hi] - t[lo]
        d = xy[hi, cols] - xy[lo, cols]
        return np.where((dt > 0)[..., None], d / np.maximum(dt, 1e-9)[..., None], 0.0)

    def _headings(self, focus: np.ndarray | None) -> np.ndarray:
        """(T, P) facing direction: the velocity direction when moving faster than ~2 m/s, turning
        towards the focus (the ball) when slower -- or held where there is no focus -- at most
        TURN_RATE rad/s."""
        v = self._vel
        speed = np.hypot(v[..., 0], v[..., 1])
        ang = np.arctan2(v[..., 1], v[..., 0])
        T, P = speed.shape
        head = np.zeros((T, P))
        first = np.nan_to_num(self._xy[0, :, 0])
        cur = np.where(first > 0, np.pi, 0.0)
        xy = np.nan_to_num(self._xy)
        dts = np.concatenate([[0.0], np.diff(self._t)])
        for k in range(T):
            if focus is not None and np.all(np.isfinite(focus[k])):
                to = focus[k][None, :] - xy[k]
                base = np.arctan2(to[:, 1], to[:, 0])
            else:
                base = cur
            wv = np.clip((speed[k] - 0.7) / 1.3, 0.0, 1.0)
            want = base + wv * ((ang[k] - base + np.pi) % (2 * np.pi) - np.pi)
            if k == 0:
                cur = want
            else:
                step = TURN_RATE * dts[k]
                cur = cur + np.clip((want - cur + np.pi) % (2 * np.pi) - np.pi, -step, step)
            cur = (cur + np.pi) % (2 * np.pi) - np.pi
            head[k] = cur
        return head

    def _simulated_events(self, seed: int | None) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(column, start, end, action) arrays of simulated jumps and arms-up, seeded."""
        cols, t0, t1, act = [], [], [], []
        if seed is not None and self.duration_s > 0:
            rng = np.random.default_rng([int(seed), 0x5A3D])
            for c in range(len(self._ids)):
                for action, dur in ((ACTION_JUMP, 0.8), (ACTION_ARMS_UP, 1.2)):
                    t = float(rng.exponential(40.0))
                    while t < self.duration_s:
                        cols.append(c)
                        t0.append(t)
                        t1.append(t + dur)
                        act.append(action)
                        t += dur + float(rng.exponential(40.0))
        return (np.array(cols, np.int64), np.array(t0), np.array(t1), np.array(act, np.int64))

    def state(self, t: float) -> MotionState:
        """Everybody at time ``t`` (s from the first sample); outside the data nobody is present."""
        t = float(t)
        T = self._t.shape[0]
        k = int(np.clip(np.searchsorted(self._t, t, side="right") - 1, 0, T - 2))
        t0, t1 = self._t[k], self._t[k + 1]
        w = (t - t0) / (t1 - t0)
        inside = -1e-9 <= t <= self.duration_s + 1e-9
        w = float(np.clip(w, 0.0, 1.0))
        present = self._link[k].copy() if inside else np.zeros(len(self._ids), bool)
        if inside and w <= 1e-9:  # exactly on a sample
            present |= self._valid[k]
        elif inside and w >= 1 - 1e-9:
            present |= self._valid[k + 1]
        a, b = np.nan_to_num(self._xy[k]), np.nan_to_num(self._xy[k + 1])
        a = np.where(self._valid[k][:, None], a, b)
        b = np.where(self._valid[k + 1][:, None], b, a)
        xy = (1 - w) * a + w * b
        vel = (1 - w) * self._vel[k] + w * self._vel[k + 1]
        h0, h1 = self._head[k], self._head[k + 1]
        dh = (h1 - h0 + np.pi) % (2 * np.pi) - np.pi
        heading = (h0 + w * dh + np.pi) % (2 * np.pi) - np.pi
        speed = np.hypot(vel[:, 0], vel[:, 1])
        action = np.where(speed < 0.3, ACTION_STAND, ACTION_LOCOMOTION).astype(np.int64)
        turn = self._turn[k + 1] if w >= 0.5 else self._turn[k]
        action[turn & (speed < 2.5)] = ACTION_TURN
        cols, e0, e1, eact = self._events
        on = (e0 <= t) & (t < e1)
        if on.any():
            limit = np.where(eact[on] == ACTION_JUMP, 4.0, 2.5)
            c = cols[on]
            ok = speed[c] < limit
            action[c[ok]] = eact[on][ok]
        return MotionState(t=t, ids=self._ids.copy(), xy=xy, velocity=vel, heading=heading, present=present,
                           action=action)


def load_csv_motion(path: str | Path, court: str | None = None, seed: int = 0) -> SampledMotion:
    """Read a ``csv:<file>`` motion source (see the module docstring).

    Args:
        path: the CSV file.
        court: court name (None: basketball).
        seed: seed of the simulated actions.

    Returns:
        A ``SampledMotion``.

    Raises:
        DataSourceError: missing file or column, non-numeric values, or a person twice at one time.
    """
    import pandas as pd

    path = Path(path)
    src = f"csv:{path}"
    if not path.is_file():
        raise DataSourceError(src, "file not found")
    try:
        df = pd.read_csv(path)
    except Exception as exc:  # pandas raises many kinds
        raise DataSourceError(src, f"cannot parse CSV: {exc}") from None
    df.columns = [str(c).strip() for c in df.columns]
    for col in ("t", "player_id", "x", "y"):
        if col not in df.columns:
            raise DataSourceError(src, f"missing column '{col}' (have: {', '.join(df.columns)})")
    cols = ["t", "player_id", "x", "y"] + (["team"] if "team" in df.columns else [])
    try:
        num = df[cols].apply(pd.to_numeric, errors="raise")
    except (ValueError, TypeError) as exc:
        raise DataSourceError(src, f"non-numeric value: {exc}") from None
    if num.isna().any().any():
        bad = num.columns[num.isna().any()].tolist()
        raise DataSourceError(src, f"empty values in column(s) {', '.join(bad)}")
    if num.duplicated(["t", "player_id"]).any():
        row = int(np.flatnonzero(num.duplicated(["t", "player_id"]).to_numpy())[0]) + 2
        raise DataSourceError(src, f"line {row}: the same player_id twice at one time")
    try:
        court_obj = get_court(court or "basketball")
    except KeyError as exc:
        raise DataSourceError(src, str(exc)) from None
    times = np.unique(num["t"].to_numpy(np.float64))
    pids = np.unique(num["player_id"].to_numpy(np.int64))
    ti = np.searchsorted(times, num["t"].to_numpy(np.float64))
    pi = np.searchsorted(pids, num["player_id"].to_numpy(np.int64))
    xy = np.full((len(times), len(pids), 2), np.nan)
    xy[ti, pi, 0] = num["x"].to_numpy(np.float64)
    xy[ti, pi, 1] = num["y"].to_numpy(np.float64)
    teams = {}
    if "team" in num.columns:
        for pid, team in zip(num["player_id"].astype(int), num["team"].astype(int), strict=True):
            teams.setdefault(pid, team)
    roster = tuple(PlayerInfo(player_id=int(p), team=int(teams.get(int(p), k % 2)), number=int(p) % 100)
                   for k, p in enumerate(pids))
    return SampledMotion(court_obj, roster, times, xy, source=src, action_seed=seed)
