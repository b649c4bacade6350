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
import queue
import threading
import time
from collections.abc import Callable

from perception.errors import CourtsideError
from server import codec
from server.events import EventDetector
from server.hub import Hub, Published
from server.livestats import BasicStats, make_stats_engine
from server.source import LiveSource

__all__ = ["SourceRunner"]

log = logging.getLogger(__name__)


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
        publish: where items go (default ``hub.publish`` on ``loop``); the NATS publisher passes its own.
    """

    def __init__(self, source: LiveSource, hub: Hub, loop: asyncio.AbstractEventLoop, *, speed: float = 1.0,
                 recorder=None, stats_period_s: float = 1.0, heatmap_period_s: float = 10.0, on_end: Callable[[], None] | None = None,
                 publish: Callable[[Published], None] | None = None):
        self.source, self.hub, self.loop = source, hub, loop
        self.speed = speed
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
        self.stats_engine = make_stats_engine(source.info.court, source.info.rate_hz)

    def start(self) -> None:
        self._thread = threading.Thread(target=self._run, name="courtside-source", daemon=True)
        self._thread.start()

    def stop(self, timeout: float = 5.0) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout)
        self.source.close()

    def command(self, name: str, **kwargs) -> None:
        """Queue a control command (``seek``/``pause``/``resume``/``speed``) for the worker."""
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

    def _loop(self) -> None:
        events = EventDetector()
        stats_engine = self.stats_engine
        replay = self.source.info.is_replay
        states = self.source.states()
        t0_src = t0_wall = None
        last_stats_us = last_heat_us = None
        paused = jump = False
        while not self._stop.is_set():
            while not self._commands.empty():
                name, kw = self._commands.get_nowait()
                if name == "seek" and hasattr(self.source, "seek"):
                    states = self.source.seek(kw["time_us"])
                    t0_src = None
                    events = EventDetector()
                    jump = True
                elif name == "pause":
                    paused = True
                elif name == "resume":
                    paused, t0_src = False, None
                elif name == "speed":
                    self.speed, t0_src = kw["speed"], None
            if paused:
                time.sleep(0.02)
                continue
            t_read = time.perf_counter()
            try:
                st = next(states)
            except StopIteration:
                return
            self.metrics.observe("source", time.perf_counter() - t_read)
            self.metrics.set_counter("bad_inputs_total", self.source.errors)
            if self.source.realtime:
                if t0_src is None:
                    t0_src, t0_wall = st.t_capture_us, time.time()
                due = t0_wall + (st.t_capture_us - t0_src) * 1e-6 / max(self.speed, 1e-6)
                while not self._stop.is_set():
                    wait = due - time.time()
                    if wait <= 0:
                        break
                    time.sleep(min(wait, 0.05))
                if not replay:  # a live capture: its own clock rebased onto the wall clock at the first frame,
                    # so a loop slower than real time delays frames but does not stretch the game's time
                    t = int(round(t0_wall * 1e6)) + (st.t_capture_us - t0_src)
                    st.t_capture_us = st.tracks.t_capture_us = st.poses.t_capture_us = t
            t_enc = time.perf_counter()
            frame = codec.encode_frame(st.tracks, st.poses)
            frame_bytes = frame.SerializeToString()
            evs = events.step(st.tracks)
            stats_msg = None
            stats = st.stats
            if stats is None:
                try:
                    stats = stats_engine.step(st.tracks)
                except Exception as exc:  # noqa: BLE001 - a failing analytics engine must not stop the stream
                    log.warning("stats engine failed (%s: %s); using BasicStats", type(exc).__name__, exc)
                    stats_engine = BasicStats()
                    stats = stats_engine.step(st.tracks)
            if last_stats_us is None or st.t_capture_us - last_stats_us >= self.stats_period_us \
                    or st.t_capture_us < last_stats_us:
                heat = last_heat_us is None or st.t_capture_us - last_heat_us >= self.heatmap_period_us \
                    or st.t_capture_us < last_heat_us
                stats_msg = codec.encode_stats(stats, st.frame_id, heatmaps=heat)
                last_stats_us = st.t_capture_us
                if heat:
                    last_heat_us = st.t_capture_us
            self.metrics.observe("encode", time.perf_counter() - t_enc)
            item = Published(st.frame_id, st.t_capture_us, frame, frame_bytes, stats_msg, evs, codec.now_us(), jump,
                             list(st.roster or ()))
            jump = False
            if self.recorder is not None:
                with self.metrics.stage("record"):
                    self.recorder.write_published(item)
            if self._publish is not None:
                self._publish(item)
            else:
                self.loop.call_soon_threadsafe(self.hub.publish, item)
            self.frames += 1
