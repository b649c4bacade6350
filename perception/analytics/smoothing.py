"""Position smoothers as exact linear operators over a sliding window (the live and batch paths share them).

Every smoother here is linear in the positions, so over a window of ``m`` samples it is an ``m x m``
matrix ``S`` (``smoothed = S @ raw``), made by running the reference algorithm on the columns of the
identity. A segment of ``n >= W`` samples (``W`` odd, lag ``L = (W - 1) / 2``) is smoothed as::

    out[j]            = S[L]      @ raw[j - L : j + L + 1]     for L <= j <= n - 1 - L   (centre row)
    out[:L]           = S[:L]     @ raw[:W]                                             (head rows)
    out[n - L:]       = S[L + 1:] @ raw[n - W:]                                         (tail rows)

and a shorter segment by its own ``S`` of size ``n``. The live engine can therefore give sample ``j``
its final value as soon as sample ``j + L`` arrives (a fixed lag of ``L`` samples), and the batch path
gets exactly the same numbers.

Smoothers (``S`` over a window):

- ``savgol``: least-squares polynomial of order ``p`` (Savitzky-Golay; the centre row is
  ``scipy.signal.savgol_coeffs``, head/tail rows equal ``savgol_filter(mode="interp")``).
- ``butterworth``: zero-phase Butterworth low-pass (``scipy.signal.filtfilt``, odd padding) over the
  window; with a window of >= ~1.5 / cut-off the centre row is the truncated filtfilt impulse response.
- ``kalman``: constant-velocity Kalman filter + Rauch-Tung-Striebel smoother over the window
  (state ``[p, v]``, ``F = [[1, dt], [0, 1]]``, white-acceleration ``Q = q^2 [[dt^4/4, dt^3/2],
  [dt^3/2, dt^2]]``, ``H = [1, 0]``, ``R = r^2``; prior ``p0 = z0``, ``v0 = 0`` with a wide covariance).
- ``none``: the identity (for provider data that is already smoothed).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import lru_cache

import numpy as np
from scipy.signal import butter, filtfilt

from perception.errors import ConfigError

__all__ = ["Smoother", "make_smoother", "window_samples"]


def window_samples(window_s: float, rate_hz: float, min_len: int = 1) -> int:
    """The odd window length in samples for ``window_s`` seconds at ``rate_hz``, at least ``min_len``."""
    w = int(round(window_s * rate_hz))
    w = max(w, min_len, 1)
    return w if w % 2 == 1 else w + 1


def _savgol_matrix(m: int, order: int) -> np.ndarray:
    p = min(order, m - 1)
    u = np.arange(m, dtype=np.float64) - (m - 1) / 2.0
    u = u / max(1.0, (m - 1) / 2.0)
    v = np.vander(u, p + 1, increasing=True)
    return v @ np.linalg.pinv(v)


def _butter_matrix(m: int, rate_hz: float, cutoff_hz: float, order: int) -> np.ndarray:
    if m < 2:
        return np.eye(m)
    wn = min(cutoff_hz / (rate_hz / 2.0), 0.99)
    b, a = butter(order, wn)
    padlen = m - 1  # the longest odd extension the window allows: straight runs stay straight at the ends
    return filtfilt(b, a, np.eye(m), axis=0, padtype="odd", padlen=padlen)


def _kalman_matrix(m: int, rate_hz: float, accel_std: float, meas_std: float) -> np.ndarray:
    dt = 1.0 / rate_hz
    f = np.array([[1.0, dt], [0.0, 1.0]])
    q = accel_std**2 * np.array([[dt**4 / 4, dt**3 / 2], [dt**3 / 2, dt**2]])
    r = meas_std**2
    z = np.eye(m)  # m unit "signals" at once: column k is the response to raw sample k
    xs = np.zeros((m, 2, m))  # filtered state per time, (time, state, signal)
    ps = np.zeros((m, 2, 2))
    xp_all = np.zeros((m, 2, m))
    pp_all = np.zeros((m, 2, 2))
    x = np.zeros((2, m))
    p = np.diag([1e6, 1e4])
    for i in range(m):
        if i == 0:
            xp, pp = x, p
        else:
            xp, pp = f @ x, f @ p @ f.T + q
        k = pp[:, 0] / (pp[0, 0] + r)
        x = xp + np.outer(k, z[i] - xp[0])
        p = pp - np.outer(k, pp[0])
        xs[i], ps[i], xp_all[i], pp_all[i] = x, p, xp, pp
    out = np.zeros((m, m))
    xsm = xs[-1]
    psm = ps[-1]
    out[-1] = xsm[0]
    for i in range(m - 2, -1, -1):
        c = ps[i] @ f.T @ np.linalg.inv(pp_all[i + 1])
        xsm = xs[i] + c @ (xsm - xp_all[i + 1])
        psm = ps[i] + c @ (psm - pp_all[i + 1]) @ c.T
        out[i] = xsm[0]
    return out


@dataclass(frozen=True)
class Smoother:
    """A windowed linear smoother: window ``W`` (odd), lag ``L``, and its matrices.

    Attributes:
        kind: "savgol" | "butterworth" | "kalman" | "none".
        window: W, samples (1 for "none").
        centre: (W,) weights of the centre row.
        head: (L, W) rows for the first L samples of a segment.
        tail: (L, W) rows for the last L samples of a segment.
    """

    kind: str
    window: int
    centre: np.ndarray
    head: np.ndarray
    tail: np.ndarray
    params: tuple = ()
    _cache: dict = field(default_factory=dict, compare=False, repr=False)

    @property
    def lag(self) -> int:
        return (self.window - 1) // 2

    def matrix(self, m: int) -> np.ndarray:
        """The (m, m) operator for a whole segment of m samples (m <= W is the short-segment case)."""
        mat = self._cache.get(m)
        if mat is None:
            mat = _matrix(self.kind, m, *self.params)
            self._cache[m] = mat
        return mat

    def smooth(self, raw: np.ndarray) -> np.ndarray:
        """Smooth one segment ``raw`` (n, D) -> (n, D); the batch reference of the live engine."""
        raw = np.asarray(raw, dtype=np.float64)
        n, w, lag = raw.shape[0], self.window, self.lag
        if self.kind == "none" or n == 0:
            return raw.copy()
        if n < w:
            return self.matrix(n) @ raw
        out = np.empty_like(raw)
        win = np.lib.stride_tricks.sliding_window_view(raw, w, axis=0)  # (n - w + 1, D, w)
        out[lag:n - lag] = win @ self.centre
        out[:lag] = self.head @ raw[:w]
        out[n - lag:] = self.tail @ raw[n - w:]
        return out


def _matrix(kind: str, m: int, rate_hz: float, a: float, b: float) -> np.ndarray:
    if kind == "none":
        return np.eye(m)
    if kind == "savgol":
        return _savgol_matrix(m, int(a))
    if kind == "butterworth":
        return _butter_matrix(m, rate_hz, a, int(b))
    if kind == "kalman":
        return _kalman_matrix(m, rate_hz, a, b)
    raise ConfigError("analytics.smoothing", f"unknown smoother {kind!r}")


@lru_cache(maxsize=64)
def _build(kind: str, window: int, rate_hz: float, a: float, b: float) -> Smoother:
    if kind == "none":
        window = 1
    full = _matrix(kind, window, rate_hz, a, b)
    lag = (window - 1) // 2
    return Smoother(kind, window, np.ascontiguousarray(full[lag]), np.ascontiguousarray(full[:lag]),
                    np.ascontiguousarray(full[lag + 1:]), (rate_hz, a, b))


def make_smoother(kind: str, window_s: float, rate_hz: float, *, savgol_order: int = 3,
                  butter_cutoff_hz: float = 1.0, butter_order: int = 3, kalman_accel_std: float = 3.0,
                  kalman_meas_std_m: float = 0.05) -> Smoother:
    """Build (cached) the smoother ``kind`` for a window of ``window_s`` seconds at ``rate_hz``.

    Args:
        kind: "savgol" | "butterworth" | "kalman" | "none" ("auto" must be resolved first).
        window_s: window length in seconds (rounded to an odd number of samples).
        rate_hz: sample rate of the data.

    Returns:
        The Smoother.

    Raises:
        ConfigError: unknown kind or a window too short for the Savitzky-Golay order.
    """
    if rate_hz <= 0:
        raise ConfigError("analytics.rate_hz", f"must be > 0, got {rate_hz!r}")
    if kind == "savgol":
        w = window_samples(window_s, rate_hz, savgol_order + 2)
        return _build(kind, w, float(rate_hz), float(savgol_order), 0.0)
    if kind == "butterworth":
        w = window_samples(window_s, rate_hz, 3)
        return _build(kind, w, float(rate_hz), float(butter_cutoff_hz), float(butter_order))
    if kind == "kalman":
        w = window_samples(window_s, rate_hz, 3)
        return _build(kind, w, float(rate_hz), float(kalman_accel_std), float(kalman_meas_std_m))
    if kind == "none":
        return _build(kind, 1, float(rate_hz), 0.0, 0.0)
    raise ConfigError("analytics.smoothing", f"unknown smoother {kind!r}; resolve 'auto' first")
