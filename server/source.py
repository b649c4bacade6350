"""Live sources: where the server's per-frame state (Tracks + Poses + capture time) comes from.

A ``LiveSource`` describes its game once (``info``: court, rig, roster, rate) and yields ``LiveState``
objects from ``states()``. Sources do no pacing and no network I/O; ``server.runner`` runs one in a
worker thread at the sensor rate. Implementations:

- ``SimulatedSource``: a simulated game. Backends, tried in this order by ``backend="auto"``:
  ``motion`` (``perception.sim.motion`` + ``perception.sim.bodies``: the simulator's own motion and
  bodies, without rendering sensors), ``simulator`` (``perception.sim.Simulator``, the ground truth of its
  full sensor frames; it renders LiDAR and cameras, well below 10 Hz on a small CPU, so "auto" picks it
  only when the motion backend is missing), ``walkers`` (``server.walkers``, built in). It streams the
  simulated ground truth; ``PerceptionSource`` runs a simulated game through perception instead.
- ``DatasetSource``: a sequence directory (``perception.io.dataset.open_dataset``) with ground truth;
  a bad sensor file is logged, counted in ``errors`` (and ``/metrics``) and skipped.
- ``server.replay.RecordingSource``: a recording written by ``server.recorder``.
"""

from __future__ import annotations

import itertools
import logging
from abc import ABC, abstractmethod
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from perception.analytics.teams_live import live_teams
from perception.errors import CourtsideError, DataSourceError
from perception.geometry.courts import Court, get_court
from perception.types import GroundTruth, PlayerStats, Poses, Rig, Tracks
from server import codec
from server.gtconvert import GroundTruthConverter, boxes_from_joints

__all__ = ["GameInfo", "LiveState", "LiveSource", "ProfileChanges", "GroundTruthConverter", "SimulatedSource", "DatasetSource",
           "PerceptionSource", "make_source", "SIM_BACKENDS"]

log = logging.getLogger(__name__)
SIM_BACKENDS = ("auto", "simulator", "motion", "walkers")


@dataclass
class GameInfo:
    """What does not change during a game (goes into Hello)."""

    game_id: str
    court: Court
    rig: Rig | None = None
    profiles: list = field(default_factory=list)  # BodyProfile-like objects (see codec.encode_profiles)
    rate_hz: float = 10.0
    is_replay: bool = False
    start_time_us: int = 0
    end_time_us: int = 0
    description: str = ""  # e.g. "simulated (walkers backend), ground truth"
    hello: object | None = None  # a ready pb.Hello to announce instead of building one (replays)
    analytics: object | None = None  # the stream's own stats thresholds (an AnalyticsConfig; None: the court's sport)
    player_max_mps: dict = field(default_factory=dict)  # player id -> own maximum speed (a team sheet's max_speed)
    # player id -> his own limits and thresholds (a team sheet's max_speed, max_accel, hsr_speed, accel_threshold:
    # a perception.analytics.config.PlayerProfile); its max speed wins over player_max_mps
    player_profiles: dict = field(default_factory=dict)


@dataclass
class LiveState:
    """Everything the stream carries for one frame."""

    frame_id: int
    t_capture_us: int  # int64 µs; the source's own clock (the runner may rebase it to the wall clock)
    tracks: Tracks
    poses: Poses
    stats: dict[int, PlayerStats] | None = None  # when the source computes analytics
    roster: list | None = None  # changed roster entries (pb.PlayerProfile), e.g. measured body profiles
    clock: object | None = None  # the game clock when the source has one (a replay's recorded clock): a ClockState


class LiveSource(ABC):
    """A source of per-frame state. Attributes: ``info`` (GameInfo), ``errors`` (bad inputs skipped)."""

    info: GameInfo
    errors: int = 0
    realtime: bool = True  # True: the runner paces it at info.rate_hz and stamps wall-clock capture times

    @abstractmethod
    def states(self) -> Iterator[LiveState]:
        """Yield states in capture order (may be endless)."""

    def close(self) -> None:
        """Release files / workers (default: nothing)."""
        return None


def _preset_rig(name: str) -> Rig | None:
    """The simulator's rig preset (for Hello's rig summary), or None when unavailable."""
    try:
        from perception.sim.rig import load_rig

        return load_rig(name)
    except Exception as exc:  # noqa: BLE001 - the rig summary is optional
        log.info("no rig summary for %s: %s", name, exc)
        return None


class SimulatedSource(LiveSource):
    """A simulated game (ground truth until perception is wired in).

    Args:
        players: people on court.
        seconds: length of one simulated game; with ``loop`` the game restarts (new seed) when it ends.
        seed: random seed.
        backend: one of SIM_BACKENDS ("auto" picks the first importable).
        rig: rig preset name for the simulator backend.
        game_id: id announced in Hello.
        loop: restart forever (a live server) instead of ending after ``seconds``.
    Raises:
        DataSourceError: unknown backend, or the asked backend is not importable.
    """

    def __init__(self, players: int = 10, seconds: float = 600.0, seed: int = 1, backend: str = "auto",
                 rig: str = "basketball-4", game_id: str = "sim", loop: bool = False, rate_hz: float = 10.0):
        if backend not in SIM_BACKENDS:
            raise DataSourceError(f"sim:{backend}", f"unknown backend; known: {', '.join(SIM_BACKENDS)}")
        self.players, self.seconds, self.seed, self.loop = players, seconds, seed, loop
        self.rig_name, self.rate_hz = rig, rate_hz
        order = ("motion", "simulator", "walkers") if backend == "auto" else (backend,)
        last: Exception | None = None
        for name in order:
            try:
                self._open = getattr(self, f"_open_{name}")
                gen = self._open(seed)
                first = next(gen)  # probe: a backend that cannot make one frame is not usable
                self._gen = itertools.chain([first], gen)
                self.backend = name
                break
            except ImportError as exc:  # the other engineers' modules may not exist yet
                last = exc
                log.info("sim backend %s unavailable: %s", name, exc)
            except Exception as exc:  # noqa: BLE001 - in "auto", a failing backend falls through to the next
                if backend != "auto":
                    raise DataSourceError(f"sim:{name}", f"cannot simulate: {exc}") from exc
                last = exc
                log.warning("sim backend %s failed (%s: %s); trying the next", name, type(exc).__name__, exc)
        else:
            raise DataSourceError(f"sim:{backend}", f"backend not available: {last}")
        court, rig_obj, profiles = self._meta
        self.info = GameInfo(game_id=game_id, court=court, rig=rig_obj, profiles=profiles, rate_hz=rate_hz,
                             description=f"simulated ({self.backend} backend), ground truth")

    # each _open_* returns an iterator of (frame_id, t_us, Tracks, Poses) and sets self._meta
    def _open_simulator(self, seed: int) -> Iterator[tuple[Tracks, Poses]]:
        from perception.sim import SimConfig, Simulator

        sim = Simulator(SimConfig(rig=self.rig_name, players=self.players, seconds=self.seconds, seed=seed,
                                  render_images=False, pose2d=False, rate_hz=self.rate_hz))
        self._meta = (sim.court, sim.rig, list(sim.profiles.values()))
        conv = GroundTruthConverter()
        return (conv.convert(gt) for _frame, gt in sim.frames())

    def _open_motion(self, seed: int) -> Iterator[tuple[Tracks, Poses]]:
        from perception.sim.bodies import BodyAnimator, make_profiles
        from perception.sim.motion import load_motion

        motion = load_motion("procedural", court="basketball", players=self.players, seconds=self.seconds,
                             seed=seed)
        profiles = make_profiles(motion.players, seed)
        self._meta = (motion.court, _preset_rig(self.rig_name), list(profiles.values()))
        animator = BodyAnimator(profiles, seed)
        return self._motion_frames(motion, animator)

    def _motion_frames(self, motion, animator) -> Iterator[tuple[Tracks, Poses]]:
        dt = 1.0 / self.rate_hz
        conv = GroundTruthConverter()
        n = int(round(min(self.seconds, motion.duration_s or self.seconds) * self.rate_hz))
        for k in range(n):
            st = motion.state(k * dt)
            joints = animator.step(st, dt)
            keep = [i for i, pid in enumerate(st.ids.tolist()) if st.present[i] and int(pid) in joints]
            ids = st.ids[keep]
            jj = np.stack([joints[int(p)] for p in ids]) if keep else np.zeros((0, 15, 3))
            boxes = boxes_from_joints(st.xy[keep], jj, st.heading[keep])
            gt = GroundTruth(k, int(round(k * dt * 1e6)), ids, boxes, jj, motion.court.contains(st.xy[keep]))
            yield conv.convert(gt)

    def _open_walkers(self, seed: int) -> Iterator[tuple[Tracks, Poses]]:
        from server.walkers import SimulatedWalkers

        walk = SimulatedWalkers(self.players, seed=seed, rate_hz=self.rate_hz)
        self._meta = (walk.court, None, list(walk.profiles.values()))
        return self._walker_frames(walk)

    def _walker_frames(self, walk) -> Iterator[tuple[Tracks, Poses]]:
        dt = 1.0 / self.rate_hz
        conv = GroundTruthConverter()
        for k in range(int(round(self.seconds * self.rate_hz))):
            ids, xy, v, joints = walk.step(dt)
            boxes = boxes_from_joints(xy, joints, walk.heading)
            gt = GroundTruth(k, int(round(k * dt * 1e6)), ids, boxes, joints, walk.court.contains(xy))
            tracks, poses = conv.convert(gt)
            v3 = np.zeros((len(v), 3))
            v3[:, :2] = v
            for t, vel in zip(tracks.tracks, v3, strict=True):  # the walkers know their true velocity
                t.velocity = vel
            yield tracks, poses

    def states(self) -> Iterator[LiveState]:
        frame_id, t_offset = 0, 0
        for game in itertools.count():
            gen = self._gen if game == 0 else self._open(self.seed + game)
            last_t = 0
            for tracks, poses in gen:
                last_t = tracks.t_capture_us
                yield _stamped(frame_id, t_offset + tracks.t_capture_us, tracks, poses)
                frame_id += 1
            if not self.loop:
                return
            t_offset += last_t + int(1e6 / self.rate_hz)


def _stamped(frame_id: int, t_us: int, tracks: Tracks, poses: Poses, stats=None, roster=None) -> LiveState:
    """The live state of one frame, with the stream's frame id and capture time written into both parts."""
    tracks.frame_id = poses.frame_id = frame_id
    tracks.t_capture_us = poses.t_capture_us = t_us
    return LiveState(frame_id, t_us, tracks, poses, stats, roster)


class ProfileChanges:
    """Which measured body profiles are worth re-announcing (new, or changed by >= 1 cm / 0.05 confidence)."""

    def __init__(self, height_step_m: float = 0.01, confidence_step: float = 0.05):
        self.height_step_m = height_step_m
        self.confidence_step = confidence_step
        self._sent: dict[int, tuple[float, float]] = {}

    def __call__(self, estimates: dict) -> list | None:
        """Roster entries (pb.PlayerProfile) for the estimates that changed; None when none did."""
        changed = []
        for tid, e in estimates.items():
            last = self._sent.get(tid)
            if last is None or abs(e.height_m - last[0]) >= self.height_step_m \
                    or abs(e.confidence - last[1]) >= self.confidence_step:
                changed.append(e)
                self._sent[tid] = (e.height_m, e.confidence)
        return codec.encode_measured_profiles(changed) if changed else None


def _open_dataset(path: str | Path):
    """``open_dataset`` with its error turned into the sources' DataSourceError."""
    from perception.io.dataset import open_dataset

    try:
        return open_dataset(path)
    except CourtsideError as exc:
        raise DataSourceError(str(path), f"cannot open as a dataset: {exc}") from None


class DatasetSource(LiveSource):
    """A sequence directory (ours or the paper's BasketBall layout) with ground truth.

    Args:
        path: the dataset directory.
        game_id: id announced in Hello (default: the directory name).
        loop: start again after the last frame.
    Raises:
        DataSourceError: the directory cannot be opened as a dataset.
    """

    def __init__(self, path: str | Path, game_id: str | None = None, loop: bool = False):
        self.dataset = _open_dataset(path)
        self.loop = loop
        self.errors = 0
        rig = self.dataset.rig
        self.info = GameInfo(game_id=game_id or Path(path).name, court=get_court(rig.court), rig=rig,
                             rate_hz=float(rig.rate_hz), description=f"dataset {path} ({self.dataset.format}), "
                             "ground truth")

    def states(self) -> Iterator[LiveState]:
        conv = GroundTruthConverter()
        frame_id, period_us = 0, int(1e6 / self.info.rate_hz)
        while True:
            for i in range(len(self.dataset)):
                try:
                    self.dataset.frame(i)  # reads (and so validates) the sensor files of the frame
                    gt = self.dataset.ground_truth(i)
                except CourtsideError as exc:
                    self.errors += 1
                    log.warning("skipping frame %d: %s", i, exc)
                    continue
                t = frame_id * period_us
                tracks, poses = (Tracks(frame_id, t, []), Poses(frame_id, t, {})) if gt is None else conv.convert(gt)
                yield _stamped(frame_id, t, tracks, poses)
                frame_id += 1
            if not self.loop:
                return


def _with_team_sheet(config, people: int):
    """``config`` (None: the defaults) with ``tracking.roster_size`` set to the simulated game's team sheet
    (players and officials) when the config leaves it unknown (0)."""
    import dataclasses

    from perception.config import CourtsideConfig

    config = config or CourtsideConfig()
    if config.tracking.roster_size:
        return config
    return dataclasses.replace(config, tracking=dataclasses.replace(config.tracking, roster_size=people))


class PerceptionSource(LiveSource):
    """The simulator's sensor frames through the perception loop (``perception.pipeline.Pipeline``).

    Detection -> tracking -> pose -> stats run in the source worker; a frame a stage cannot process is
    logged, counted in ``errors`` and skipped. Much slower than the ground-truth sources on a small CPU
    (it renders LiDAR and cameras, then runs every stage): frames are published as fast as they come.

    Args:
        players, seconds, seed, rig, game_id: the simulated game (``perception.sim.SimConfig``).
        image_scale: camera image scale of the simulator.
        pipeline_options: ``perception.pipeline.PipelineOptions`` (None = its defaults).
        sim_process: simulate in a child process (``perception.sim.worker``), so perception has the
            other core; the frames are the same.
    Raises:
        DataSourceError: the simulator or the pipeline cannot be built.
    """

    def __init__(self, players: int = 10, seconds: float = 600.0, seed: int = 1, rig: str = "basketball-4",
                 game_id: str = "sim", image_scale: float = 0.25, pipeline_options=None, config=None,
                 sim_process: bool = False):
        self.sim_process = sim_process
        self._early = None  # the child simulator, started first so that it builds while this process does
        try:
            from perception.pipeline import Pipeline
            from perception.sim import SimConfig, Simulator

            sim_config = SimConfig(rig=rig, players=players, seconds=seconds, seed=seed, image_scale=image_scale,
                                   render_images=True, pose2d=True)
            if sim_process:
                self._early = _start_sim_process(sim_config)
            self.sim = Simulator(sim_config)
            config = _with_team_sheet(config, len(self.sim.source.players))
            self.pipeline = Pipeline(self.sim.rig, self.sim.court, config=config, options=pipeline_options)
        except (ImportError, CourtsideError) as exc:
            self.close()
            raise DataSourceError("sim+perception", f"cannot build the simulator and pipeline: {exc}") from exc
        self.errors = 0
        self._profiles = ProfileChanges()
        # no declared roster: track ids come from the tracker, not from the simulator's player ids, so announcing the
        # simulated players' profiles would put their numbers and teams on the wrong tracks
        self.info = GameInfo(game_id=game_id, court=self.sim.court, rig=self.sim.rig,
                             profiles=[], rate_hz=float(self.sim.rig.rate_hz),
                             description="simulated sensors -> perception (detection, tracking, pose, stats)")

    def states(self) -> Iterator[LiveState]:
        if self.sim_process:
            frames, self._early = self._early or _start_sim_process(self.sim.config), None
            try:
                yield from perceived_states(self, frames)
            finally:
                frames.close()
        else:
            yield from perceived_states(self, (frame for frame, _gt in self.sim.frames()))

    def close(self) -> None:
        """Stop a child simulator that was started and never read."""
        if self._early is not None:
            self._early.close()
            self._early = None


def _start_sim_process(sim_config):
    from perception.sim.worker import frames_in_process

    return frames_in_process(sim_config)


@live_teams  # the kit-colour teams (config teams.live): into the roster, the officials out of the Stats
def perceived_states(source: LiveSource, frames) -> Iterator[LiveState]:
    """Each sensor frame through ``source.pipeline.run`` (with ``pose_process``, pose in a child process one
    frame behind); a frame a stage refuses is logged by the pipeline, counted in ``source.errors`` and skipped
    (the loop goes on)."""
    pipe, base = source.pipeline, source.errors
    for out in pipe.run(frames):
        source.errors = base + sum(pipe.errors.values())
        poses = out.poses if out.poses is not None else Poses(out.frame_id, out.t_capture_us, {})
        yield LiveState(out.frame_id, out.t_capture_us, out.tracks, poses, out.stats or None,
                        source._profiles(out.profiles) if out.profiles else None)
    source.errors = base + sum(pipe.errors.values())


class DatasetPerceptionSource(LiveSource):
    """A dataset's sensor frames (ours or the paper's BasketBall layout) through the perception loop.

    A bad frame (sensor files, or a stage refusing it) is logged, counted in ``errors`` and skipped.

    Args:
        path: the dataset directory.
        game_id: id announced in Hello (default: the directory name).
        loop: start again after the last frame (the tracker carries on, so a still frame looped keeps its ids).
        pipeline_options: ``perception.pipeline.PipelineOptions`` (None = its defaults).
    Raises:
        DataSourceError: the directory cannot be opened as a dataset, or the pipeline cannot be built.
    """

    def __init__(self, path: str | Path, game_id: str | None = None, loop: bool = False, pipeline_options=None,
                 config=None):
        self.dataset = _open_dataset(path)
        self.config = config
        self.loop = loop
        self.errors = 0
        self._profiles = ProfileChanges()
        self.pipeline_options = pipeline_options
        rig = self.dataset.rig
        self.court = get_court(rig.court)
        self._make_pipeline()
        self.info = GameInfo(game_id=game_id or Path(path).name, court=self.court, rig=rig,
                             rate_hz=float(rig.rate_hz), description=f"dataset {path} ({self.dataset.format}) "
                             "-> perception (detection, tracking, pose, stats)")

    def _make_pipeline(self) -> None:
        try:
            from perception.pipeline import Pipeline

            self.pipeline = Pipeline(self.dataset.rig, self.court, config=self.config, options=self.pipeline_options)
        except (ImportError, CourtsideError) as exc:
            raise DataSourceError("perception", f"cannot build the pipeline: {exc}") from exc

    @live_teams  # the kit-colour teams, as perceived_states
    def states(self) -> Iterator[LiveState]:
        frame_id, period_us = 0, int(1e6 / self.info.rate_hz)
        offset_us, last_us = 0, None  # a looped pass is shifted in time so capture times keep increasing
        while True:
            first_us = None
            for i in range(len(self.dataset)):
                try:
                    frame = self.dataset.frame(i)
                    if first_us is None:
                        first_us = frame.t_capture_us
                        if last_us is not None:
                            offset_us = last_us + period_us - first_us
                    frame.t_capture_us += offset_us
                    last_us = frame.t_capture_us
                    frame.frame_id = frame_id
                    out = self.pipeline.step(frame)
                except CourtsideError as exc:
                    self.errors += 1
                    log.warning("skipping frame %d: %s", i, exc)
                    continue
                t = frame_id * period_us
                poses = out.poses if out.poses is not None else Poses(frame_id, t, {})
                yield _stamped(frame_id, t, out.tracks, poses, out.stats or None,
                               self._profiles(out.profiles) if out.profiles else None)
                frame_id += 1
            if not self.loop:
                return


def _options(device: str):
    """PipelineOptions on ``device`` (None for the default cpu: the sources' own defaults)."""
    if device == "cpu":
        return None
    from perception.pipeline import PipelineOptions

    return PipelineOptions(device=device)


def make_source(spec: str, *, players: int = 10, seconds: float = 600.0, seed: int = 1, backend: str = "auto",
                game_id: str | None = None, loop: bool = True, perception: bool = False, config=None,
                device: str = "cpu") -> LiveSource:
    """A source from a command-line spec: ``sim``, a sequence directory, a recording file, or ``live:RIG.yaml``.

    Args:
        perception: run the sensor frames (simulated, or a dataset's) through the perception loop instead of
            streaming ground truth; a dataset without ground truth always goes through perception.
        config: the perception loop's ``CourtsideConfig`` (None = the defaults), e.g. from ``--config FILE``.
        device: torch device of the perception loop's networks (``PipelineOptions.device``).
    Raises:
        DataSourceError: the spec is neither ``sim`` nor an existing directory / recording.
    """
    if spec.startswith("live:"):  # live sensors: always through perception (server.live_source)
        from server.live_source import LiveRigSource

        return LiveRigSource(spec[len("live:"):], game_id=game_id, config=config)
    opts = _options(device)
    if spec == "sim" and perception:
        return PerceptionSource(players=players, seconds=seconds, seed=seed, game_id=game_id or "sim", config=config,
                                pipeline_options=opts)
    if spec == "sim":
        return SimulatedSource(players=players, seconds=seconds, seed=seed, backend=backend,
                               game_id=game_id or "sim", loop=loop)
    path = Path(spec)
    if path.is_dir() or spec.lower().endswith(".mcap") or spec.startswith("mcap:"):  # a dataset, or a ROS 2 bag
        src = None if perception else DatasetSource(path, game_id=game_id, loop=loop)
        if src is None or (len(src.dataset) and src.dataset.ground_truth(0) is None):  # no ground truth: perceive
            return DatasetPerceptionSource(path, game_id=game_id, loop=loop, config=config, pipeline_options=opts)
        return src
    if path.is_file():
        from server.replay import RecordingSource

        return RecordingSource(path, loop=loop)
    raise DataSourceError(spec, "not 'sim', a sequence directory, a recording file or live:RIG.yaml")
