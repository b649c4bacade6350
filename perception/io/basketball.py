"""The paper's BasketBall dataset layout (as published with its pose code, Yu-Yy/LiCamPose)::

    calibration.json                                  {"0": {"k": [[k1],[k2],[k3]], "p": [[p1],[p2]],
                                                       "R": 3x3, "T": 3x1, "fx", "fy", "cx", "cy"}, ...}
    images/camera/camera_<i>/<frame:05d>.jpeg         2048 x 1536
    images/camera_timecode.csv                        a row per frame, a column per camera, ns
    points_pcd_roi/<frame:06d>.pcd                    merged cloud in the world frame (x y z intensity)
    points_ped/<frame:06d>_<pid:03d>.ply              optional per-person points (binary doubles)
    pose_2d_ped/camera_<i>/<frame:06d>_<pid:03d>.json optional 15 joints x [x, y, confidence]

The dataset's world frame is not our court frame (its floor lies near z = -1.23 and its origin is off the
court). ``estimate_court_transform`` finds it from the points: a RANSAC plane fit (3 cm threshold, then
least-squares refits on the inliers) gives the floor and "up" (the side the cameras are on); the floor
inliers' minimum-area rectangle gives a first long axis and centre; then the two backboards (points
2.6..4.2 m above the floor at either end) fix the long axis (the line between them, sign along world +x)
and the origin (midway between their court-facing sides). So z is height above the fitted floor, and
x / y are tied to the hoops; docs/FORMAT.md says how well the painted lines agree on the sample. The Dataset applies the
transform to the cameras (R' = R A^T, T' = T + R o) and the points (p' = A (p - o)); pass
``court_transform=`` to use your own.
"""

from __future__ import annotations

import csv
import json
import logging
import re
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from perception.errors import CalibrationError, SensorFileError
from perception.geometry.camera import Camera
from perception.io.dataset import Dataset
from perception.io.images import image_size, read_image
from perception.io.pcd import read_pcd, read_pcd_header
from perception.io.ply import read_ply
from perception.types import LidarNode, Rig, SensorFrame

__all__ = ["BasketballDataset", "CourtTransform", "estimate_court_transform", "read_calibration",
           "MERGED_NODE", "DEFAULT_RATE_HZ"]

log = logging.getLogger(__name__)

MERGED_NODE = "merged"  # the one pseudo-node that carries the dataset's merged cloud
DEFAULT_RATE_HZ = 10.0
_PED = re.compile(r"^(\d{6})_(\d{3})\.(ply|json)$")


@dataclass(frozen=True)
class CourtTransform:
    """World -> court: ``p_court = A @ (p_world - origin)``."""

    A: np.ndarray  # (3, 3) rows = court x, y, z axes in world coordinates
    origin: np.ndarray  # (3,) the court origin in world coordinates
    floor_rms_m: float = 0.0  # RMS distance of the floor inliers to the fitted plane
    floor_inliers: int = 0
    extent_m: tuple[float, float] = (0.0, 0.0)  # the floor rectangle's length (x) and width (y)
    method: str = "identity"  # "backboards" | "floor-rectangle" | "identity" | "given"

    def apply(self, points: np.ndarray) -> np.ndarray:
        """World (N, >=3) -> court (extra columns kept), float32."""
        out = np.array(points, dtype=np.float32, copy=True)
        out[:, :3] = ((np.asarray(points[:, :3], np.float64) - self.origin) @ self.A.T).astype(np.float32)
        return out

    def camera(self, cam: Camera) -> Camera:
        """The same camera with its extrinsic expressed in the court frame."""
        R = cam.R @ self.A.T
        T = cam.T + cam.R @ self.origin
        return Camera(cam.camera_id, cam.K, R, T, cam.width, cam.height, cam.dist)

    @staticmethod
    def identity() -> CourtTransform:
        return CourtTransform(np.eye(3), np.zeros(3))


def _fit_plane(pts: np.ndarray) -> tuple[np.ndarray, float]:
    c = pts.mean(axis=0)
    _, _, vt = np.linalg.svd(pts - c, full_matrices=False)
    n = vt[2]
    return n, float(n @ c)


def estimate_court_transform(points: np.ndarray, camera_centres: np.ndarray | None = None,
                             threshold_m: float = 0.03, iterations: int = 300,
                             seed: int = 0, min_backboard_points: int = 50) -> CourtTransform:
    """Estimate the world -> court transform from a cloud that is mostly floor.

    Args:
        points: (N, >=3) world points (the court region).
        camera_centres: (C, 3) world camera centres; "up" is the side they are on (else world +z).
        threshold_m: RANSAC inlier distance.
        iterations: RANSAC samples (deterministic for ``seed``).
        min_backboard_points: points 2.6..4.2 m up needed at each end to use the backboards.

    Returns:
        The CourtTransform: floor at z = 0; x along the line between the two backboards and origin
        midway between their court-facing sides when both are seen, else x along the floor rectangle's
        long side and origin at its centre (``method`` says which).

    Raises:
        ValueError: fewer than 100 points, or no plane holds 20 % of them.
    """
    pts = np.asarray(points, np.float64)[:, :3]
    pts = pts[np.all(np.isfinite(pts), axis=1)]
    if len(pts) < 100:
        raise ValueError(f"need at least 100 points to find the floor, got {len(pts)}")
    n, d = _ransac_floor(pts, threshold_m, iterations, seed)
    for _ in range(3):  # least-squares refits on the inliers
        inl = pts[np.abs(pts @ n - d) < threshold_m]
        n, d = _fit_plane(inl)
    inl = pts[np.abs(pts @ n - d) < threshold_m]
    rms = float(np.sqrt(np.mean((inl @ n - d) ** 2)))
    up_ref = (np.asarray(camera_centres, np.float64).reshape(-1, 3).mean(axis=0) if camera_centres is not None
              and len(camera_centres) else None)
    if up_ref is not None:
        if n @ up_ref - d < 0:
            n, d = -n, -d
    elif n[2] < 0:
        n, d = -n, -d
    A, origin, (w, h) = _floor_rectangle(inl, n, d)
    A, origin, method = _refine_with_backboards(pts, A, origin, min_backboard_points)
    return CourtTransform(A, origin, rms, int(len(inl)), (float(w), float(h)), method)


def _ransac_floor(pts: np.ndarray, threshold_m: float, iterations: int, seed: int) -> tuple[np.ndarray, float]:
    """The plane (unit normal n, offset d: n @ p = d) holding the most points of a 20,000-point sample."""
    rng = np.random.default_rng(seed)
    sample = pts if len(pts) <= 20000 else pts[rng.choice(len(pts), 20000, replace=False)]
    best, best_count = None, -1
    for _ in range(iterations):
        a, b, c = sample[rng.choice(len(sample), 3, replace=False)]
        n = np.cross(b - a, c - a)
        norm = np.linalg.norm(n)
        if norm < 1e-9:
            continue
        n /= norm
        count = int(np.count_nonzero(np.abs((sample - a) @ n) < threshold_m))
        if count > best_count:
            best, best_count = (n, float(n @ a)), count
    if best is None or best_count < 0.2 * len(sample):
        raise ValueError("no plane holds 20 % of the points: is this a cloud of the court?")
    return best


def _floor_rectangle(inl: np.ndarray, n: np.ndarray, d: float):
    """(A world -> court rotation rows x, y, n; origin at the floor rectangle's centre; (long, short) sides)."""
    # in-plane basis: any u perpendicular to n, then the floor rectangle in (u, v)
    u = np.cross(n, [0.0, 0.0, 1.0]) if abs(n[2]) < 0.9 else np.array([1.0, 0.0, 0.0]) - n[0] * n
    u /= np.linalg.norm(u)
    v = np.cross(n, u)
    uv = np.stack([inl @ u, inl @ v], axis=1)
    (cu, cv), (w, h), ang = cv2.minAreaRect(uv.astype(np.float32))
    ang = np.deg2rad(ang)
    ax = np.array([np.cos(ang), np.sin(ang)])
    if h > w:
        ax = np.array([-ax[1], ax[0]])
        w, h = h, w
    x_axis = ax[0] * u + ax[1] * v
    if x_axis[0] < 0:  # sign along world +x (the side is arbitrary: a court is symmetric)
        x_axis = -x_axis
    y_axis = np.cross(n, x_axis)
    A = np.stack([x_axis, y_axis, n], axis=0)
    origin = cu * u + cv * v + d * n
    return A, origin, (w, h)


def _refine_with_backboards(pts: np.ndarray, A: np.ndarray, origin: np.ndarray, min_points: int):
    """(A, origin, method) refined with the two backboards (points 2.6..4.2 m above the floor at either end
    of the long axis) when both are seen, else unchanged ("floor-rectangle")."""
    local = (pts - origin) @ A.T
    high = local[(local[:, 2] > 2.6) & (local[:, 2] < 4.2)]
    ends = [high[high[:, 0] < 0], high[high[:, 0] > 0]]
    if all(len(e) >= min_points for e in ends):
        near = np.array([[np.percentile(ends[0][:, 0], 98), np.median(ends[0][:, 1])],
                         [np.percentile(ends[1][:, 0], 2), np.median(ends[1][:, 1])]])
        ax2 = near[1] - near[0]
        theta = float(np.arctan2(ax2[1], ax2[0]))
        if np.linalg.norm(ax2) > 10.0 and abs(theta) < np.deg2rad(10):
            mid = near.mean(axis=0)
            c, s = np.cos(theta), np.sin(theta)
            rot = np.array([[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]])
            return rot @ A, origin + A.T @ np.array([mid[0], mid[1], 0.0]), "backboards"
    return A, origin, "floor-rectangle"


def _calib_field(path: Path, cam: dict, key: str, where: str, size: int) -> np.ndarray:
    if key not in cam:
        raise CalibrationError(path, f"field '{where}.{key}' is missing")
    try:
        arr = np.asarray(cam[key], dtype=np.float64).ravel()
    except (TypeError, ValueError):
        raise CalibrationError(path, f"field '{where}.{key}' is not numeric") from None
    if arr.size != size or not np.all(np.isfinite(arr)):
        raise CalibrationError(path, f"field '{where}.{key}' must hold {size} finite numbers, has {arr.size}")
    return arr


def read_calibration(path: str | Path, width: int = 2048, height: int = 1536) -> list[Camera]:
    """Read the paper's calibration.json (world -> camera) as Cameras 'camera_<i>'.

    Raises:
        CalibrationError: missing file, bad JSON, or a missing / malformed field (named).
    """
    p = Path(path)
    try:
        data = json.loads(p.read_text())
    except FileNotFoundError:
        raise CalibrationError(p, "no such calibration file") from None
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise CalibrationError(p, f"not valid JSON: {exc}") from None
    except RecursionError:
        raise CalibrationError(p, "nested too deeply to be a calibration file") from None
    except OSError as exc:
        raise CalibrationError(p, f"cannot read: {exc.strerror or exc}") from None
    if not isinstance(data, dict) or not data:
        raise CalibrationError(p, "expected a mapping of camera index -> calibration")
    cams = []
    for key in sorted(data, key=lambda k: (len(k), k)):
        cam = data[key]
        where = f"{key}"
        if not isinstance(cam, dict):
            raise CalibrationError(p, f"field '{where}' must be a mapping")
        k = _calib_field(p, cam, "k", where, 3)
        pp = _calib_field(p, cam, "p", where, 2)
        R = _calib_field(p, cam, "R", where, 9).reshape(3, 3)
        T = _calib_field(p, cam, "T", where, 3)
        fx, fy, cx, cy = (float(_calib_field(p, cam, f, where, 1)[0]) for f in ("fx", "fy", "cx", "cy"))
        if np.abs(R @ R.T - np.eye(3)).max() > 1e-4:
            raise CalibrationError(p, f"field '{where}.R' is not a rotation matrix")
        if fx <= 0 or fy <= 0:
            raise CalibrationError(p, f"field '{where}.fx/fy' must be positive")
        K = np.array([[fx, 0, cx], [0, fy, cy], [0, 0, 1]])
        dist = np.array([k[0], k[1], pp[0], pp[1], k[2]])
        cams.append(Camera(f"camera_{key}", K, R, T, width, height, dist))
    return cams


class BasketballDataset(Dataset):
    """A Dataset over the paper's BasketBall layout, in our court frame (see the module docstring).

    One pseudo-node ``merged`` holds the merged cloud; its points come already in the court frame
    (``SensorFrame.clouds_in_court_frame`` is True and the node's pose is the identity). The dataset has no
    ground truth; ``person_points(i)`` gives the annotated per-person points and ``SensorFrame.pose2d`` the
    published 2D poses.
    """

    format = "basketball"

    def __init__(self, root: str | Path, court_transform: CourtTransform | None = None,
                 rate_hz: float = DEFAULT_RATE_HZ):
        """Open the directory, read the calibration and estimate the court transform.

        Args:
            root: the dataset directory.
            court_transform: world -> court; None estimates it from the first point cloud.
            rate_hz: the frame rate when camera_timecode.csv has fewer than two rows (else measured from it).

        Raises:
            CalibrationError: a bad calibration.json; SensorFileError: no frames, a bad first cloud or CSV.
        """
        root = Path(root)
        self.pcd_dir = root / "points_pcd_roi"
        self.image_dir = root / "images" / "camera"
        self.frame_numbers = self._find_frames(root)
        size = (2048, 1536)
        world_cams = read_calibration(root / "calibration.json")
        for cam in world_cams:
            first = self._image_path(cam.camera_id, self.frame_numbers[0]) if self.frame_numbers else None
            if first is not None and first.is_file():
                size = image_size(first)
                break
        world_cams = [Camera(c.camera_id, c.K, c.R, c.T, size[0], size[1], c.dist) for c in world_cams]
        self.world_cameras = tuple(world_cams)
        if court_transform is None:
            court_transform = self._estimate_transform(world_cams)
        self.court_transform = court_transform
        cams = tuple(court_transform.camera(c) for c in world_cams)
        node = LidarNode(MERGED_NODE, np.eye(3), np.zeros(3), model="merged", units=0)
        rig = Rig("basketball-paper", "basketball", (node,), cams, float(rate_hz))
        self.times_ns = self._read_timecodes(root / "images" / "camera_timecode.csv")
        if len(self.times_ns) > 1:  # the frame rate from the capture times (the paper's rig: 10 Hz)
            nums = sorted(self.times_ns)
            t = np.array([np.median(self.times_ns[k]) for k in nums])
            dt = np.diff(t) / np.diff(nums)
            if np.all(np.isfinite(dt)) and np.median(dt) > 0:
                rig = Rig(rig.name, rig.court, rig.nodes, rig.cameras, round(1e9 / float(np.median(dt)), 3))
        super().__init__(root, rig)

    # -- discovery ---------------------------------------------------------------------------
    def _find_frames(self, root: Path) -> list[int]:
        if self.pcd_dir.is_dir():
            nums = sorted(int(p.stem) for p in self.pcd_dir.glob("*.pcd") if p.stem.isdigit())
        else:
            cam0 = sorted(self.image_dir.glob("camera_*")) if self.image_dir.is_dir() else []
            nums = sorted(int(p.stem) for p in cam0[0].glob("*.jpeg") if p.stem.isdigit()) if cam0 else []
        if not nums:
            raise SensorFileError(root, "no frames: points_pcd_roi/ has no <frame>.pcd and images/camera/ no "
                                  "<frame>.jpeg")
        return nums

    def _image_path(self, camera_id: str, number: int) -> Path:
        return self.image_dir / camera_id / f"{number:05d}.jpeg"

    def _estimate_transform(self, cams: list[Camera]) -> CourtTransform:
        path = self.pcd_dir / f"{self.frame_numbers[0]:06d}.pcd"
        if not path.is_file():
            log.warning("%s: no point cloud to find the floor; using the world frame as the court frame",
                        self.pcd_dir)
            return CourtTransform.identity()
        pts = read_pcd(path).xyzi(finite_only=True)
        try:
            return estimate_court_transform(pts, np.array([c.center for c in cams]))
        except ValueError as exc:
            raise SensorFileError(path, f"cannot find the floor plane: {exc}") from None

    @staticmethod
    def _read_timecodes(path: Path) -> dict[int, list[int]]:
        if not path.is_file():
            log.info("%s not found: frame times are frame * 100 ms", path)
            return {}
        out = {}
        with path.open(newline="") as fh:
            rows = list(csv.reader(fh))
        for k, row in enumerate(rows[1:], start=2):
            if not row:
                continue
            try:
                out[int(row[0])] = [int(v) for v in row[1:] if v.strip()]
            except ValueError:
                raise SensorFileError(path, f"line {k} is not a frame number and integer nanosecond "
                                      "times") from None
        return out

    # -- Dataset -----------------------------------------------------------------------------
    def __len__(self) -> int:
        return len(self.frame_numbers)

    def frame_time_us(self, i: int) -> int:
        num = self.frame_numbers[self._check_index(i)]
        ns = self.times_ns.get(num)
        if not ns:
            return int(num * round(1e6 / self.rig.rate_hz))
        return int(np.median(np.asarray(ns, np.int64)) // 1000)

    def point_counts(self, i: int) -> dict[str, int]:
        num = self.frame_numbers[self._check_index(i)]
        path = self.pcd_dir / f"{num:06d}.pcd"
        return {MERGED_NODE: read_pcd_header(path).points} if path.is_file() else {}

    def frame(self, i: int) -> SensorFrame:
        i = self._check_index(i)
        num = self.frame_numbers[i]
        clouds = {}
        path = self.pcd_dir / f"{num:06d}.pcd"
        if path.is_file():
            clouds[MERGED_NODE] = self.court_transform.apply(read_pcd(path).xyzi(finite_only=True))
        images = {}
        for cam in self.rig.cameras:
            ip = self._image_path(cam.camera_id, num)
            if ip.is_file():
                images[cam.camera_id] = read_image(ip)
        pose2d, pose2d_ids = self._read_pose2d(num)
        return SensorFrame(frame_id=num, t_capture_us=self.frame_time_us(i), clouds=clouds, images=images,
                           rig=self.rig, pose2d=pose2d, pose2d_ids=pose2d_ids, clouds_in_court_frame=True)

    def _read_pose2d(self, num: int) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray]]:
        pose2d, ids = {}, {}
        for cam in self.rig.cameras:
            d = self.root / "pose_2d_ped" / cam.camera_id
            if not d.is_dir():
                continue
            rows, pids = [], []
            for f in sorted(d.glob(f"{num:06d}_*.json")):
                m = _PED.match(f.name)
                if not m:
                    continue
                try:
                    arr = np.asarray(json.loads(f.read_text()), dtype=np.float64)
                except (json.JSONDecodeError, ValueError, TypeError, UnicodeDecodeError, RecursionError) as exc:
                    raise SensorFileError(f, f"not a JSON list of 15 [x, y, confidence]: {exc}") from None
                if arr.shape != (15, 3):
                    raise SensorFileError(f, f"holds shape {arr.shape}, expected 15 joints x [x, y, confidence]")
                rows.append(arr)
                pids.append(int(m.group(2)))
            if rows:
                pose2d[cam.camera_id] = np.stack(rows)
                ids[cam.camera_id] = np.asarray(pids, np.int64)
        return pose2d, ids

    def person_points(self, i: int) -> dict[int, np.ndarray]:
        """The annotated per-person points of frame ``i``: person id -> (N, 4) court frame (intensity 0).

        Raises:
            SensorFileError: a bad .ply file.
        """
        num = self.frame_numbers[self._check_index(i)]
        d = self.root / "points_ped"
        out = {}
        if d.is_dir():
            for f in sorted(d.glob(f"{num:06d}_*.ply")):
                m = _PED.match(f.name)
                if m:
                    out[int(m.group(2))] = self.court_transform.apply(read_ply(f).xyzi())
        return out
