"""The perception loop: the only place that wires the stages together.

    SensorFrame -> detector.step -> Detections -> tracker.step -> Tracks -> pose.step -> Poses
                -> stats.step -> {track_id: PlayerStats}
                -> body profiles (height, bone lengths per track; refreshed once a second)

Each stage is chosen by configuration (geometric vs BEV detector, triangulation vs PointVoxel pose) and timed
with ``StageTimers`` (read by ``/metrics`` and ``courtside bench pipeline``). A frame that a stage cannot
process raises a typed error; ``Pipeline.run`` logs it, counts it and goes on with the next frame.
"""

from __future__ import annotations

import dataclasses
import logging
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field

import numpy as np

from perception.config import CourtsideConfig
from perception.errors import CourtsideError
from perception.geometry.courts import Court
from perception.timing import StageTimers
from perception.types import Detections, PlayerStats, Poses, PoseState, Rig, SensorFrame, Tracks

__all__ = ["PipelineOutput", "Pipeline", "PipelineOptions"]

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class PipelineOptions:
    """Which implementation runs each stage."""

    detector: str = "geometric"  # "geometric" | "bev"
    detector_checkpoint: str | None = None
    pose: str | None = "fast"  # None (no pose) | "triangulation" | "fast" | "full"
    pose_checkpoint: str | None = None
    appearance: bool = True  # use camera images for the tracker's appearance term
    stats: bool = True
    profiles: bool = True  # measure each track's body profile from its poses (needs a pose stage)
    profile_forget_s: float = 60.0  # drop a track's profile history after this long unseen
    device: str = "cpu"  # torch device of the networks (detector, re-id, pose); see perception.device


@dataclass
class PipelineOutput:
    """Everything the loop produced for one frame."""

    frame_id: int
    t_capture_us: int
    detections: Detections
    tracks: Tracks
    poses: Poses | None
    stats: dict[int, PlayerStats] = field(default_factory=dict)
    timings_ms: dict[str, float] = field(default_factory=dict)
    # track id -> perception.pose.profile.BodyProfileEstimate; filled once a second (empty otherwise)
    profiles: dict = field(default_factory=dict)


class Pipeline:
    """Detection -> tracking -> pose -> stats, one ``step`` per sensor frame."""

    def __init__(self, rig: Rig, court: Court, config: CourtsideConfig | None = None,
                 options: PipelineOptions | None = None):
        from perception.detection import make_detector
        from perception.tracking.tracker import Tracker

        self.rig = rig
        self.court = court
        self.config = config or CourtsideConfig()
        self.options = options or PipelineOptions()
        self.timers = StageTimers()
        self.errors: dict[str, int] = {}
        self.detector = make_detector(self.options.detector, rig, court, self.config.detection,
                                      self.options.detector_checkpoint, device=self.options.device)
        self.tracker = Tracker(self.config.tracking, rig, court, device=self.options.device)
        self.pose = None
        if self.options.pose is not None:
            from perception.pose import make_pose_estimator

            self.pose = make_pose_estimator(self.config.pose, rig, checkpoint=self.options.pose_checkpoint,
                                            variant=self.options.pose, device=self.options.device)
        self.pose2d_source = None  # a real 2D-pose estimator run on the track boxes (None: the frame's own)
        if self.pose is not None and self.config.pose.pose2d_source != "frame":
            from perception.pose.pose2d_source import make_pose2d_source

            self.pose2d_source = make_pose2d_source(self.config.pose.pose2d_source, rig=rig)
        self.stats = None
        if self.options.stats:
            from perception.analytics import StatsEngine

            self.stats = StatsEngine(self.config.analytics, court=court, rate_hz=rig.rate_hz)
        self.profiles = None
        if self.options.profiles and self.pose is not None:
            from perception.pose.profile import BodyProfileTracker

            self.profiles = BodyProfileTracker()
        self._profile_next_us: int | None = None

    def step(self, frame: SensorFrame) -> PipelineOutput:
        """Run every stage on one frame (raises the stage's typed error on bad input)."""
        with self.timers.time("detection"):
            dets = self.detector.step(frame)
        with self.timers.time("tracking"):
            tracks = self.tracker.step(dets, frame if self.options.appearance else None)
        poses = None
        if self.pose is not None and self.pose2d_source is not None:
            with self.timers.time("pose2d"):
                frame = self._detect_pose2d(frame, tracks)
        if self.pose is not None:
            with self.timers.time("pose"):
                poses = self.pose.step(frame, tracks, dets)
        stats: dict[int, PlayerStats] = {}
        if self.stats is not None:
            with self.timers.time("stats"):
                stats = self.stats.step(tracks)
        profiles = {}
        if self.profiles is not None and poses is not None:
            with self.timers.time("profiles"):
                profiles = self._update_profiles(poses, frame.t_capture_us)
        timings = {k: self.timers.last(k) for k in ("detection", "tracking", "pose2d", "pose", "stats",
                                                    "profiles") if k in self.timers.samples}
        timings["total"] = sum(timings.values())
        self.timers.add("total", timings["total"])
        return PipelineOutput(frame.frame_id, frame.t_capture_us, dets, tracks, poses, stats, timings, profiles)

    def _detect_pose2d(self, frame: SensorFrame, tracks: Tracks) -> SensorFrame:
        """The frame with its 2D poses replaced by the configured source's (run on the updated tracks)."""
        from perception.pose.estimator import PoseEstimator
        from perception.pose.pose2d_source import resolve_left_right_by_id, track_rects

        active = PoseEstimator._active(tracks)
        boxes = np.stack([t.box for t in active]) if active else np.zeros((0, 7))
        projected = track_rects(self.rig.cameras, boxes)
        rects = {cid: rect[ok] for cid, (rect, ok) in projected.items()}
        pose2d = self.pose2d_source.detect(frame, rects)
        rows = {cid: np.flatnonzero(ok) for cid, (_, ok) in projected.items()}  # each row's track
        if all(len(pose2d.get(cid, ())) == len(r) for cid, r in rows.items()):  # a row per box: L/R fix
            pose2d, _ = resolve_left_right_by_id(pose2d, rows, self.rig.cameras)
        ids = {cid: np.full(len(p), -1, np.int64) for cid, p in pose2d.items()}
        return dataclasses.replace(frame, pose2d=pose2d, pose2d_ids=ids)

    def close(self) -> None:
        """Release what the stages hold (the 2D-pose worker process)."""
        if self.pose2d_source is not None:
            self.pose2d_source.close()

    def _update_profiles(self, poses: Poses, t_us: int) -> dict:
        """Feed this frame's poses to the body profiles; once a second return every current estimate."""
        for pose in poses.poses.values():  # only poses that rest on evidence and look like a body
            if pose.state not in (PoseState.NOT_ESTIMATED, PoseState.IMPLAUSIBLE):
                self.profiles.update(pose, t_us)
        if self._profile_next_us is not None and t_us < self._profile_next_us:
            return {}
        self._profile_next_us = t_us + 1_000_000
        self.profiles.forget_unseen(t_us - int(self.options.profile_forget_s * 1e6))
        return self.profiles.estimates()

    def run(self, frames: Iterable[SensorFrame]) -> Iterator[PipelineOutput]:
        """Step through frames; a frame that fails with a Courtside error is logged, counted and skipped."""
        for frame in frames:
            try:
                yield self.step(frame)
            except CourtsideError as exc:
                kind = type(exc).__name__
                self.errors[kind] = self.errors.get(kind, 0) + 1
                log.warning("frame %s skipped: %s", getattr(frame, "frame_id", "?"), exc)
