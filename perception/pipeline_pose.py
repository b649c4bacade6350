"""The pose stage (and the body profiles) in a process of its own, so that detection + tracking of frame k
run on one core while pose of frame k - 1 runs on the other (`perception.pipeline.Pipeline.run` with
``PipelineOptions.pose_process``).

    worker = PoseProcess(rig, config, options)
    worker.submit(frame, tracks, detections, cloud)      # in frame order
    poses, profiles, ms = worker.collect()               # the oldest submitted frame's result

The child is started with ``spawn`` (the parent runs threads: torch, a server's event loop), builds the same
``PoseEstimator`` and ``ProfileStage`` the in-process loop uses, and answers jobs in the order they came:
one queue in, one queue out, so the per-frame order and the one-way flow are kept. A job carries only what
the pose stage reads: the frame's 2D poses (no images, no clouds), the tracks, the detections and each
active track's points, cropped by the parent (`PoseEstimator.player_points`: a few hundred kB a football
frame where its merged cloud is ~2 MB). A frame the pose stage refuses comes back as its error, raised by
``collect``. The child runs one torch thread and, through its environment, one BLAS / OpenMP thread: the
parent and the child are two busy processes on two cores already.
"""

from __future__ import annotations

import dataclasses
import multiprocessing as mp
import os
import queue
import time
from typing import Any

import numpy as np

from perception.errors import CourtsideError, DataSourceError, PipelineError
from perception.types import Detections, Poses, PoseState, SensorFrame, Tracks

__all__ = ["PoseProcess", "ProfileStage", "slim_frame", "steady_allocator", "ONE_THREAD_ENV"]

# the child's thread pools, read by numpy's BLAS and OpenMP when they load (the child's environment)
ONE_THREAD_ENV = {"OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1", "NUMBA_NUM_THREADS": "1"}

_STOP = "stop"
_M_TRIM_THRESHOLD, _M_MMAP_THRESHOLD = -1, -3  # glibc mallopt parameters
_tuned = False


def steady_allocator(mmap_threshold: int = 32 << 20, trim_threshold: int = 256 << 20) -> bool:
    """Keep the process's big buffers on the heap (glibc only; once per process; False elsewhere).

    The loop allocates and frees the same tens of megabytes every frame (voxel volumes, network
    activations). glibc serves blocks above its mmap threshold with fresh ``mmap`` pages and returns them on
    free, so every frame page-faults them in again; its dynamic threshold usually adapts, but once numba's
    runtime has allocated in the process it did not (measured: the pose network 38 -> 72 ms a frame on
    basketball-4). A fixed threshold of 32 MB (glibc's maximum) and a trim threshold of 256 MB keep them.
    """
    global _tuned
    if _tuned:
        return True
    try:
        import ctypes
        import ctypes.util

        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6")
        ok = bool(libc.mallopt(_M_MMAP_THRESHOLD, int(mmap_threshold))) and bool(
            libc.mallopt(_M_TRIM_THRESHOLD, int(trim_threshold)))
    except (OSError, AttributeError):  # not glibc
        return False
    _tuned = ok
    return ok


class ProfileStage:
    """Each track's body profile from its poses; every estimate once a second (state: the profiles)."""

    def __init__(self, forget_s: float = 60.0):
        from perception.pose.profile import BodyProfileTracker

        self.tracker = BodyProfileTracker()
        self.forget_s = forget_s
        self._next_us: int | None = None

    def step(self, poses: Poses, t_us: int) -> dict:
        """Feed this frame's poses; once a second return every current estimate (else {})."""
        for pose in poses.poses.values():  # only poses that rest on evidence and look like a body
            if pose.state not in (PoseState.NOT_ESTIMATED, PoseState.IMPLAUSIBLE):
                self.tracker.update(pose, t_us)
        if self._next_us is not None and t_us < self._next_us:
            return {}
        self._next_us = t_us + 1_000_000
        self.tracker.forget_unseen(t_us - int(self.forget_s * 1e6))
        return self.tracker.estimates()


def slim_frame(frame: SensorFrame, cloud: np.ndarray | None, floor_clear_m: float, with_cloud: bool = True
               ) -> SensorFrame:
    """The frame as the pose stage reads it: its 2D poses and one merged court-frame cloud of the points above
    ``floor_clear_m`` (the floor is most of a cloud), no images; no cloud either without ``with_cloud`` (the
    players' points then travel cropped)."""
    if not with_cloud:  # an empty cloud, so that the frame still says it had LiDAR (the pose stage warns without)
        cols = next(iter(frame.clouds.values())).shape[1] if frame.clouds else 3
        clouds = {"merged": np.zeros((0, cols), np.float32)} if frame.clouds else {}
        return dataclasses.replace(frame, clouds=clouds, images={}, clouds_in_court_frame=True)
    if cloud is None:
        cloud = frame.merged_cloud()
    above = np.ascontiguousarray(cloud[cloud[:, 2] > floor_clear_m]) if len(cloud) else cloud
    clouds = {"merged": above} if frame.clouds else {}
    return dataclasses.replace(frame, clouds=clouds, images={}, clouds_in_court_frame=True)


def _serve(rig, config, options, jobs, results) -> None:
    """The child: build the pose and profile stages, then answer jobs until told to stop."""
    import torch

    from perception.pose import make_pose_estimator

    try:
        steady_allocator()
        torch.set_num_threads(1)
        pose = make_pose_estimator(config.pose, rig, checkpoint=options.pose_checkpoint, variant=options.pose)
        profiles = ProfileStage(options.profile_forget_s) if options.profiles else None
    except Exception as exc:  # noqa: BLE001 - reported to the parent as one line
        results.put(("fatal", f"{type(exc).__name__}: {exc}", time.process_time()))
        return
    results.put(("ready", None, time.process_time()))
    while True:
        job = jobs.get()
        if job == _STOP:
            return
        frame, tracks, dets, points = job
        try:
            t0 = time.perf_counter()
            poses = pose.step(frame, tracks, dets, points=points)
            t1 = time.perf_counter()
            prof = profiles.step(poses, frame.t_capture_us) if profiles is not None else {}
            ms = {"pose": 1000 * (t1 - t0)}
            if profiles is not None:
                ms["profiles"] = 1000 * (time.perf_counter() - t1)
            results.put(("ok", (poses, prof, ms), time.process_time()))
        except CourtsideError as exc:  # sent as its message (the errors' constructors take other arguments)
            results.put(("error", str(exc), time.process_time()))
        except Exception as exc:  # noqa: BLE001 - one line to the parent; the child goes on
            results.put(("error", f"frame {frame.frame_id}: {type(exc).__name__}: {exc}", time.process_time()))


class PoseProcess:
    """The pose stage in a spawned child process (see the module docstring).

    Args:
        rig: the rig.
        config: the whole ``CourtsideConfig`` (its pose section is used).
        options: the ``PipelineOptions`` (pose variant and checkpoint, profiles).
        timeout_s: longest wait for the child to start or to answer one frame.

    Raises:
        DataSourceError: the child could not build the pose stage or did not start in time.
    """

    def __init__(self, rig, config, options, timeout_s: float = 120.0, crop=None):
        ctx = mp.get_context("spawn")
        self.crop = crop  # the parent's PoseEstimator.player_points (None: the cloud travels, the child crops)
        self.timeout_s = timeout_s
        self.floor_clear_m = config.pose.floor_clear_m
        self._jobs = ctx.Queue()
        self._results = ctx.Queue()
        self._proc = ctx.Process(target=_serve, args=(rig, config, options, self._jobs, self._results),
                                 name="courtside-pose", daemon=True)
        saved = {k: os.environ.get(k) for k in ONE_THREAD_ENV}
        os.environ.update(ONE_THREAD_ENV)  # inherited by the spawned child only: the parent's pools are loaded
        try:
            self._proc.start()
        finally:
            for k, v in saved.items():
                if v is None:
                    os.environ.pop(k, None)
                else:
                    os.environ[k] = v
        self.pending = 0
        self.child_cpu_s = 0.0  # the child's CPU time so far (seconds), as of its last answer
        kind, msg = self._get()
        if kind != "ready":
            self.close()
            raise DataSourceError("pose process", str(msg))

    def _get(self) -> tuple[str, Any]:
        try:
            kind, payload, self.child_cpu_s = self._results.get(timeout=self.timeout_s)
        except queue.Empty:
            raise DataSourceError("pose process", f"no answer in {self.timeout_s:g} s") from None
        return kind, payload

    def submit(self, frame: SensorFrame, tracks: Tracks, detections: Detections | None,
               cloud: np.ndarray | None = None) -> None:
        """Queue one frame's pose job (``cloud``: its merged court-frame cloud when the caller has it)."""
        if self.crop is None:
            job = (slim_frame(frame, cloud, self.floor_clear_m), tracks, detections, None)
        else:  # the players' points cropped here: a fraction of the cloud's bytes through the pipe
            points = self.crop(frame, tracks, detections, cloud)
            job = (slim_frame(frame, None, self.floor_clear_m, with_cloud=False), tracks, detections, points)
        self._jobs.put(job)
        self.pending += 1

    def collect(self) -> tuple[Poses, dict, dict[str, float]]:
        """Poses, profile estimates and stage milliseconds of the oldest submitted frame.

        Raises:
            PipelineError: the pose stage refused that frame (the worker goes on with the next).
            DataSourceError: the child stopped answering.
        """
        kind, payload = self._get()
        self.pending -= 1
        if kind == "error":
            raise PipelineError("pose", payload)
        if kind != "ok":
            raise DataSourceError("pose process", str(payload))
        return payload

    def close(self) -> None:
        """Stop the child (waits briefly, then terminates it)."""
        if self._proc.is_alive():
            try:
                self._jobs.put(_STOP)
                self._proc.join(timeout=5.0)
            finally:
                if self._proc.is_alive():
                    self._proc.terminate()
