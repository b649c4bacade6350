"""The voxel cube around one player: point crop, cube centre, voxel centres and point occupancy.

A cube of edge ``L`` (default 2 m) is centred on the middle of the player's point bounding box and
discretised to ``R^3`` voxels whose centres are ``c + linspace(-L/2, L/2, R)`` per axis (VoxelPose's
convention, so voxel ``(i, j, k)`` sits at ``c - L/2 + (i, j, k) * L / (R - 1)``). Axis order of every
volume array is ``(x, y, z)``.
"""

from __future__ import annotations

import numpy as np

__all__ = ["crop_points", "CloudCrops", "cube_centre", "voxel_centres", "occupancy", "voxel_size"]


def voxel_size(cube_m: float, resolution: int) -> float:
    """Spacing of the voxel centres (m)."""
    return cube_m / (resolution - 1)


def crop_points(cloud: np.ndarray, box: np.ndarray, margin_m: float = 0.2, floor_clear_m: float = 0.08,
                max_points: int = 1024, rng: np.random.Generator | None = None) -> np.ndarray:
    """The points of one player: inside the box footprint grown by ``margin_m``, above the floor.

    Args:
        cloud: (N, >=3) court-frame points.
        box: (7,) cx, cy, cz, l, w, h, yaw.
        margin_m: growth of the (rotated) footprint on every side.
        floor_clear_m: points lower than this are floor.
        max_points: a random subset of this many is kept above it.
        rng: random stream of the subsample (default: seeded by the box).

    Returns:
        (M, 3) float32 points.
    """
    cloud = np.asarray(cloud)
    if cloud.shape[0] == 0:
        return np.zeros((0, 3), np.float32)
    cx, cy, cz, ln, wd, h, yaw = (float(v) for v in box[:7])
    # the axis-aligned square around the grown footprint first (a few cheap passes over the whole cloud),
    # then the exact rotated test on what is inside it; the order of the points is kept
    r = 0.5 * float(np.hypot(ln + 2 * margin_m, wd + 2 * margin_m)) + 1e-6  # half the grown diagonal
    cloud = cloud[np.flatnonzero((np.abs(cloud[:, 0] - cx) <= r) & (np.abs(cloud[:, 1] - cy) <= r))]
    dx, dy = cloud[:, 0] - cx, cloud[:, 1] - cy
    c, s = np.cos(yaw), np.sin(yaw)
    u, v = dx * c + dy * s, -dx * s + dy * c
    z_top = cz + 0.5 * h + 0.4  # arms raised, jumps
    keep = (np.abs(u) <= 0.5 * ln + margin_m) & (np.abs(v) <= 0.5 * wd + margin_m) & (
        cloud[:, 2] > floor_clear_m) & (cloud[:, 2] < z_top)
    pts = np.asarray(cloud[keep, :3], np.float32)
    if pts.shape[0] > max_points:
        rng = rng or np.random.default_rng(int(abs(cx * 1000) + abs(cy * 1000)))
        pts = pts[rng.choice(pts.shape[0], max_points, replace=False)]
    return pts


class CloudCrops:
    """Many ``crop_points`` of one cloud (a frame's players): its points above the floor binned once on a
    coarse xy grid (a compiled counting sort, `perception.pose.kernels.bin_points`), so each crop tests only
    the points of the cells around its box instead of the whole cloud. Each crop equals ``crop_points`` on
    the whole cloud: the cells cover the crop's square with a margin, their points are put back in cloud
    order, and ``crop_points`` itself does the exact tests.

    Args:
        cloud: (N, >=3) court-frame points.
        floor_clear_m: the crops' floor height (points at or below it are not binned).
        cell_m: the grid's cell side.
    """

    def __init__(self, cloud: np.ndarray, floor_clear_m: float, cell_m: float = 1.0):
        from perception.pose.kernels import bin_points

        self.cloud = np.asarray(cloud)
        self.floor_clear_m = float(floor_clear_m)
        self.cell_m = float(cell_m)
        n = self.cloud.shape[0]
        x, y, z = (self.cloud[:, k] for k in range(3)) if n else (np.zeros(0),) * 3
        self.x0 = float(x.min()) if n else 0.0
        self.y0 = float(y.min()) if n else 0.0
        self.nx = max(1, int((float(x.max()) - self.x0) / cell_m) + 1) if n else 1
        self.ny = max(1, int((float(y.max()) - self.y0) / cell_m) + 1) if n else 1
        self.start = np.zeros(self.nx * self.ny + 1, np.int64)
        self.order = np.zeros(n, np.int64)
        if n:  # a hair below the floor: crop_points makes the exact test
            bin_points(x, y, z, self.floor_clear_m - 1e-4, self.x0, self.y0, 1.0 / cell_m, self.nx, self.ny,
                       self.start, self.order)

    def _cells(self, lo: float, hi: float, origin: float, n: int) -> tuple[int, int]:
        a = int(np.floor((lo - origin) / self.cell_m))
        b = int(np.floor((hi - origin) / self.cell_m))
        return min(max(a, 0), n - 1), min(max(b, 0), n - 1)

    def crop(self, box: np.ndarray, margin_m: float = 0.2, max_points: int = 1024) -> np.ndarray:
        """``crop_points(cloud, box, margin_m, floor_clear_m, max_points)``."""
        cx, cy, ln, wd = float(box[0]), float(box[1]), float(box[3]), float(box[4])
        r = 0.5 * float(np.hypot(ln + 2 * margin_m, wd + 2 * margin_m)) + 0.05  # crop_points' square + a margin
        i0, i1 = self._cells(cx - r, cx + r, self.x0, self.nx)
        j0, j1 = self._cells(cy - r, cy + r, self.y0, self.ny)
        parts = [self.order[self.start[i * self.ny + j0]:self.start[i * self.ny + j1 + 1]] for i in range(i0, i1 + 1)]
        idx = np.sort(np.concatenate(parts)) if parts else np.zeros(0, np.int64)
        return crop_points(self.cloud[idx], box, margin_m, self.floor_clear_m, max_points)


def cube_centre(points: np.ndarray, box: np.ndarray | None = None) -> np.ndarray:
    """Middle of the points' bounding box (3,); the box centre when there are no points.

    Raises:
        ValueError: neither points nor a box.
    """
    points = np.asarray(points)
    if points.shape[0] > 0:
        return 0.5 * (points[:, :3].min(axis=0) + points[:, :3].max(axis=0)).astype(np.float64)
    if box is None:
        raise ValueError("cube_centre needs points or a box")
    return np.asarray(box[:3], np.float64).copy()


def voxel_centres(centre: np.ndarray, cube_m: float, resolution: int) -> np.ndarray:
    """World coordinates of every voxel centre, (R, R, R, 3) float64 (axis order x, y, z)."""
    axis = np.linspace(-cube_m / 2, cube_m / 2, resolution)
    gx, gy, gz = np.meshgrid(axis, axis, axis, indexing="ij")
    return np.stack([gx, gy, gz], axis=-1) + np.asarray(centre, np.float64)


def occupancy(points: np.ndarray, centre: np.ndarray, cube_m: float, resolution: int) -> np.ndarray:
    """Point occupancy (R, R, R) float32: 1 in every voxel a point falls into (nearest centre)."""
    vol = np.zeros((resolution,) * 3, np.float32)
    points = np.asarray(points)
    if points.shape[0] == 0:
        return vol
    idx = np.rint((points[:, :3] - np.asarray(centre) + cube_m / 2) / voxel_size(cube_m, resolution)).astype(int)
    ok = np.all((idx >= 0) & (idx < resolution), axis=1)
    idx = idx[ok]
    vol[idx[:, 0], idx[:, 1], idx[:, 2]] = 1.0
    return vol
