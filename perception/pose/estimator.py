"""The pose stage: ``step(frame, tracks, detections) -> Poses`` for every player of a frame, batched.

    est = make_pose_estimator(config.pose, rig, checkpoint=None, variant="fast")
    poses = est.step(frame, tracks, detections)
    est.profiles()                     # track_id -> BodyProfileEstimate (for the roster)

Per track updated this frame (``time_since_update == 0``, not LOST / LEFT):

1. its points: ``Detections.points[track.detection_index]`` when the detector attached them, else the
   merged cloud cropped around the track box (`perception.pose.volume.crop_points`);
2. its 2D pose in every view: ``frame.pose2d`` associated to the track by projecting the track box into
   the view and matching 2D keypoint boxes (`perception.pose.association`; ground-truth ids in
   ``frame.pose2d_ids`` are never read here);
3. PointVoxel (all players in batches) or, without a checkpoint, triangulation;
4. with ``pose.bone_fit`` (default), each pose fitted to its track's median bone lengths so far
   (`perception.pose.bonefit`; the raw pose feeds the body profile).

The network's per-joint confidence is ``1 - H_j / ln(R^3)`` (H_j the joint's soft-max entropy); the
triangulation's is the mean 2D confidence of its inlier views (0 for a joint it could not place, which
then takes the PointVoxel-free fallback position: the track box centre).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch

from perception.errors import ConfigError, PipelineError
from perception.pose.association import associate_pose2d
from perception.pose.backprojection import CameraTensors
from perception.pose.bonefit import fit_frame, fit_sequence
from perception.pose.config import TTA_CHOICES, PoseConfig
from perception.pose.model import WEIGHTS_DIR, PoseModel
from perception.pose.profile import BodyProfileEstimate, BodyProfileTracker
from perception.pose.triangulation import triangulate_pose
from perception.pose.volume import crop_points, cube_centre
from perception.skeleton import NUM_JOINTS
from perception.types import Detections, Pose, Poses, Rig, SensorFrame, Track, Tracks, TrackStatus

__all__ = ["PoseEstimator", "make_pose_estimator", "shipped_checkpoint"]


def shipped_checkpoint(variant: str) -> Path | None:
    """The checkpoint shipped for a variant (``weights/<variant>.pt``), or None."""
    p = WEIGHTS_DIR / f"{variant}.pt"
    return p if p.exists() else None


class PoseEstimator:
    """3D pose of every tracked player (state: the body-profile history).

    Args:
        config: the pose section.
        rig: the rig whose cameras the 2D poses come from.
        model: a PointVoxel model, or None for triangulation.
    """

    def __init__(self, config: PoseConfig, rig: Rig, model: PoseModel | None = None):
        if config.tta not in TTA_CHOICES:
            raise ConfigError("pose.tta", f"must be one of {', '.join(TTA_CHOICES)}, got '{config.tta}'")
        self.config = config
        self.rig = rig
        self.model = model
        self.cams = CameraTensors(rig.cameras) if rig.cameras else None
        self.profile_tracker = BodyProfileTracker(config.profile_min_frames)
        self.name = "triangulation" if model is None else f"pointvoxel-{model.cfg.variant}"

    @staticmethod
    def _active(tracks: Tracks) -> list[Track]:
        return [t for t in tracks.tracks if t.time_since_update == 0
                and t.status not in (TrackStatus.LOST, TrackStatus.LEFT)]

    def _points(self, frame: SensorFrame, track: Track, detections: Detections | None,
                cloud: np.ndarray | None) -> tuple[np.ndarray, np.ndarray | None]:
        if detections is not None and detections.points is not None and 0 <= track.detection_index < len(
                detections.points):
            return np.asarray(detections.points[track.detection_index])[:, :3], cloud
        if cloud is None:  # once per frame; the floor (most of the cloud) goes first, crops get cheaper
            cloud = frame.merged_cloud()
            cloud = cloud[cloud[:, 2] > self.config.floor_clear_m]
        return crop_points(cloud, track.box, self.config.crop_margin_m, self.config.floor_clear_m,
                           self.config.max_points), cloud

    def estimate(self, points: list[np.ndarray], centres: np.ndarray, pose2d: np.ndarray,
                 boxes: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Joints (P, 15, 3) and confidences (P, 15) from prepared inputs (network or triangulation)."""
        P = len(points)
        if P == 0:
            return np.zeros((0, NUM_JOINTS, 3)), np.zeros((0, NUM_JOINTS))
        if self.model is not None:
            joints, ent = self.model.predict(points, centres, pose2d, self.cams, self.config.batch_size,
                                             self.config.tta)
            return joints, self.model.confidence(ent)
        joints = np.zeros((P, NUM_JOINTS, 3))
        conf = np.zeros((P, NUM_JOINTS))
        for i in range(P):
            r = triangulate_pose(pose2d[i], self.rig.cameras, self.config.triangulation)
            j = np.where(np.isfinite(r.joints), r.joints, np.asarray(boxes[i][:3])[None, :])
            joints[i], conf[i] = j, r.confidence
        return joints, conf

    def mobility(self, conf: np.ndarray) -> np.ndarray | None:
        """How far each joint may move in the bone fit: ``PoseModel.mobility`` for the network (None: equally)."""
        return None if self.model is None else self.model.mobility(conf)

    def fit_samples(self, joints: np.ndarray, conf: np.ndarray, player_ids: np.ndarray,
                    frame_ids: np.ndarray) -> np.ndarray:
        """The bone fit over samples in frame order, a fresh profile per player (``player_ids``: one id per
        player per sequence, e.g. `SampleSet.player_keys`)."""
        return fit_sequence(joints, conf, self.mobility(conf), player_ids, frame_ids,
                            self.config.bone_fit_min_frames, self.config.bone_fit_iters)

    def step(self, frame: SensorFrame, tracks: Tracks, detections: Detections | None = None) -> Poses:
        """Poses of the tracks updated this frame.

        Raises:
            PipelineError: the frame's rig has other cameras than the estimator's.
        """
        active = self._active(tracks)
        poses: dict[int, Pose] = {}
        if not active:
            return Poses(frame.frame_id, frame.t_capture_us, poses)
        if frame.pose2d and any(cid not in {c.camera_id for c in self.rig.cameras} for cid in frame.pose2d):
            raise PipelineError("pose", f"frame {frame.frame_id} has 2D poses of cameras the rig '{self.rig.name}' "
                                "does not have")
        cloud = None
        points = []
        for t in active:
            pts, cloud = self._points(frame, t, detections, cloud)
            points.append(pts)
        boxes = np.stack([t.box for t in active])
        centres = np.stack([cube_centre(p, b) for p, b in zip(points, boxes, strict=True)])
        pose2d = associate_pose2d(boxes, self.rig.cameras, frame.pose2d, self.config.assoc_min_affinity)
        joints, conf = self.estimate(points, centres, pose2d, boxes)
        ids = [int(t.track_id) for t in active]
        if self.config.bone_fit:  # feeds the raw poses to the profiles, then fits them
            joints = fit_frame(self.profile_tracker, ids, joints, conf, self.mobility(conf),
                               self.config.bone_fit_min_frames, self.config.bone_fit_iters)
        for k, tid in enumerate(ids):
            pose = Pose(tid, joints[k].astype(np.float64), conf[k].astype(np.float64))
            poses[tid] = pose
            if not self.config.bone_fit:
                self.profile_tracker.update(pose)
        return Poses(frame.frame_id, frame.t_capture_us, poses)

    def profiles(self) -> dict[int, BodyProfileEstimate]:
        """Published body profiles, track_id -> estimate (height, median bone lengths, confidence)."""
        return self.profile_tracker.estimates()


def make_pose_estimator(config: PoseConfig | None, rig: Rig, checkpoint: str | Path | None = None,
                        variant: str | None = None) -> PoseEstimator:
    """The pose stage for a rig.

    Args:
        config: the pose section (None: defaults).
        rig: the rig.
        checkpoint: a PointVoxel checkpoint; None -> ``config.checkpoint``, then the shipped
            ``weights/<variant>.pt``; when none exists (or ``variant == "triangulation"`` or
            ``config.estimator == "triangulation"``) the estimator triangulates.
        variant: "fast" | "full" | "triangulation" | None (None: "fast").

    Raises:
        ConfigError: an unknown variant or estimator.
        SensorFileError: the checkpoint cannot be read.
    """
    config = config or PoseConfig()
    variant = variant or "fast"
    if variant not in ("fast", "full", "triangulation"):
        raise ConfigError("pose.variant", f"must be fast, full or triangulation, got '{variant}'")
    if config.estimator not in ("auto", "triangulation"):
        raise ConfigError("pose.estimator", f"must be auto or triangulation, got '{config.estimator}'")
    torch.set_num_threads(max(1, min(config.threads, 2)))
    if variant == "triangulation" or config.estimator == "triangulation":
        return PoseEstimator(config, rig, None)
    path = checkpoint or config.checkpoint or shipped_checkpoint(variant)
    if not path:
        return PoseEstimator(config, rig, None)
    return PoseEstimator(config, rig, PoseModel.load(path))
