"""Pinhole camera with OpenCV's distortion model (k1, k2, p1, p2, k3).

World -> camera: ``X_c = R @ X_w + T``. Normalised coordinates ``x = X_c / Z_c``, ``y = Y_c / Z_c``,
``r^2 = x^2 + y^2``, then

    x_d = x (1 + k1 r^2 + k2 r^4 + k3 r^6) + 2 p1 x y + p2 (r^2 + 2 x^2)
    y_d = y (1 + k1 r^2 + k2 r^4 + k3 r^6) + p1 (r^2 + 2 y^2) + 2 p2 x y
    u = fx x_d + cx,  v = fy y_d + cy

exactly as ``cv2.projectPoints`` computes it.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

__all__ = ["Camera", "look_at_rotation"]


@dataclass(frozen=True)
class Camera:
    """A calibrated camera (immutable identity)."""

    camera_id: str
    K: np.ndarray  # (3, 3) intrinsics
    R: np.ndarray  # (3, 3) world -> camera rotation
    T: np.ndarray  # (3,) world -> camera translation
    width: int
    height: int
    dist: np.ndarray = field(default_factory=lambda: np.zeros(5))  # (5,) k1, k2, p1, p2, k3

    def __post_init__(self) -> None:
        object.__setattr__(self, "K", np.asarray(self.K, dtype=np.float64).reshape(3, 3))
        object.__setattr__(self, "R", np.asarray(self.R, dtype=np.float64).reshape(3, 3))
        object.__setattr__(self, "T", np.asarray(self.T, dtype=np.float64).reshape(3))
        d = np.zeros(5)
        src = np.asarray(self.dist, dtype=np.float64).ravel()
        d[: min(5, src.size)] = src[:5]
        object.__setattr__(self, "dist", d)

    # -- derived values -------------------------------------------------------------------------
    @property
    def center(self) -> np.ndarray:
        """Camera centre in world coordinates, (3,)."""
        return -self.R.T @ self.T

    @property
    def fx(self) -> float:
        return float(self.K[0, 0])

    @property
    def fy(self) -> float:
        return float(self.K[1, 1])

    def scaled(self, scale: float) -> Camera:
        """The same camera with its image resized by ``scale``."""
        K = self.K.copy()
        K[:2] *= scale
        return Camera(self.camera_id, K, self.R, self.T, int(round(self.width * scale)),
                      int(round(self.height * scale)), self.dist)

    # -- projection -----------------------------------------------------------------------------
    def to_camera(self, points: np.ndarray) -> np.ndarray:
        """World points (N, 3) -> camera-frame points (N, 3)."""
        return np.asarray(points, dtype=np.float64) @ self.R.T + self.T

    def distort(self, xy: np.ndarray) -> np.ndarray:
        """Apply distortion to normalised coordinates (N, 2)."""
        k1, k2, p1, p2, k3 = self.dist
        x, y = xy[:, 0], xy[:, 1]
        r2 = x * x + y * y
        radial = 1 + r2 * (k1 + r2 * (k2 + r2 * k3))
        xd = x * radial + 2 * p1 * x * y + p2 * (r2 + 2 * x * x)
        yd = y * radial + p1 * (r2 + 2 * y * y) + 2 * p2 * x * y
        return np.stack([xd, yd], axis=1)

    def project(self, points: np.ndarray, return_depth: bool = False):
        """Project world points (N, 3) to pixels (N, 2).

        Returns:
            uv (N, 2) float64, and with ``return_depth`` also the camera-frame depth (N,)
            (points with depth <= 0 are behind the camera; their uv is meaningless).
        """
        pc = self.to_camera(np.asarray(points, dtype=np.float64).reshape(-1, 3))
        z = pc[:, 2]
        zs = np.where(np.abs(z) < 1e-12, 1e-12, z)
        xy = pc[:, :2] / zs[:, None]
        xyd = self.distort(xy)
        uv = xyd * np.array([self.K[0, 0], self.K[1, 1]]) + np.array([self.K[0, 2], self.K[1, 2]])
        uv[:, 0] += self.K[0, 1] * xyd[:, 1]
        return (uv, z) if return_depth else uv

    def in_image(self, uv: np.ndarray, depth: np.ndarray | None = None, margin: float = 0.0) -> np.ndarray:
        """Boolean mask of pixels inside the image (and in front of the camera when depth is given)."""
        ok = (uv[:, 0] >= -margin) & (uv[:, 0] < self.width + margin) & (uv[:, 1] >= -margin) & (
            uv[:, 1] < self.height + margin)
        if depth is not None:
            ok &= depth > 1e-6
        return ok

    def undistort_normalized(self, uv: np.ndarray, iterations: int = 20) -> np.ndarray:
        """Pixels (N, 2) -> undistorted normalised coordinates (N, 2) by fixed-point iteration
        (the same scheme as ``cv2.undistortPoints``)."""
        uv = np.asarray(uv, dtype=np.float64).reshape(-1, 2)
        yd = (uv[:, 1] - self.K[1, 2]) / self.K[1, 1]
        xd = (uv[:, 0] - self.K[0, 2] - self.K[0, 1] * yd) / self.K[0, 0]
        k1, k2, p1, p2, k3 = self.dist
        x, y = xd.copy(), yd.copy()
        for _ in range(iterations):
            r2 = x * x + y * y
            radial = 1 + r2 * (k1 + r2 * (k2 + r2 * k3))
            dx = 2 * p1 * x * y + p2 * (r2 + 2 * x * x)
            dy = p1 * (r2 + 2 * y * y) + 2 * p2 * x * y
            x = (xd - dx) / radial
            y = (yd - dy) / radial
        return np.stack([x, y], axis=1)

    def undistort_pixels(self, uv: np.ndarray) -> np.ndarray:
        """Pixels (N, 2) -> the pixels an undistorted camera with the same K would see."""
        xy = self.undistort_normalized(uv)
        return xy * np.array([self.K[0, 0], self.K[1, 1]]) + np.array([self.K[0, 2], self.K[1, 2]])

    def unproject(self, uv: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Pixels (N, 2) -> world rays: origin (3,) and unit directions (N, 3)."""
        xy = self.undistort_normalized(uv)
        d_cam = np.concatenate([xy, np.ones((xy.shape[0], 1))], axis=1)
        d = d_cam @ self.R  # R^T @ d for each row
        d /= np.linalg.norm(d, axis=1, keepdims=True)
        return self.center, d

    def unproject_to_plane(self, uv: np.ndarray, z: float = 0.0) -> np.ndarray:
        """Pixels (N, 2) -> world points (N, 3) where their rays meet the plane Z = z (NaN if parallel
        or behind)."""
        o, d = self.unproject(uv)
        with np.errstate(divide="ignore", invalid="ignore"):
            s = (z - o[2]) / d[:, 2]
        s = np.where(s > 0, s, np.nan)
        return o + s[:, None] * d

    def extrinsic_matrix(self) -> np.ndarray:
        """[R | T], (3, 4): world -> camera (for undistorted normalised image coordinates)."""
        return np.concatenate([self.R, self.T[:, None]], axis=1)

    def projection_matrix(self) -> np.ndarray:
        """P = K [R | T], (3, 4) (distortion not included)."""
        return self.K @ self.extrinsic_matrix()


def look_at_rotation(eye: np.ndarray, target: np.ndarray, up: np.ndarray = np.array([0.0, 0.0, 1.0])) -> np.ndarray:
    """World -> camera rotation for a camera at ``eye`` looking at ``target`` (OpenCV axes:
    x right, y down, z forward)."""
    eye = np.asarray(eye, float)
    f = np.asarray(target, float) - eye
    f /= np.linalg.norm(f)
    r = np.cross(f, up)
    if np.linalg.norm(r) < 1e-9:
        r = np.cross(f, np.array([0.0, 1.0, 0.0]))
    r /= np.linalg.norm(r)
    d = np.cross(f, r)
    return np.stack([r, d, f], axis=0)
