"""The perception loop: the only place that wires the stages together.

    SensorFrame -> detector.step -> Detections -> tracker.step -> Tracks -> pose.step -> Poses
                -> stats.step (identity layer: track id -> player identity) -> {identity: PlayerStats}
                -> body profiles (height, bone lengths per track; refreshed once a second)

Each stage is chosen by configuration (geometric vs BEV detector, triangulation vs PointVoxel pose) and timed
with ``StageTimers`` (read by ``/metrics`` and ``courtside bench pipeline``). A frame that a stage cannot
process raises a typed error; ``Pipeline.run`` logs it, counts it and goes on with the next frame.
"""

from __future__ import annotations

import dataclasses
import logging
import sys
import time
from collections import deque
from collections.abc import Iterable, Iterator
from concurrent.futures import Future, ThreadPoolExecutor
from contextlib import contextmanager
from dataclasses import dataclass, field

import numpy as np

from perception.config import CourtsideConfig
from perception.errors import CourtsideError, DataSourceError
from perception.geometry.courts import Court
from perception.timing import StageTimers
from perception.types import Detections, PlayerStats, Poses, Rig, SensorFrame, Tracks

__all__ = ["PipelineOutput", "Pipeline", "PipelineOptions"]

log = logging.getLogger(__name__)

_STAGES = ("detection", "tracking", "pose2d", "pose_prep", "pose_heat", "pose", "stats", "profiles")


@dataclass(frozen=True)
class PipelineOptions:
    """Which implementation runs each stage."""

    detector: str = "geometric"  # "geometric" | "bev"
    detector_checkpoint: str | None = None
    pose: str | None = "fast"  # None (no pose) | "triangulation" | "fast" | "full"
    pose_checkpoint: str | None = None
    appearance: bool = True  # use camera images for the tracker's appearance term
    stats: bool = True
    # keep the stats per player identity (perception.identity: track fragments merged; roster size from
    # ``tracking.roster_size``) and label each track with its ``identity_id``
    identities: bool = True
    profiles: bool = True  # measure each track's body profile from its poses (needs a pose stage)
    profile_forget_s: float = 60.0  # drop a track's profile history after this long unseen
    # run the pose stage (and the profiles) in a child process, one frame behind detection + tracking
    # (``Pipeline.run`` only; ``step`` stays in-process)
    pose_process: bool = False
    pose_depth: int = 1  # frames detected ahead of the oldest pose in flight
    # run the pose stage (and the profiles) in a worker thread of this process, one frame behind detection +
    # tracking (``Pipeline.run`` only): the compiled kernels, torch and OpenCV release the GIL, so the two
    # threads share two cores; the outputs are the same and in the same order
    overlap: bool = False
    # with ``overlap``: the detection side also back-projects part of each frame's players' heatmaps, the share
    # balancing the two sides' CPU time (`perception.pipeline_balance.HeatShare`); the outputs are the same
    overlap_balance: bool = True
    # with ``overlap``: the interpreter's thread switch interval for the run (``sys.setswitchinterval``, ms;
    # 0: leave Python's, 5 ms), restored when the run ends. A thread returning from GIL-free work (a torch
    # operator, a compiled kernel) while the other runs Python waits for the GIL up to this long (the pose
    # thread waited a fifth of its time with 5 ms); 0.5 showed no wall-clock gain on the loaded 2-core VM
    overlap_switch_ms: float = 0.0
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
        from perception.pipeline_pose import steady_allocator
        from perception.tracking.tracker import Tracker

        steady_allocator()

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
            self.pose.warm_up()
        self.pose2d_source = None  # a real 2D-pose estimator run on the track boxes (None: the frame's own)
        if self.pose is not None and self.config.pose.pose2d_source != "frame":
            from perception.pose.pose2d_source import make_pose2d_source

            self.pose2d_source = make_pose2d_source(self.config.pose.pose2d_source, rig=rig)
        self.stats = self.identities = None
        if self.options.stats:
            from perception.analytics import StatsEngine

            if self.options.identities:
                from perception.identity import IdentityConfig, IdentityLayer

                self.identities = IdentityLayer(IdentityConfig(roster_size=self.config.tracking.roster_size))
            self.stats = StatsEngine(self.config.analytics, court=court, rate_hz=rig.rate_hz,
                                     identities=self.identities)
        self.profiles = None
        if self.options.profiles and self.pose is not None:
            from perception.pipeline_pose import ProfileStage

            self.profiles = ProfileStage(self.options.profile_forget_s)
        self.pose_worker = None  # perception.pipeline_pose.PoseProcess, started by run() with pose_process
        self.live_teams = None  # perception.analytics.teams_live.LiveTeams: fed each frame's crops when set

    def step(self, frame: SensorFrame) -> PipelineOutput:
        """Run every stage on one frame (raises the stage's typed error on bad input)."""
        out, frame = self._front(frame)
        self._back(out, frame, getattr(self.detector, "last_cloud", None))
        return self._finish(out)

    @contextmanager
    def _timed(self, timings_ms: dict[str, float], stage: str):
        """Time a stage of one frame into the pipeline's timers and that frame's ``timings_ms``."""
        t0 = time.perf_counter()
        try:
            yield
        finally:
            ms = (time.perf_counter() - t0) * 1000.0
            timings_ms[stage] = ms
            self.timers.add(stage, ms)

    def _back(self, out: PipelineOutput, frame: SensorFrame, cloud: np.ndarray | None, prep=None) -> None:
        """The pose stage and the body profiles of one frame, into ``out`` (``cloud``: the detector's;
        ``prep``: the frame's ``PoseEstimator.prepare`` when made already)."""
        if self.pose is not None:
            with self._timed(out.timings_ms, "pose"):
                out.poses = self.pose.step(frame, out.tracks, out.detections, cloud=cloud, prep=prep)
        if self.profiles is not None and out.poses is not None:
            with self._timed(out.timings_ms, "profiles"):
                out.profiles = self.profiles.step(out.poses, frame.t_capture_us)

    def _front(self, frame: SensorFrame) -> tuple[PipelineOutput, SensorFrame]:
        """Detection, tracking, the 2D-pose source and stats of one frame: the output without poses, and
        the frame the pose stage reads."""
        ms: dict[str, float] = {}
        with self._timed(ms, "detection"):
            dets = self.detector.step(frame)
        with self._timed(ms, "tracking"):
            tracks = self.tracker.step(dets, frame if self.options.appearance else None)
        if self.pose2d_source is not None:
            with self._timed(ms, "pose2d"):
                frame = self._detect_pose2d(frame, tracks)
        stats: dict[int, PlayerStats] = {}
        if self.stats is not None:
            with self._timed(ms, "stats"):
                stats = self.stats.step(tracks)
            if self.identities is not None:
                of_track = self.identities.holders()
                for tr in tracks.tracks:
                    tr.identity_id = of_track.get(tr.track_id, 0)
        if self.live_teams is not None:  # the kit-colour teams: crops cut here, classified in their own thread
            self.live_teams.submit(frame, tracks, dets)
        out = PipelineOutput(frame.frame_id, frame.t_capture_us, dets, tracks, None, stats, ms)
        return out, frame

    def _finish(self, out: PipelineOutput) -> PipelineOutput:
        """The output with this frame's stage timings in stage order, and their total."""
        out.timings_ms = {k: out.timings_ms[k] for k in _STAGES if k in out.timings_ms}
        out.timings_ms["total"] = sum(out.timings_ms.values())
        self.timers.add("total", out.timings_ms["total"])
        return out

    def _detect_pose2d(self, frame: SensorFrame, tracks: Tracks) -> SensorFrame:
        """The frame with its 2D poses replaced by the configured source's (run on the updated tracks)."""
        from perception.pose.estimator import PoseEstimator
        from perception.pose.pose2d_source import resolve_left_right_by_id, track_rects

        active = PoseEstimator.active_tracks(tracks)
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
        """Release what the stages hold (the 2D-pose worker process, the pose process)."""
        if self.pose2d_source is not None:
            self.pose2d_source.close()
        if self.pose_worker is not None:
            self.pose_worker.close()
            self.pose_worker = None

    def run(self, frames: Iterable[SensorFrame]) -> Iterator[PipelineOutput]:
        """Step through frames; a frame that fails with a Courtside error is logged, counted and skipped.

        With ``options.pose_process`` the pose stage runs in a child process (`perception.pipeline_pose`)
        one frame behind detection + tracking: the outputs are the same and in the same order, each comes
        when its poses are done.
        """
        if self.options.pose is not None and self.options.pose_process:
            yield from self._run_pipelined(frames)
            return
        if self.options.pose is not None and self.options.overlap:
            yield from self._run_overlapped(frames)
            return
        for frame in frames:
            try:
                yield self.step(frame)
            except CourtsideError as exc:
                self._skipped(frame, exc)

    def _skipped(self, frame, exc: CourtsideError) -> None:
        kind = type(exc).__name__
        self.errors[kind] = self.errors.get(kind, 0) + 1
        log.warning("frame %s skipped: %s", getattr(frame, "frame_id", "?"), exc)

    def _run_pipelined(self, frames: Iterable[SensorFrame]) -> Iterator[PipelineOutput]:
        """``run`` with the pose stage in a child process for the length of the run."""
        from perception.pipeline_pose import PoseProcess

        self.pose_worker = PoseProcess(self.rig, self.config, self.options, crop=self.pose.player_points)
        try:
            yield from self._pipelined(frames)
        finally:
            self.pose_worker.close()
            self.pose_worker = None

    def _pipelined(self, frames: Iterable[SensorFrame]) -> Iterator[PipelineOutput]:
        pending: deque[PipelineOutput] = deque()
        for frame in frames:
            try:
                out, pose_frame = self._front(frame)
                self.pose_worker.submit(pose_frame, out.tracks, out.detections,
                                        getattr(self.detector, "last_cloud", None))
                pending.append(out)
            except CourtsideError as exc:
                self._skipped(frame, exc)
            while len(pending) > self.options.pose_depth:
                done = self._collect(pending.popleft())
                if done is not None:
                    yield done
        while pending:
            done = self._collect(pending.popleft())
            if done is not None:
                yield done

    def _collect(self, out: PipelineOutput) -> PipelineOutput | None:
        """The oldest pending output completed with its poses from the pose process (None: refused)."""
        try:
            out.poses, out.profiles, ms = self.pose_worker.collect()
        except DataSourceError:  # the pose process is gone: the run cannot go on
            raise
        except CourtsideError as exc:
            self._skipped(out, exc)
            return None
        for stage, value in ms.items():
            self.timers.add(stage, value)
        out.timings_ms.update(ms)
        return self._finish(out)

    def _run_overlapped(self, frames: Iterable[SensorFrame]) -> Iterator[PipelineOutput]:
        """``run`` with the pose stage of frame k in a worker thread while frame k + 1 is detected and
        tracked; outputs in frame order, each when its poses are done. The players' crops and 2D
        association (``PoseEstimator.prepare``, stage ``pose_prep``) run on the detection side, and with
        ``options.overlap_balance`` the heatmaps of a share of the players (``prepare_heat``, stage
        ``pose_heat``), the share evening out the two threads' CPU (`perception.pipeline_balance`)."""
        from perception.pipeline_balance import HeatShare

        share = HeatShare() if self.options.overlap_balance else None
        pending: deque[tuple[PipelineOutput, Future, tuple]] = deque()
        with _switch_interval(self.options.overlap_switch_ms), ThreadPoolExecutor(
                1, thread_name_prefix="courtside-pose", **_same_kernel_threads()) as pool:
            for frame in frames:
                try:
                    t0 = time.thread_time()
                    out, pose_frame = self._front(frame)
                    cloud = getattr(self.detector, "last_cloud", None)
                    prep, taken, heat_s = self._prepared(out, pose_frame, cloud, share)
                except CourtsideError as exc:
                    self._skipped(frame, exc)
                    continue
                job = pool.submit(self._back_cpu, out, pose_frame, cloud, prep)
                pending.append((out, job, (len(prep.active), taken, heat_s, time.thread_time() - t0)))
                while len(pending) > self.options.pose_depth:
                    done = self._joined(*pending.popleft(), share)
                    if done is not None:
                        yield done
            while pending:
                done = self._joined(*pending.popleft(), share)
                if done is not None:
                    yield done

    def _prepared(self, out: PipelineOutput, frame: SensorFrame, cloud: np.ndarray | None, share
                  ) -> tuple[object, int, float]:
        """The overlapped loop's pose inputs of one frame on the detection side: the crops and 2D
        association, and with ``share`` (a `HeatShare`) the heatmaps of its share of the players; also how
        many players that was and its CPU seconds."""
        with self._timed(out.timings_ms, "pose_prep"):
            prep = self.pose.prepare(frame, out.tracks, out.detections, cloud=cloud)
        taken = 0 if share is None else share.players(len(prep.active))
        if taken == 0:
            return prep, 0, 0.0
        t0 = time.thread_time()
        with self._timed(out.timings_ms, "pose_heat"):
            prep = self.pose.prepare_heat(prep, taken)
        return prep, taken, time.thread_time() - t0

    def _back_cpu(self, out: PipelineOutput, frame: SensorFrame, cloud: np.ndarray | None, prep) -> float:
        """``_back`` in the pose thread: that thread's CPU seconds for it."""
        t0 = time.thread_time()
        self._back(out, frame, cloud, prep)
        return time.thread_time() - t0

    def _joined(self, out: PipelineOutput, job: Future, front: tuple = (), share=None) -> PipelineOutput | None:
        """The output once its pose job is done (None: the pose stage refused the frame); ``front``: the
        frame's (players, players back-projected on the detection side, their CPU s, that side's CPU s),
        which with the job's CPU seconds the ``share`` learns from."""
        try:
            back_s = job.result()
        except CourtsideError as exc:
            self._skipped(out, exc)
            return None
        if share is not None and front:
            share.update(front[0], front[1], front[2], front[3], back_s)
        return self._finish(out)


@contextmanager
def _switch_interval(ms: float):
    """The interpreter's thread switch interval at ``ms`` milliseconds while the block runs (0: unchanged)."""
    if ms <= 0:
        yield
        return
    old = sys.getswitchinterval()
    sys.setswitchinterval(ms / 1000.0)
    try:
        yield
    finally:
        sys.setswitchinterval(old)


def _same_kernel_threads() -> dict:
    """A worker thread's initializer giving it the calling thread's numba thread count (numba keeps the count
    per thread; a new thread would start at the pool's size)."""
    numba = sys.modules.get("numba")
    if numba is None:
        return {}
    return {"initializer": numba.set_num_threads, "initargs": (numba.get_num_threads(),)}
