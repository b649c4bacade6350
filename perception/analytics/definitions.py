"""What each statistic means, shared by the live engine and the batch path.

A player's samples are cut into *segments* (a gap longer than ``max_gap_s`` or a new period ends one;
shorter gaps are filled by linear interpolation on the frame clock). Positions are smoothed per segment
(`perception.analytics.smoothing`). Between consecutive smoothed samples ``i - 1, i`` of a segment is an
*interval* with::

    dt_i = t_i - t_{i-1}    ds_i = |s_i - s_{i-1}|    v_i = ds_i / dt_i   (v capped at speed_cap, ds = v dt)
    a_i  = (v_i - v_{i-1}) / dt_i                       (defined from the second interval of a segment)

An interval *counts* when its end sample is on the field. Over counted intervals:

- playing time = sum dt; distance = sum ds; mean speed = distance / playing time; m/min = 60 x that.
- speed zone z (edges e_z <= v < e_{z+1}): time and distance; jog time: jog_lo <= v < jog_hi; HSR
  (high-speed running) time and distance: v >= hsr_mps (the player's own, ``AnalyticsConfig.for_player``).
- sprint: a run of consecutive counted intervals with v > sprint_mps lasting >= sprint_min_s; its time
  and distance count in full and it counts once.
- acceleration / deceleration: a run with a >= accel_mps2 (a <= -accel_mps2) lasting >= accel_min_s.
- held speed (the speed shown as "current"): at each counted interval, the mean of v over the last K
  counted intervals of its run (K = round(top_speed_hold_s x rate), at least 1; fewer at the start of a
  run, which a segment end or an uncounted interval begins anew) — rule "mean", the default: the 1-s
  average speed — or their min (rule "min": the speed held throughout).
- top speed: the peak of the held speed, so it is never below a current speed that was shown; 0 when
  no interval counted. (On Hawk-Eye data the 1-s "mean" tracked the provider's own top speed within
  0.12 m/s after 10 Hz + 5 cm noise; "min" over 0.5 s was off by up to 0.35 m/s.) With
  ``top_speed_full_hold`` (off by default) only a held speed over a full K intervals sets it — the best 1-s
  mean in the strict sense: a run's first K - 1 intervals, a mean over less than the hold, do not, so a few
  fast steps where a segment begins are no top speed (a current speed shown there may then exceed it; 0 when
  no run is K intervals long).
- heatmap: dt added to the grid bin of s_i (bins of heatmap_bin_m from -L/2, -W/2; points outside
  the field go to the edge bin), so its mass equals the playing time; mean position: dt-weighted mean of s_i.
- current speed: the held speed of the last counted interval.

A raw step between two observations of a player faster than ``jump_mps`` (beyond any human sprint) is a
position jump — a re-identification, a swap or a wrapped replay — not running: the segment ends there,
so the jump is neither smoothed into a sprint nor counted as distance.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["EPS_S", "hold_intervals", "held_speeds", "full_holds", "Grid"]

EPS_S = 1e-6  # tolerance on dwell comparisons (10 x 0.1 s sums to 0.9999999...)


def hold_intervals(hold_s: float, rate_hz: float) -> int:
    """K, the number of consecutive intervals a top speed must be held."""
    return max(1, int(round(hold_s * rate_hz)))


def held_speeds(v: np.ndarray, counted: np.ndarray, k: int, rule: str = "mean") -> np.ndarray:
    """The held speed at each interval (NaN where ``counted`` is False): the mean (or min) of ``v`` over
    the last ``k`` counted intervals of its run of consecutive counted intervals."""
    v = np.asarray(v, np.float64)
    counted = np.asarray(counted, bool) & np.isfinite(v)
    n = len(v)
    out = np.full(n, np.nan)
    if n == 0 or not counted.any():
        return out
    idx = np.arange(n)
    starts = np.maximum.accumulate(np.where(counted & ~np.concatenate([[False], counted[:-1]]), idx, 0))
    first = np.maximum(idx - k + 1, starts)
    if rule == "min":
        acc = v.copy()
        for d in range(1, k):
            prev = np.concatenate([np.full(d, np.inf), v[:-d]])
            acc = np.where(idx - d >= first, np.minimum(acc, prev), acc)
    else:
        c = np.concatenate([[0.0], np.cumsum(np.where(counted, v, 0.0))])
        acc = (c[idx + 1] - c[first]) / (idx - first + 1)
    out[counted] = acc[counted]
    return out


def full_holds(counted: np.ndarray, k: int) -> np.ndarray:
    """Per interval whether it ends a full hold: counted, with at least ``k`` consecutive counted intervals of
    its run up to it (``held_speeds``' mean is then over ``k`` intervals)."""
    counted = np.asarray(counted, bool)
    idx = np.arange(len(counted))
    starts = np.maximum.accumulate(np.where(counted & ~np.concatenate([[False], counted[:-1]]), idx, 0))
    return counted & (idx - starts + 1 >= k)


class Grid:
    """The heatmap grid over a field of ``length`` x ``width`` metres centred on the origin."""

    def __init__(self, length: float, width: float, bin_m: float):
        self.length = float(length)
        self.width = float(width)
        self.bin_m = float(bin_m)
        self.nx = max(1, int(math.ceil(self.length / self.bin_m - 1e-9)))
        self.ny = max(1, int(math.ceil(self.width / self.bin_m - 1e-9)))
        self.hl = self.length / 2.0
        self.hw = self.width / 2.0

    def index(self, x: float, y: float) -> tuple[int, int]:
        """The bin of one point (clipped into the grid)."""
        ix = min(max(math.floor((x + self.hl) / self.bin_m), 0), self.nx - 1)
        iy = min(max(math.floor((y + self.hw) / self.bin_m), 0), self.ny - 1)
        return ix, iy

    def indices(self, xy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The bins of (N, 2) points (clipped into the grid)."""
        ix = np.clip(np.floor((xy[:, 0] + self.hl) / self.bin_m), 0, self.nx - 1).astype(np.int64)
        iy = np.clip(np.floor((xy[:, 1] + self.hw) / self.bin_m), 0, self.ny - 1).astype(np.int64)
        return ix, iy

    def empty(self) -> np.ndarray:
        return np.zeros((self.nx, self.ny))
