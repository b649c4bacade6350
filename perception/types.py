"""The frame dataclasses that flow between stages (docs/architecture.md, "The flow").

Conventions: court frame (x along the long axis, y across, z up, metres), capture time in int64
microseconds since the Unix epoch, joints in body-15 order (`perception.skeleton`).

Arrays are numpy; every array attribute documents its shape and dtype.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass, field

import numpy as np

from perception.geometry.camera import Camera

__all__ = [
    "LidarNode",
    "Rig",
    "SensorFrame",
    "GroundTruth",
    "Detections",
    "TrackStatus",
    "Track",
    "Tracks",
    "Pose",
    "Poses",
    "PlayerStats",
    "POINT_LABEL_FLOOR",
    "POINT_LABEL_FURNITURE",
    "POINT_LABEL_NONE",
]

# Per-point ground-truth labels that are not a player id.
POINT_LABEL_FLOOR = -1
POINT_LABEL_FURNITURE = -2
POINT_LABEL_NONE = -3  # noise, background, anything else


@dataclass(frozen=True)
class LidarNode:
    """One LiDAR (e.g. a Livox Mid-100) with its pose: sensor frame -> court frame."""

    node_id: str
    rotation: np.ndarray  # (3, 3) float64, sensor -> court: p_court = R @ p_sensor + t
    translation: np.ndarray  # (3,) float64, metres
    model: str = "mid100"  # "mid40" | "mid100" | other
    units: int = 3  # Mid-40 units inside the device

    def to_court(self, points: np.ndarray) -> np.ndarray:
        """Transform (N, >=3) sensor-frame points to the court frame (extra columns kept)."""
        out = np.array(points, dtype=np.float32, copy=True)
        out[:, :3] = points[:, :3] @ self.rotation.T.astype(np.float32) + self.translation.astype(np.float32)
        return out


@dataclass(frozen=True)
class Rig:
    """All sensors of a venue: LiDAR nodes and cameras, with the court they look at."""

    name: str
    court: str  # a court name known to perception.geometry.courts ("basketball", "football", ...)
    nodes: tuple[LidarNode, ...]
    cameras: tuple[Camera, ...]
    rate_hz: float = 10.0

    def camera(self, camera_id: str) -> Camera:
        for cam in self.cameras:
            if cam.camera_id == camera_id:
                return cam
        raise KeyError(f"rig '{self.name}' has no camera '{camera_id}'")

    def node(self, node_id: str) -> LidarNode:
        for node in self.nodes:
            if node.node_id == node_id:
                return node
        raise KeyError(f"rig '{self.name}' has no LiDAR node '{node_id}'")


@dataclass
class SensorFrame:
    """One synchronised capture of every sensor."""

    frame_id: int  # monotonic
    t_capture_us: int  # int64 microseconds, Unix epoch
    clouds: dict[str, np.ndarray]  # node_id -> (N, 4) float32 x, y, z, intensity in the node's sensor frame
    images: dict[str, np.ndarray]  # camera_id -> (H, W, 3) uint8 BGR
    rig: Rig
    # Per-view 2D-pose input (simulated detector or files): camera_id -> (P, 15, 3) x, y, confidence
    pose2d: dict[str, np.ndarray] = field(default_factory=dict)
    # Which player (ground-truth id or -1) each pose2d row was detected for, camera_id -> (P,) int64
    pose2d_ids: dict[str, np.ndarray] = field(default_factory=dict)
    clouds_in_court_frame: bool = False  # True when a source already merged points in the court frame

    def merged_cloud(self) -> np.ndarray:
        """All points in the court frame, (N, 4) float32."""
        parts = []
        for node_id, pts in self.clouds.items():
            if self.clouds_in_court_frame:
                parts.append(np.asarray(pts, dtype=np.float32))
            else:
                parts.append(self.rig.node(node_id).to_court(pts))
        if not parts:
            return np.zeros((0, 4), np.float32)
        return np.concatenate(parts, axis=0)


@dataclass
class GroundTruth:
    """What really happened in one frame (simulator or annotated data)."""

    frame_id: int
    t_capture_us: int
    player_ids: np.ndarray  # (P,) int64
    boxes: np.ndarray  # (P, 7) float64: cx, cy, cz, l, w, h, yaw (court frame; cz = box centre height)
    joints: np.ndarray  # (P, 15, 3) float64, court frame
    on_court: np.ndarray  # (P,) bool: inside the playing area
    boxes2d: dict[str, np.ndarray] = field(default_factory=dict)  # camera_id -> (P, 4) x0, y0, x1, y1 px
    visibility: dict[str, np.ndarray] = field(default_factory=dict)  # camera_id -> (P,) float visible fraction
    point_labels: dict[str, np.ndarray] = field(default_factory=dict)  # node_id -> (N,) int32 player id or label
    teams: np.ndarray | None = None  # (P,) int64 team index (0, 1; 2 = referee), or None


@dataclass
class Detections:
    """3D player boxes found in one frame."""

    frame_id: int
    t_capture_us: int
    boxes: np.ndarray  # (N, 7) float64: cx, cy, cz, l, w, h, yaw in the court frame
    scores: np.ndarray  # (N,) float64 in [0, 1]
    camera_ids: tuple[str, ...] = ()  # the order of the per-view columns below
    boxes2d: np.ndarray | None = None  # (N, C, 4) float64 projected 2D boxes x0, y0, x1, y1 (px)
    valid2d: np.ndarray | None = None  # (N, C) bool: the view sees this player unhidden
    features: np.ndarray | None = None  # (N, C, D) float32 appearance features per view (optional)
    points: list[np.ndarray] | None = None  # per detection (Ni, 4) court-frame points (optional)
    # (M, 7) boxes of people just off the court (the geometric detector's outer band): never players; the
    # tracker only uses them to keep following a confirmed player who walks off. None = not reported.
    outside_boxes: np.ndarray | None = None

    def __len__(self) -> int:
        return int(self.boxes.shape[0])

    @property
    def centers(self) -> np.ndarray:
        return self.boxes[:, :3]

    @staticmethod
    def empty(frame_id: int, t_capture_us: int) -> Detections:
        return Detections(frame_id, t_capture_us, np.zeros((0, 7)), np.zeros((0,)))


class TrackStatus(enum.IntEnum):
    """Lifecycle of a track (values are on the wire: never renumber)."""

    TENTATIVE = 0
    CONFIRMED = 1
    LOST = 2
    REGAINED = 3
    LEFT = 4  # off the field: followed there (time_since_update 0) or kept for regain across its edge


# the statuses of a track that follows someone (on the field or off it), not a tentative or lost one
OBSERVED_STATUSES = (TrackStatus.CONFIRMED, TrackStatus.REGAINED, TrackStatus.LEFT)


@dataclass
class Track:
    """One player's track state after a frame."""

    track_id: int
    box: np.ndarray  # (7,) float64 cx, cy, cz, l, w, h, yaw
    velocity: np.ndarray  # (3,) float64 m/s
    status: TrackStatus
    score: float = 1.0
    hits: int = 0  # frames matched so far
    age: int = 0  # frames since birth
    time_since_update: int = 0  # frames since the last match
    detection_index: int = -1  # index into this frame's Detections, -1 when unmatched
    identity_id: int = 0  # player identity (perception.identity) of this track; 0 = not identified

    @property
    def position(self) -> np.ndarray:
        return self.box[:3]


@dataclass
class Tracks:
    """All track states after one frame."""

    frame_id: int
    t_capture_us: int
    tracks: list[Track]
    # track_id -> (G, 8) float64 rows frame_id, cx, cy, cz, l, w, h, yaw for earlier frames it was not
    # reported in: the gap a regain closed or a short miss (linear interpolation), or a new track's
    # tentative frames, so recorders / evaluation can back-fill them.
    gap_fills: dict[int, np.ndarray] = field(default_factory=dict)
    # Filled by a regain that absorbed a young track: young track_id -> the regained (old) track_id.
    merged: dict[int, int] = field(default_factory=dict)
    # track_id -> (D,) float32 unit appearance feature of this frame's match (the mean of its views'), for the
    # tracks whose crops went into their memory bank this frame (a crowded match's crops show two players)
    features: dict[int, np.ndarray] = field(default_factory=dict)

    def confirmed(self) -> list[Track]:
        return [t for t in self.tracks if t.status in (TrackStatus.CONFIRMED, TrackStatus.REGAINED)]


class PoseState(enum.IntEnum):
    """What a Pose rests on (the wire's ``PoseState``; 0 is left to writers older than schema v3)."""

    ESTIMATED = 1  # LiDAR points and 2D-pose evidence (or triangulated 2D poses)
    NOT_ESTIMATED = 2  # no evidence this frame: joints are NaN and travel empty; never an invented skeleton
    POINTS_ONLY = 3  # LiDAR points alone (no 2D pose in any view)
    IMAGES_ONLY = 4  # 2D poses alone (no LiDAR points)
    IMPLAUSIBLE = 5  # joints present but the bones leave the player's body profile


@dataclass
class Pose:
    """One player's 3D skeleton (``state`` says what it rests on; NOT_ESTIMATED carries NaN joints)."""

    track_id: int
    joints: np.ndarray  # (15, 3) float64 court frame
    confidence: np.ndarray  # (15,) float64 in [0, 1]
    state: PoseState = PoseState.ESTIMATED


@dataclass
class Poses:
    """3D skeletons of every tracked player in one frame."""

    frame_id: int
    t_capture_us: int
    poses: dict[int, Pose]


@dataclass
class PlayerStats:
    """Analytics of one player so far (live) or over a recording (batch)."""

    player_id: int
    playing_time_s: float = 0.0
    distance_m: float = 0.0
    speed_mps: float = 0.0  # current
    mean_speed_mps: float = 0.0
    top_speed_mps: float = 0.0
    sprint_distance_m: float = 0.0
    sprint_time_s: float = 0.0
    sprint_count: int = 0
    jog_time_s: float = 0.0
    hsr_distance_m: float = 0.0  # high-speed running: at or above the player's HSR threshold
    hsr_time_s: float = 0.0
    accelerations: int = 0
    decelerations: int = 0
    metres_per_minute: float = 0.0
    mean_position: np.ndarray = field(default_factory=lambda: np.zeros(2))  # (2,) x, y
    zone_time_s: dict[str, float] = field(default_factory=dict)
    zone_distance_m: dict[str, float] = field(default_factory=dict)
    heatmap: np.ndarray | None = None  # (nx, ny) seconds per bin
    identity_id: int = 0  # = player_id when kept per player identity (perception.identity); 0 = per track id
