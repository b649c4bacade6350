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
triangulation's is the mean 2D confidence of its inlier views; a joint it could not place is NaN with
confidence 0 (never parked anywhere), and moves freely in the bone fit.

Each pose says what it rests on (``Pose.state``, `perception.types.PoseState`; the rules in
`perception.pose.states`): a player with no 2D pose in any view gets the points-only checkpoint's estimate
(POINTS_ONLY) when one is configured or shipped (``weights/points.pt``), else NOT_ESTIMATED (NaN joints);
a player with 2D poses but no LiDAR points is triangulated (IMAGES_ONLY); a skeleton whose bones leave the
player's body profile by more than ``pose.plausible_max_deviation`` (40 %) after the bone fit is IMPLAUSIBLE,
its confidences scaled by ``pose.implausible_confidence_scale`` (`perception.pose.plausibility`; below the
limit, confidences fall from 1x at a quarter of the limit to 0.4x at it, `doubt_factor`); a raw
pose more than ``pose.profile_max_deviation`` (100 %) off does not feed the body profile.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from perception.errors import ConfigError, PipelineError
from perception.pose.association import associate_pose2d
from perception.pose.backprojection import CameraTensors
from perception.pose.bonefit import fit_frame, fit_sequence, symmetric_lengths
from perception.pose.calibration_evidence import TrackEvidence, causal_means, frame_evidence
from perception.pose.config import TTA_CHOICES, PoseConfig, cube_columns_for, mirror_check_enabled
from perception.pose.engine import resolve_engine
from perception.pose.model import WEIGHTS_DIR, HeatPart, PoseModel
from perception.pose.plausibility import doubt_factor, reference_lengths, skeleton_deviation
from perception.pose.pose2d_consistency import disagreement_2d, make_consistent
from perception.pose.pose_mirror import MirrorCheck, unmirror_samples
from perception.pose.profile import BodyProfileEstimate, BodyProfileTracker
from perception.pose.states import (
    ROUTE_IMAGES,
    ROUTE_MAIN,
    ROUTE_POINTS,
    ROUTE_TRIANGULATE,
    check_inputs,
    route_players,
    warn_frame_inputs,
)
from perception.pose.triangulation import triangulate_pose
from perception.pose.volume import CloudCrops, crop_points, cube_centre
from perception.skeleton import NUM_JOINTS
from perception.types import Detections, Pose, Poses, PoseState, Rig, SensorFrame, Track, Tracks, TrackStatus

__all__ = ["PoseEstimator", "PosePrep", "make_pose_estimator", "shipped_checkpoint"]


@dataclass
class PosePrep:
    """One frame's inputs of the pose networks (``PoseEstimator.prepare``), in ``active`` order."""

    active: list[Track]  # the tracks estimated (``PoseEstimator.active_tracks``)
    points: list[np.ndarray]  # each one's court-frame points
    boxes: np.ndarray  # (P, 7) their boxes
    centres: np.ndarray  # (P, 3) cube centres
    pose2d: np.ndarray | None  # (P, V, 15, 3) associated 2D poses (None when no track is active)
    # the main-route players' heatmap volumes, the first made already (``PoseEstimator.prepare_heat``), or None
    heat: HeatPart | None = None
    # with ``heat``: every player's route and state (``PoseEstimator.routes``) and the consistency-checked 2D
    # poses (k, V, 15, 3) of the first k main-route players, the ones ``heat`` was made from
    routes: tuple[np.ndarray, np.ndarray] | None = None
    checked: np.ndarray | None = None


def shipped_checkpoint(variant: str, pose2d_source: str = "frame") -> Path | None:
    """The checkpoint shipped for a variant (``weights/<variant>.pt``; with 2D poses from MediaPipe,
    ``weights/<variant>_mediapipe.pt`` when shipped: trained with MediaPipe's 2D), or None."""
    if pose2d_source == "mediapipe" and (WEIGHTS_DIR / f"{variant}_mediapipe.pt").exists():
        return WEIGHTS_DIR / f"{variant}_mediapipe.pt"
    p = WEIGHTS_DIR / f"{variant}.pt"
    return p if p.exists() else None


class PoseEstimator:
    """3D pose of every tracked player (state: the body-profile history).

    Args:
        config: the pose section.
        rig: the rig whose cameras the 2D poses come from.
        model: a PointVoxel model, or None for triangulation.
        points_model: a points-only PointVoxel model for players with no 2D pose (None: they are
            NOT_ESTIMATED, or triangulated when the main estimator is triangulation and they have 2D).
        images_model: a heatmaps-only model for players with 2D poses but no points (None: triangulated).

    Raises:
        ConfigError: a bad ``pose.tta``, ``pose.max_views`` or ``pose.cube_columns``, or a checkpoint the rig cannot feed
            (`perception.pose.states`).
    """

    def __init__(self, config: PoseConfig, rig: Rig, model: PoseModel | None = None,
                 points_model: PoseModel | None = None, images_model: PoseModel | None = None):
        if config.tta not in TTA_CHOICES:
            raise ConfigError("pose.tta", f"must be one of {', '.join(TTA_CHOICES)}, got '{config.tta}'")
        if not isinstance(config.max_views, int) or config.max_views < 0:
            raise ConfigError("pose.max_views", f"must be a whole number >= 0 (0: every view), got {config.max_views!r}")
        self.columns = cube_columns_for(config, rig.court)  # pose.cube_columns, resolved by the court
        engine = resolve_engine(config.engine)  # pose.engine (torch where onnxruntime is not installed)
        for m in (model, points_model, images_model):
            if m is not None:
                check_inputs(m.cfg.mode, rig, m.path)
        for m, want, key in ((points_model, "points", "points"), (images_model, "heatmaps", "heatmaps")):
            if m is not None and m.cfg.mode != want:
                raise ConfigError(f"pose.{key}_checkpoint", f"{m.path} has input mode '{m.cfg.mode}', not '{want}'")
        config.consistency.validate()
        self.config = config
        self.rig = rig
        self.model = model
        self.points_model = points_model if rig.nodes else None
        self.images_model = images_model if rig.cameras else None
        self.cams = CameraTensors(rig.cameras) if rig.cameras else None
        for m in {id(m): m for m in (self.model, self.points_model, self.images_model) if m is not None}.values():
            m.set_engine(engine)
        self.profile_tracker = BodyProfileTracker(config.profile_min_frames)
        self.mirror = MirrorCheck()
        self.track_evidence = TrackEvidence()  # the evidence calibration stage's per-track running means
        self.mirror_on = mirror_check_enabled(config)
        self.name = "triangulation" if model is None else f"pointvoxel-{model.cfg.variant}"
        self._warned: set[str] = set()

    def warm_up(self) -> None:
        """Compile the networks' and the 2D consistency step's numba kernels now, on one stand-in player, so
        that the first frame with a player does not stall a live stream for seconds (the first run of a fresh
        install compiles them; later runs load them from numba's cache, about a second)."""
        from perception.pose.kernels import HAVE_NUMBA

        models = [m for m in (self.model, self.images_model) if m is not None and m.cfg.mode != "points"]
        if not HAVE_NUMBA or self.cams is None:
            return
        centre = np.array([[0.0, 0.0, 1.0]])
        box = np.array([[0.0, 0.0, 1.0, 0.5, 0.5, 1.8, 0.0]])
        pose2d = np.zeros((1, len(self.rig.cameras), NUM_JOINTS, 3), np.float32)
        for v, cam in enumerate(self.rig.cameras):
            pose2d[0, v, :, :2] = cam.project(centre)[0]
            pose2d[0, v, :, 2] = 1.0
        self.consistent_pose2d(pose2d, box)
        if not models:
            return
        points = [np.repeat(centre, 16, axis=0).astype(np.float32)]
        CloudCrops(points[0], self.config.floor_clear_m).crop(box[0])
        for m in models:
            m.predict(points, centre, pose2d, self.cams, 1, "none", self.config.max_views or None,
                      columns=self.columns)

    @staticmethod
    def active_tracks(tracks: Tracks) -> list[Track]:
        """The tracks the pose stage estimates: updated this frame and still on the court."""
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

    def player_points(self, frame: SensorFrame, tracks: Tracks, detections: Detections | None = None,
                      cloud: np.ndarray | None = None) -> list[np.ndarray]:
        """The points of each of ``active_tracks(tracks)``, in that order (what ``step`` crops; ``cloud``:
        the frame's merged court-frame cloud when the caller has it). With numba the crops come from one
        binned cloud (`perception.pose.volume.CloudCrops`: the same points, a fraction of the passes)."""
        from perception.pose.kernels import HAVE_NUMBA

        active = self.active_tracks(tracks)
        have = detections is not None and detections.points is not None
        need = [t for t in active if not (have and 0 <= t.detection_index < len(detections.points))]
        if HAVE_NUMBA and need:
            crops = CloudCrops(frame.merged_cloud() if cloud is None else cloud, self.config.floor_clear_m)
            cut = {id(t): crops.crop(t.box, self.config.crop_margin_m, self.config.max_points) for t in need}
            return [cut[id(t)] if id(t) in cut else self._points(frame, t, detections, None)[0] for t in active]
        if cloud is not None:
            cloud = cloud[cloud[:, 2] > self.config.floor_clear_m]
        points = []
        for t in active:
            pts, cloud = self._points(frame, t, detections, cloud)
            points.append(pts)
        return points

    def estimate(self, points: list[np.ndarray], centres: np.ndarray, pose2d: np.ndarray,
                 boxes: np.ndarray, model: PoseModel | None | str = "main", heat=None,
                 checked: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Joints (P, 15, 3) and confidences (P, 15) from prepared inputs (``model``: "main" = the
        estimator's own, None = triangulation, or a model; ``heat``: the first players' heatmap volumes,
        a `PoseModel.heat_part`; ``checked``: the first players' 2D poses after ``consistent_pose2d``,
        made already). Triangulation leaves a joint it cannot place NaN with confidence 0."""
        model = self.model if isinstance(model, str) else model
        P = len(points)
        if P == 0:
            return np.zeros((0, NUM_JOINTS, 3)), np.zeros((0, NUM_JOINTS))
        if model is None or model.cfg.mode != "points":
            pose2d = self._checked(pose2d, boxes, checked)
        if model is not None:
            joints, ent = model.predict(points, centres, pose2d, self.cams, self.config.batch_size,
                                        self.config.tta, self.config.max_views or None, heat,
                                        self.columns)
            return joints, model.confidence(ent)
        joints = np.full((P, NUM_JOINTS, 3), np.nan)
        conf = np.zeros((P, NUM_JOINTS))
        for i in range(P):
            r = triangulate_pose(pose2d[i], self.rig.cameras, self.config.triangulation)
            joints[i], conf[i] = r.joints, r.confidence
        return joints, conf

    def consistent_pose2d(self, pose2d: np.ndarray, boxes: np.ndarray) -> np.ndarray:
        """The players' 2D poses (P, V, 15, 3) after the multi-view consistency check
        (`perception.pose.pose2d_consistency`, ``pose.consistency``; unchanged when it is off)."""
        c = self.config.consistency
        if not c.enabled or len(self.rig.cameras) < 3:
            return pose2d
        return make_consistent(pose2d, self.rig.cameras, boxes, c.inlier, c.drop, c.floor, c.swap).pose2d

    def _checked(self, pose2d: np.ndarray, boxes: np.ndarray, checked: np.ndarray | None) -> np.ndarray:
        """``consistent_pose2d`` of the players, the first ``len(checked)`` taken from ``checked`` (each
        player's check is its own: the same values as checking them all at once)."""
        k = 0 if checked is None else min(len(checked), len(pose2d))
        if k == 0:
            return self.consistent_pose2d(pose2d, boxes)
        if k == len(pose2d):
            return checked[:k]
        return np.concatenate([checked[:k], self.consistent_pose2d(pose2d[k:], boxes[k:])])

    def rescale_by_2d(self, joints: np.ndarray, conf: np.ndarray, pose2d: np.ndarray, boxes: np.ndarray,
                      main: np.ndarray | None = None, raw: np.ndarray | None = None,
                      points: list[np.ndarray] | None = None, dev: np.ndarray | None = None,
                      ids: list[int] | None = None, keys: np.ndarray | None = None,
                      frame_ids: np.ndarray | None = None) -> np.ndarray:
        """(P, 15) confidences of the (fitted) joints after the main checkpoint's later calibration stage, for
        the players in ``main`` (bool (P,); None: all); unchanged without one. The evidence stage
        (`perception.pose.calibration_evidence`; ``raw``: the joints before the bone fit, None: ``joints``;
        ``points``: each player's points; ``dev``: the plausibility flag's deviations, ``deviation``, None: made
        here without track ids, against the nominal body; the track features from ``ids``, the players' track ids,
        through the estimator's running means, or with ``keys`` and ``frame_ids`` over samples in frame order per
        player, else this frame's own) when the file has one, else the 2D-agreement stage
        (`perception.pose.calibration.AgreementCalibration`)."""
        cal = getattr(self.model, "calibration", None)
        evidence, stage = getattr(cal, "evidence", None), getattr(cal, "agreement", None)
        if (stage is None and evidence is None) or len(conf) == 0:
            return conf
        if evidence is None and not self.rig.cameras:
            return conf
        idx = np.arange(len(conf)) if main is None else np.flatnonzero(main)
        out = np.array(conf, np.float64, copy=True)
        if len(idx) and evidence is not None:
            r = joints if raw is None else raw
            dev = self.deviation(list(range(len(conf))), joints, boxes) if dev is None else dev
            track = None
            if evidence.uses_track and (ids is not None or keys is not None):
                vals = frame_evidence(np.asarray(r)[idx], joints[idx])
                track = (causal_means(vals, np.asarray(keys)[idx], np.asarray(frame_ids)[idx]) if keys is not None
                         else self.track_evidence.means([ids[i] for i in idx], vals))
            f = evidence.features(out[idx], np.asarray(r)[idx], joints[idx], pose2d[idx], self.rig.cameras,
                                  boxes[idx], None if points is None else [points[i] for i in idx], dev[idx], track)
            out[idx] = evidence.apply(out[idx], f)
        elif len(idx):
            d = disagreement_2d(joints[idx], pose2d[idx], self.rig.cameras, boxes[idx])
            out[idx] = stage.apply(out[idx], d)
        return out

    def routes(self, points: list[np.ndarray], pose2d: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Each player's route and state (`perception.pose.states.route_players`) from the evidence it has."""
        P = len(points)
        seen2d = (np.asarray(pose2d)[..., 2] > 0).reshape(P, -1).sum(1) >= self.config.min_2d_joints
        has_pts = np.array([len(p) >= self.config.min_points for p in points], bool)
        mode = None if self.model is None else self.model.cfg.mode
        return route_players(mode, seen2d, has_pts, self.points_model is not None, self.images_model is not None)

    def prepare_heat(self, prep: PosePrep, players: int) -> PosePrep:
        """``prep`` with the heatmap volumes of its first ``players`` main-route players made (``step`` then
        back-projects only the others: the same values, part of the work moved to the caller's thread)."""
        if players <= 0 or not prep.active or self.model is None:
            return prep
        routes = self.routes(prep.points, prep.pose2d)
        main = np.flatnonzero(routes[0] == ROUTE_MAIN)
        idx = main[:players]
        if len(idx) == 0:
            return prep
        pose2d = self.consistent_pose2d(prep.pose2d[idx], prep.boxes[idx])  # as ``estimate`` sees them
        heat = self.model.heat_part(len(main), prep.centres[idx], pose2d, self.cams, self.config.max_views or None,
                                    self.columns)
        return prep if heat is None else replace(prep, heat=heat, routes=routes, checked=pose2d)

    def estimate_routed(self, points: list[np.ndarray], centres: np.ndarray, pose2d: np.ndarray,
                        boxes: np.ndarray, heat=None, routes: tuple[np.ndarray, np.ndarray] | None = None,
                        checked: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Joints (P, 15, 3), confidences (P, 15) and states (P,) of each player from the evidence it has
        (`perception.pose.states.route_players`); NOT_ESTIMATED players have NaN joints, confidence 0
        (``heat``, ``routes``, ``checked``: what ``prepare_heat`` made, the first main-route players'
        heatmap volumes and checked 2D poses and everyone's routes)."""
        P = len(points)
        routes, states = self.routes(points, pose2d) if routes is None else (routes[0], routes[1].copy())
        joints = np.full((P, NUM_JOINTS, 3), np.nan)
        conf = np.zeros((P, NUM_JOINTS))
        for route, model in ((ROUTE_MAIN, "main"), (ROUTE_POINTS, self.points_model), (ROUTE_TRIANGULATE, None),
                             (ROUTE_IMAGES, self.images_model)):
            idx = np.flatnonzero(routes == route)
            if len(idx) == 0:
                continue
            main = route == ROUTE_MAIN
            j, c = self.estimate([points[i] for i in idx], centres[idx], pose2d[idx], boxes[idx], model,
                                 heat if main else None, checked if main else None)
            joints[idx], conf[idx] = j, c
            if route == ROUTE_TRIANGULATE:
                few = np.isfinite(j).all(-1).sum(1) < self.config.min_placed_joints
                states[idx[few]] = int(PoseState.NOT_ESTIMATED)
        gone = states == int(PoseState.NOT_ESTIMATED)
        joints[gone], conf[gone] = np.nan, 0.0
        return joints, conf, states

    def mobility(self, conf: np.ndarray) -> np.ndarray:
        """How far each joint may move in the bone fit: ``PoseModel.mobility`` for the network, else
        ``1 / max(c, 1e-4)`` (a zero-confidence joint moves freely, its neighbours stay)."""
        if self.model is not None:
            return self.model.mobility(conf)
        return 1.0 / np.maximum(np.asarray(conf, np.float64), 1e-4)

    def unmirror_samples(self, joints: np.ndarray, conf: np.ndarray, player_ids: np.ndarray,
                         frame_ids: np.ndarray, centres: np.ndarray, rate_hz: float | np.ndarray
                         ) -> tuple[np.ndarray, np.ndarray]:
        """``step``'s mirror check (``pose.mirror_check``) over samples in frame order, a fresh history per
        player (`perception.pose.pose_mirror.unmirror_samples`); unchanged when it is off."""
        if not self.mirror_on:
            return joints, conf
        j, c, _ = unmirror_samples(joints, conf, player_ids, frame_ids, centres, rate_hz)
        return j, c

    def fit_samples(self, joints: np.ndarray, conf: np.ndarray, player_ids: np.ndarray,
                    frame_ids: np.ndarray) -> np.ndarray:
        """The bone fit over samples in frame order, a fresh profile per player (``player_ids``: one id per
        player per sequence, e.g. `SampleSet.player_keys`)."""
        return fit_sequence(joints, conf, self.mobility(conf), player_ids, frame_ids,
                            self.config.bone_fit_min_frames, self.config.bone_fit_iters)

    def deviation(self, ids: list[int], joints: np.ndarray, boxes: np.ndarray) -> np.ndarray:
        """(P,) skeleton deviations from each track's body profile so far (`perception.pose.plausibility`)."""
        prof = np.full((len(ids), 14), np.nan)  # NaN rows: no profile yet (the nominal body)
        for k, tid in enumerate(ids):
            med = self.profile_tracker.bone_lengths(int(tid), self.config.bone_fit_min_frames)
            if med is not None:
                prof[k] = med
        ref = reference_lengths(symmetric_lengths(prof), np.asarray(boxes, np.float64).reshape(-1, 7)[:, 5])
        return skeleton_deviation(joints, ref, boxes)

    def flag_implausible(self, ids: list[int], joints: np.ndarray, conf: np.ndarray, states: np.ndarray,
                         boxes: np.ndarray, dev: np.ndarray | None = None) -> np.ndarray:
        """(P,) deviations of the (fitted) poses from their tracks' body profiles (``dev``: made already);
        confidences are scaled by `doubt_factor` (from 1 at a quarter of the limit down to 0.4 at it) and poses
        above ``pose.plausible_max_deviation`` become IMPLAUSIBLE with their confidences scaled down further (in
        place)."""
        dev = self.deviation(ids, joints, boxes) if dev is None else dev
        conf *= doubt_factor(dev, self.config.plausible_max_deviation)[:, None]
        bad = (dev > self.config.plausible_max_deviation) & (states != int(PoseState.NOT_ESTIMATED))
        states[bad] = int(PoseState.IMPLAUSIBLE)
        conf[bad] *= self.config.implausible_confidence_scale
        return dev

    def prepare(self, frame: SensorFrame, tracks: Tracks, detections: Detections | None = None,
                cloud: np.ndarray | None = None, points: list[np.ndarray] | None = None) -> PosePrep:
        """What ``step`` reads of a frame besides its networks: the active tracks, their points, boxes, cube
        centres and associated 2D poses (pure: no state is read or changed, so it may run in another thread
        than ``step``; arguments as ``step``'s).

        Raises:
            PipelineError: the frame has 2D poses of cameras the estimator's rig does not have.
        """
        active = self.active_tracks(tracks)
        if not active:
            return PosePrep(active, [], np.zeros((0, 7)), np.zeros((0, 3)), None)
        rig_cams = {c.camera_id for c in self.rig.cameras}
        unknown = sorted(cid for cid in (frame.pose2d or {}) if cid not in rig_cams)
        if unknown:
            raise PipelineError("pose", f"frame {frame.frame_id}: pose2d has camera(s) {', '.join(unknown)} that "
                                f"rig '{self.rig.name}' does not have")
        if points is None:
            points = self.player_points(frame, tracks, detections, cloud)
        boxes = np.stack([t.box for t in active])
        centres = np.stack([cube_centre(p, b) for p, b in zip(points, boxes, strict=True)])
        pose2d = associate_pose2d(boxes, self.rig.cameras, frame.pose2d, self.config.assoc_min_affinity)
        return PosePrep(active, points, boxes, centres, pose2d)

    def step(self, frame: SensorFrame, tracks: Tracks, detections: Detections | None = None,
             cloud: np.ndarray | None = None, points: list[np.ndarray] | None = None,
             prep: PosePrep | None = None) -> Poses:
        """Poses of the tracks updated this frame, each with its ``state`` (``cloud``: the frame's merged
        court-frame cloud when the caller has it, e.g. the detector's; else it is merged here when needed;
        ``points``: each active track's points, ``player_points``, when the caller has cropped them;
        ``prep``: this frame's ``prepare`` when the caller has made it).

        Raises:
            PipelineError: the frame has 2D poses of cameras the estimator's rig does not have.
        """
        prep = self.prepare(frame, tracks, detections, cloud, points) if prep is None else prep
        poses: dict[int, Pose] = {}
        if not prep.active:
            return Poses(frame.frame_id, frame.t_capture_us, poses)
        model = self.model
        warn_frame_inputs(None if model is None else model.cfg.mode, None if model is None else model.path,
                          bool(frame.clouds), bool(frame.pose2d), self._warned)
        active, points, boxes, centres, pose2d = prep.active, prep.points, prep.boxes, prep.centres, prep.pose2d
        joints, conf, states = self.estimate_routed(points, centres, pose2d, boxes, prep.heat, prep.routes,
                                                    prep.checked)
        ids = [int(t.track_id) for t in active]
        usable = states != int(PoseState.NOT_ESTIMATED)
        if self.mirror_on:
            joints, conf, _ = self.mirror.apply(ids, joints, conf, np.stack([t.velocity for t in active]),
                                                usable & (states != int(PoseState.POINTS_ONLY)))
        feed = usable & (self.deviation(ids, joints, boxes) <= self.config.profile_max_deviation)
        u = np.flatnonzero(usable)
        raw = joints.copy()  # the evidence calibration stage reads how far the bone fit moved each joint
        if self.config.bone_fit and len(u):  # feeds the raw poses to the profiles, then fits them
            joints[u] = fit_frame(self.profile_tracker, [ids[k] for k in u], joints[u], conf[u],
                                  self.mobility(conf[u]), self.config.bone_fit_min_frames,
                                  self.config.bone_fit_iters, feed[u])
        elif not self.config.bone_fit:
            for k in np.flatnonzero(feed):
                self.profile_tracker.update(Pose(ids[k], joints[k], conf[k]))
        dev = self.deviation(ids, joints, boxes)
        if self.model is not None and len(u):
            main = states == (int(PoseState.POINTS_ONLY) if self.model.cfg.mode == "points" else
                              int(PoseState.IMAGES_ONLY) if self.model.cfg.mode == "heatmaps" else
                              int(PoseState.ESTIMATED))
            conf = self.rescale_by_2d(joints, conf, pose2d, boxes, main, raw, points, dev, ids)
        self.flag_implausible(ids, joints, conf, states, boxes, dev)
        for k, tid in enumerate(ids):
            poses[tid] = Pose(tid, joints[k].astype(np.float64), conf[k].astype(np.float64), PoseState(int(states[k])))
        return Poses(frame.frame_id, frame.t_capture_us, poses)

    def profiles(self) -> dict[int, BodyProfileEstimate]:
        """Published body profiles, track_id -> estimate (height, median bone lengths, confidence)."""
        return self.profile_tracker.estimates()


def make_pose_estimator(config: PoseConfig | None, rig: Rig, checkpoint: str | Path | None = None,
                        variant: str | None = None, device="cpu") -> PoseEstimator:
    """The pose stage for a rig.

    Args:
        config: the pose section (None: defaults).
        rig: the rig.
        checkpoint: a PointVoxel checkpoint; None -> ``config.checkpoint``, then the shipped
            ``weights/<variant>.pt`` (``<variant>_mediapipe.pt`` when ``pose.pose2d_source`` is mediapipe
            and it is shipped, `shipped_checkpoint`); when none exists (or ``variant == "triangulation"`` or
            ``config.estimator == "triangulation"``) the estimator triangulates.
        variant: "fast" | "full" | "triangulation" | None (None: "fast").
        device: torch device of the networks (the thread count is the command line's, perception.device).

    Raises:
        ConfigError: an unknown variant or estimator.
        SensorFileError: the checkpoint (or ``config.points_checkpoint``) cannot be read.
    """
    config = config or PoseConfig()
    variant = variant or "fast"
    if variant not in ("fast", "full", "triangulation"):
        raise ConfigError("pose.variant", f"must be fast, full or triangulation, got '{variant}'")
    if config.estimator not in ("auto", "triangulation"):
        raise ConfigError("pose.estimator", f"must be auto or triangulation, got '{config.estimator}'")
    points_path = config.points_checkpoint or shipped_checkpoint("points")
    points_model = PoseModel.load(points_path, device) if points_path else None
    images_path = config.heatmaps_checkpoint or shipped_checkpoint("heatmaps")
    images_model = PoseModel.load(images_path, device) if images_path else None
    if variant == "triangulation" or config.estimator == "triangulation":
        return PoseEstimator(config, rig, None, points_model)
    path = checkpoint or config.checkpoint or shipped_checkpoint(variant, config.pose2d_source)
    if not path:
        return PoseEstimator(config, rig, None, points_model)
    return PoseEstimator(config, rig, PoseModel.load(path, device), points_model, images_model)
