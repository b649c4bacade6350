"""The in-memory point cloud that the PCD and PLY readers return, and a reader by file suffix."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from perception.errors import SensorFileError

__all__ = ["PointCloud", "read_points", "write_points"]


@dataclass
class PointCloud:
    """Named per-point fields of one cloud (any fields a file holds are kept).

    ``fields`` maps a field name to an (N,) array, or (N, count) for multi-valued fields; all share N.
    """

    fields: dict[str, np.ndarray]  # name -> (N,) or (N, count), the file's own dtype
    width: int = 0  # organised clouds: columns (PCD WIDTH); 0 = N
    height: int = 1  # organised clouds: rows (PCD HEIGHT)
    viewpoint: tuple[float, ...] = (0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0)  # PCD VIEWPOINT tx ty tz qw qx qy qz

    def __len__(self) -> int:
        for arr in self.fields.values():
            return int(arr.shape[0])
        return 0

    def xyzi(self, finite_only: bool = False) -> np.ndarray:
        """The points as (N, 4) float32 x, y, z, intensity (intensity 0 when the cloud has none;
        a PLY/PCD 'reflectivity' or 'scalar_intensity' field counts as intensity).

        Args:
            finite_only: leave out the points whose x, y or z is not finite (PCL marks the invalid points
                of a non-dense cloud with NaN) and read a non-finite intensity as 0.
        """
        out = self._xyzi()
        if finite_only:
            out = out[np.isfinite(out[:, :3]).all(axis=1)]
            out[~np.isfinite(out[:, 3]), 3] = 0.0
        return out

    def _xyzi(self) -> np.ndarray:
        n = len(self)
        out = np.zeros((n, 4), np.float32)
        for i, name in enumerate("xyz"):
            if name not in self.fields:
                raise KeyError(f"the cloud has no '{name}' field (fields: {', '.join(self.fields)})")
            out[:, i] = _first_column(self.fields[name], n)
        for name in ("intensity", "reflectivity", "scalar_intensity", "i"):
            if name in self.fields:
                out[:, 3] = _first_column(self.fields[name], n)
                break
        return out

    @staticmethod
    def from_xyzi(points: np.ndarray, extra: dict[str, np.ndarray] | None = None) -> PointCloud:
        """A cloud from (N, 3) or (N, 4) points (x, y, z[, intensity]) as float32 fields.

        Args:
            points: (N, 3) or (N, >=4) array; column 3 is the intensity.
            extra: further per-point fields, each (N,) or (N, k).
        """
        pts = np.asarray(points)
        if pts.ndim != 2 or pts.shape[1] < 3:
            raise ValueError(f"points must be (N, 3) or (N, 4), got shape {pts.shape}")
        fields = {name: np.ascontiguousarray(pts[:, i], dtype=np.float32) for i, name in enumerate("xyz")}
        fields["intensity"] = (np.ascontiguousarray(pts[:, 3], dtype=np.float32) if pts.shape[1] > 3
                               else np.zeros(len(pts), np.float32))
        for name, arr in (extra or {}).items():
            arr = np.asarray(arr)
            if arr.shape[0] != len(pts):
                raise ValueError(f"extra field '{name}' has {arr.shape[0]} rows, the points {len(pts)}")
            fields[name] = arr
        return PointCloud(fields=fields, width=len(pts), height=1)


def _first_column(arr: np.ndarray, n: int) -> np.ndarray:
    """The first value of each point of an (N,) or (N, count) field (an empty cloud included)."""
    return arr if arr.ndim == 1 else arr.reshape(n, -1)[:, 0] if n else np.zeros(0, arr.dtype)


def read_points(path: str | Path) -> np.ndarray:
    """Read a point cloud file (.pcd, .ply or .npy) as (N, 4) float32 x, y, z, intensity.

    Points with a non-finite x, y or z (the invalid points of a non-dense PCL cloud) are left out.

    Raises:
        SensorFileError: unknown suffix, or the file is unreadable (TruncatedFileError when cut short).
    """
    p = Path(path)
    suffix = p.suffix.lower()
    if suffix == ".pcd":
        from perception.io.pcd import read_pcd

        cloud = read_pcd(p)
    elif suffix == ".ply":
        from perception.io.ply import read_ply

        cloud = read_ply(p)
    elif suffix == ".npy":
        try:
            arr = np.load(p, allow_pickle=False)
        except FileNotFoundError:
            raise SensorFileError(p, "no such file") from None
        except (ValueError, OSError, EOFError) as exc:
            raise SensorFileError(p, f"not a readable .npy file: {exc}") from None
        if arr.ndim != 2 or arr.shape[1] < 3:
            raise SensorFileError(p, f"expected an (N, 3) or (N, 4) array, got shape {arr.shape}")
        cloud = PointCloud.from_xyzi(arr)
    else:
        raise SensorFileError(p, f"unknown point-cloud suffix '{suffix}' (expected .pcd, .ply or .npy)")
    try:
        return cloud.xyzi(finite_only=True)
    except KeyError as exc:
        raise SensorFileError(p, str(exc.args[0])) from None


def write_points(path: str | Path, points: np.ndarray) -> None:
    """Write (N, 3|4) points to .pcd (binary), .ply (binary little-endian) or .npy by suffix."""
    p = Path(path)
    suffix = p.suffix.lower()
    if suffix == ".pcd":
        from perception.io.pcd import write_pcd

        write_pcd(p, points)
    elif suffix == ".ply":
        from perception.io.ply import write_ply

        write_ply(p, points)
    elif suffix == ".npy":
        np.save(p, np.asarray(points, dtype=np.float32))
    else:
        raise SensorFileError(p, f"unknown point-cloud suffix '{suffix}' (expected .pcd, .ply or .npy)")
