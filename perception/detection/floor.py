"""Robust floor-plane fit for a merged court cloud.

The floor is the plane ``z = a x + b y + c``. The fit starts at the mode of the low z values (the floor
holds most points of a court cloud), then alternates a least-squares fit on the points inside a band
around the current plane with a shrinking band (an iteratively trimmed fit): people, posts and noise
sit outside the band and do not pull the plane. A tilt of a few degrees and a few centimetres of
unevenness stay inside the band.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from perception.errors import PipelineError

__all__ = ["FloorPlane", "fit_floor"]


@dataclass(frozen=True)
class FloorPlane:
    """A fitted floor ``z = a x + b y + c``."""

    a: float
    b: float
    c: float
    inliers: int  # points inside the final band
    rms_m: float  # rms residual of the inliers

    @property
    def tilt_deg(self) -> float:
        """Angle between the plane normal and +z, degrees."""
        return float(np.degrees(np.arctan(np.hypot(self.a, self.b))))

    def height(self, xyz: np.ndarray) -> np.ndarray:
        """Height above the floor of (N, >=3) points, (N,) float32."""
        return (xyz[:, 2] - (self.a * xyz[:, 0] + self.b * xyz[:, 1] + self.c)).astype(np.float32)

    def z_at(self, x: np.ndarray | float, y: np.ndarray | float) -> np.ndarray | float:
        """Floor height at (x, y)."""
        return self.a * np.asarray(x) + self.b * np.asarray(y) + self.c


def fit_floor(xyz: np.ndarray, *, band_m: float = 0.25, iterations: int = 4, sample: int = 8000,
              max_tilt_deg: float = 5.0, seed: int = 0) -> FloorPlane:
    """Fit the floor plane of a court cloud.

    Args:
        xyz: (N, >=3) points in the court frame (or any frame with z up).
        band_m: half-width of the first inlier band around the z mode; it halves (down to 4 cm) each
            iteration.
        iterations: least-squares refits.
        sample: about this many (up to twice) points are used (a strided subset offset by ``seed``).
        max_tilt_deg: a steeper plane is refused.
        seed: subset seed (deterministic).

    Returns:
        The fitted `FloorPlane`.

    Raises:
        PipelineError: too few points, or no plane within ``max_tilt_deg`` (stage 'detection.floor').
    """
    pts = np.asarray(xyz)[:, :3]
    if pts.shape[0] < 50:
        raise PipelineError("detection.floor", f"only {pts.shape[0]} points; cannot fit a floor")
    if pts.shape[0] > 2 * sample:  # a strided subset, offset by the seed (deterministic, no shuffle)
        step = pts.shape[0] // (2 * sample)
        pts = pts[seed % step::step]
    pts = pts.astype(np.float64)
    x, y, z = pts[:, 0], pts[:, 1], pts[:, 2]
    # the floor is the densest low layer: the mode of a 2 cm z histogram of the lower 60 % of points
    lo, hi = np.partition(z, [z.size // 200, int(z.size * 0.6)])[[z.size // 200, int(z.size * 0.6)]]
    hi = max(hi, lo + 0.1)
    low = z[(z >= lo) & (z <= hi)]
    hist = np.bincount(((low - lo) / 0.02).astype(np.int64))
    c0 = float(lo + 0.02 * (np.argmax(hist) + 0.5))
    a = b = 0.0
    c = c0
    band = band_m
    for _ in range(max(1, iterations)):
        res = z - (a * x + b * y + c)
        inl = np.abs(res) < band
        n_in = int(inl.sum())
        if n_in < 30:
            raise PipelineError("detection.floor", f"only {n_in} floor candidates near z = {c0:.2f} m")
        xi, yi, zi = x[inl], y[inl], z[inl]
        # normal equations of z = a x + b y + c (3 x 3); elementwise sums, not BLAS dot products (those
        # start BLAS threads above ~10k points, which on a loaded CPU cost 30x the arithmetic)
        sx, sy, sxy = xi.sum(), yi.sum(), float((xi * yi).sum())
        A = np.array([[float((xi * xi).sum()), sxy, sx], [sxy, float((yi * yi).sum()), sy], [sx, sy, n_in]])
        rhs = np.array([float((xi * zi).sum()), float((yi * zi).sum()), zi.sum()])
        try:
            a, b, c = np.linalg.solve(A, rhs)
        except np.linalg.LinAlgError:  # all inliers on a line: keep a level floor through their mean
            a, b, c = 0.0, 0.0, float(zi.mean())
        band = max(0.04, band / 2)
    tilt = np.degrees(np.arctan(np.hypot(a, b)))
    if tilt > max_tilt_deg:
        raise PipelineError("detection.floor", f"fitted floor is tilted {tilt:.1f} deg (> {max_tilt_deg})")
    res = z - (a * x + b * y + c)
    inl = np.abs(res) < band
    rms = float(np.sqrt(np.mean(res[inl] ** 2))) if inl.any() else 0.0
    return FloorPlane(float(a), float(b), float(c), int(inl.sum()), rms)
