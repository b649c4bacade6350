"""The source worker: runs a LiveSource in a thread at the sensor rate and hands frames to the hub.

Everything slow happens here, off the asyncio loop: reading / simulating, converting to protobuf,
serialising, event detection, stats, recording. The loop only receives ready ``Published`` items via
``loop.call_soon_threadsafe(hub.publish, item)``.

Pacing: a realtime source is released at its own rate (divided by ``speed``); a live source's capture
times are rebased to the wall clock at release, so ``now - capture_time`` on a client is the
sensor-to-client latency. A replay keeps its recorded capture times.
"""

from __future__ import annotations

import asyncio
import logging
import math
import queue
import threading
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass

from perception.analytics.periods import PeriodSplits
from perception.errors import CourtsideError
from server import codec
from server.events import EventDetector
from server.hub import Hub, Published
from server.livestats import BasicStats, engine_for
from server.source import LiveSource

__all__ = ["SourceRunner", "MIN_SPEED", "MAX_SPEED", "check_speed"]

log = logging.getLogger(__name__)
MIN_SPEED, MAX_SPEED = 1 / 16, 16.0  # replay speeds accepted from the command line and from Seek


def check_speed(speed: float, name: str = "speed") -> float:
    """``speed`` as a float when finite and within [MIN_SPEED, MAX_SPEED]. Raises: ValueError naming ``name``."""
    try:
        v = float(speed)
    except (TypeError, ValueError):
        raise ValueError(f"{name}: {speed!r} is not a number") from None
    if not math.isfinite(v) or not MIN_SPEED <= v <= MAX_SPEED:
        raise ValueError(f"{name}: {speed!r} is outside [1/16, 16]")
    return v


@dataclass
class _Playback:
    """The worker's playback state: where the source is and how it is paced."""

    states: Iterator
    events: EventDetector
    held: object | None = None  # a state read but not yet released (a command arrived while it waited)
    t0_src: int | None = None  # source time and wall time of the pacing origin
    t0_wall: float = 0.0
    last_t: int | None = None  # source time of the last released frame
    last_wall: float = 0.0  # and the wall time it was released
    paused: bool = False
    at_end: bool = False  # a replay that reached its last frame (paused until a Seek)
    jump: bool = False  # the next frame is the first after a Seek
    show_one: bool = False  # a Seek while paused: release the target frame, then stay paused
    seeks: int = 0
    reset_stats: bool = False  # time went backwards: fresh stats engine and event detector


class SourceRunner:
    """Drive ``source`` in a daemon thread and publish into ``hub`` on ``loop``.

    Args:
        source: the LiveSource.
        hub: the Hub (its ``publish`` runs on ``loop``).
        loop: the asyncio loop of the server.
        speed: playback speed (1 = sensor rate; replays accept others).
        recorder: optional ``server.recorder.Recorder``; every published envelope is appended.
        stats_period_s: capture-time period of Stats messages.
        heatmap_period_s: period of the Stats messages that carry the heatmap grids (the others leave them
            out: with them a 10-player Stats message is ~17 kB instead of ~1 kB).
        on_end: called (in the worker thread) when a finite source ends.
        exit_at_end: a replay ends at its last frame (default: it holds the last frame, paused, and waits
            for a Seek, so that no viewer's Seek can end the server).
        publish: where items go (default ``hub.publish`` on ``loop``); the NATS publisher passes its own.
        clock: the game clock (``perception.analytics.clock.GameClock``) when the source brings none; None: no
            clock on the stream.
    """

    def __init__(self, source: LiveSource, hub: Hub, loop: asyncio.AbstractEventLoop, *, speed: float = 1.0,
                 recorder=None, stats_period_s: float = 1.0, heatmap_period_s: float = 10.0, on_end: Callable[[], None] | None = None,
                 publish: Callable[[Published], None] | None = None, exit_at_end: bool = False, clock=None):
        self.source, self.hub, self.loop = source, hub, loop
        self.speed = check_speed(speed)
        self.exit_at_end = exit_at_end
        self.recorder = recorder
        self.stats_period_us = int(stats_period_s * 1e6)
        self.heatmap_period_us = int(heatmap_period_s * 1e6)
        self.on_end = on_end
        self._publish = publish
        self.metrics = hub.metrics
        self._stop = threading.Event()
        self._commands: queue.Queue = queue.Queue()
        self._thread: threading.Thread | None = None
        self.frames = 0
        self.error: BaseException | None = None
        # made here, not in the worker: its imports (scipy) would hold the import lock in the thread
        self.stats_engine = engine_for(source.info)
        self._engine = self.stats_engine
        self.clock = clock

    def start(self) -> None:
        self._thread = threading.Thread(target=self._run, name="courtside-source", daemon=True)
        self._thread.start()

    def stop(self, timeout: float = 5.0) -> None:
        self._stop.set()
        self._commands.put(("stop", {}))  # wakes a worker waiting on its queue
        if self._thread is not None:
            self._thread.join(timeout)
        self.source.close()

    def command(self, name: str, **kwargs) -> None:
        """Queue a control command (``seek``/``pause``/``resume``/``speed``) for the worker.

        Raises:
            ValueError: ``speed`` outside [MIN_SPEED, MAX_SPEED] or not finite.
        """
        if name == "speed":
            kwargs["speed"] = check_speed(kwargs["speed"])
        self._commands.put((name, kwargs))

    @property
    def alive(self) -> bool:
        return self._thread is not None and self._thread.is_alive()

    # -- worker thread -------------------------------------------------------------------------
    def _run(self) -> None:
        try:
            self._loop()
        except CourtsideError as exc:
            self.error = exc
            log.error("source stopped: %s", exc)
        except Exception as exc:  # noqa: BLE001 - log whatever ends the worker
            self.error = exc
            log.exception("source crashed")
        finally:
            if self.on_end is not None and not self._stop.is_set():
                self.on_end()

    def _apply(self, p: _Playback, name: str, kw: dict) -> None:
        """Execute one control command on the playback state (worker thread)."""
        if name == "seek" and hasattr(self.source, "seek"):
            p.states, p.held, p.at_end, p.jump = self.source.seek(kw["time_us"]), None, False, True
            p.show_one = p.paused
            p.seeks += 1
            p.t0_src = None
            p.events = EventDetector()
        elif name == "pause":
            p.paused = True
        elif name == "resume":
            p.paused, p.t0_src = False, None
        elif name == "speed":
            self.speed = kw["speed"]
            if p.last_t is not None:  # rebase on the last released frame: the next one keeps its spacing
                p.t0_src, p.t0_wall = p.last_t, time.time()
            else:
                p.t0_src = None

    def _wait_command(self, p: _Playback, timeout: float | None) -> bool:
        """Block on the command queue up to ``timeout`` s (None: until a command); True when one was applied."""
        try:
            name, kw = self._commands.get(timeout=timeout)
        except queue.Empty:
            return False
        self._apply(p, name, kw)
        return True

    def _next_state(self, p: _Playback):
        """The next state to release at its due time, or None (stopped, paused, seeked, or the end)."""
        while not self._commands.empty():
            self._wait_command(p, 0)
        if self._stop.is_set():
            return None
        if (p.paused or p.at_end) and not p.show_one:
            self._wait_command(p, None)
            return None
        st = p.held
        p.held = None
        if st is None:
            st = self._read(p)
            if st is None:
                return None
        self._rebase(p, st)
        if p.show_one:  # the frame a paused viewer seeked to: shown at once, then paused again
            p.show_one = False
            if p.paused:
                return st
        if not self.source.realtime:
            return st
        if p.t0_src is None:
            p.t0_src, p.t0_wall = st.t_capture_us, time.time()
        return self._pace(p, st)

    def _read(self, p: _Playback):
        """The source's next state; None at the end of a replay that holds its last frame.

        Raises: StopIteration at the end of any other source.
        """
        t_read = time.perf_counter()
        try:
            st = next(p.states)
        except StopIteration:
            if not self.source.info.is_replay or self.exit_at_end:
                raise
            p.at_end = True  # a replay holds its last frame and waits for a Seek
            log.info("end of the replay: paused at the last frame (Seek to go on)")
            return None
        self.metrics.observe("source", time.perf_counter() - t_read)
        self.metrics.set_counter("bad_inputs_total", self.source.errors)
        return st

    def _rebase(self, p: _Playback, st) -> None:
        """Time went backwards (a loop or a Seek back): restart the pacing origin and the stats."""
        if p.last_t is not None and st.t_capture_us < p.last_t:
            p.t0_src = None
            p.reset_stats = True
            if not p.jump:  # a loop: the new pass starts one frame period after the last frame of the old
                p.t0_src = st.t_capture_us
                p.t0_wall = p.last_wall + 1.0 / (max(self.source.info.rate_hz, 1e-3) * self.speed)

    def _pace(self, p: _Playback, st):
        """Wait until ``st`` is due, applying commands meanwhile; ``st``, or None when a command intervened."""
        seeks = p.seeks
        while True:
            due = p.t0_wall + (st.t_capture_us - p.t0_src) * 1e-6 / self.speed
            wait = due - time.time()
            if wait <= 0:
                return st
            if self._wait_command(p, wait):
                if self._stop.is_set():
                    return None
                if p.seeks != seeks:
                    return None
                p.held = st
                if p.paused:
                    return None
                p.held = None
                if p.t0_src is None:
                    p.t0_src, p.t0_wall = st.t_capture_us, time.time()

    def _loop(self) -> None:
        p = _Playback(self.source.states(), EventDetector())
        self._engine = self.stats_engine
        replay = self.source.info.is_replay
        ticker = _StatsTicker(self.stats_period_us, self.heatmap_period_us)
        while not self._stop.is_set():
            try:
                st = self._next_state(p)
            except StopIteration:
                return
            if st is None:
                continue
            if p.reset_stats:
                p.reset_stats, ticker = False, _StatsTicker(self.stats_period_us, self.heatmap_period_us)
                self._engine = engine_for(self.source.info)
                p.events = EventDetector()
                if self.clock is not None:
                    self.clock.restart()
            p.last_t, p.last_wall = st.t_capture_us, time.time()  # the source's clock (pacing, loop detection)
            if self.source.realtime and not replay:
                # a live capture: its own clock rebased onto the wall clock at the first frame,
                # so a loop slower than real time delays frames but does not stretch the game's time
                t = int(round(p.t0_wall * 1e6)) + (st.t_capture_us - p.t0_src)
                st.t_capture_us = st.tracks.t_capture_us = st.poses.t_capture_us = t
            t_enc = time.perf_counter()
            frame = codec.encode_frame(st.tracks, st.poses)
            frame_bytes = frame.SerializeToString()
            evs = p.events.step(st.tracks)
            clock = st.clock if st.clock is not None else (self.clock.update(st.t_capture_us) if self.clock else None)
            stats_msg, periods = ticker.step(st, self._stats_of(st), clock)
            self.metrics.observe("encode", time.perf_counter() - t_enc)
            item = Published(st.frame_id, st.t_capture_us, frame, frame_bytes, stats_msg, evs, codec.now_us(), p.jump,
                             list(st.roster or ()), periods)
            p.jump = False
            self._hand_off(item)

    def _stats_of(self, st) -> dict:
        """The frame's stats: the source's own, else the runner's engine (BasicStats if the engine fails)."""
        if st.stats is not None:
            return st.stats
        try:
            return self._engine.step(st.tracks)
        except Exception as exc:  # noqa: BLE001 - a failing analytics engine must not stop the stream
            log.warning("stats engine failed (%s: %s); using BasicStats", type(exc).__name__, exc)
            self._engine = BasicStats()
            return self._engine.step(st.tracks)

    def _hand_off(self, item: Published) -> None:
        if self.recorder is not None:
            with self.metrics.stage("record"):
                self.recorder.write_published(item)
        if self._publish is not None:
            self._publish(item)
        else:
            self.loop.call_soon_threadsafe(self.hub.publish, item)
        self.frames += 1


class _StatsTicker:
    """When a frame carries a Stats message (every ``period_us`` of capture time, at once when the game clock
    starts, stops, changes period or ends, and when time goes back), and the per-period splits it brings."""

    def __init__(self, period_us: int, heatmap_period_us: int):
        self.period_us, self.heatmap_period_us = period_us, heatmap_period_us
        self.last_us: int | None = None
        self.last_heat_us: int | None = None
        self.clock_key: tuple | None = None
        self.splits = PeriodSplits()

    def step(self, st, stats: dict, clock) -> tuple:
        """(the Stats message or None, the splits or None) of one frame."""
        t = st.t_capture_us
        self.splits.step(stats, clock)
        key = None if clock is None else (clock.period, clock.running, clock.in_play, clock.ended)
        due = self.last_us is None or t - self.last_us >= self.period_us or t < self.last_us or key != self.clock_key
        self.clock_key = key
        if not due:
            return None, None
        last_heat = self.last_heat_us
        heat = last_heat is None or t - last_heat >= self.heatmap_period_us or t < last_heat
        msg = codec.encode_stats(stats, st.frame_id, heatmaps=heat, clock=clock)
        self.last_us = t
        if heat:
            self.last_heat_us = t
        return msg, self.splits.splits() if clock is not None else None
