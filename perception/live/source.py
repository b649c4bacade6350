"""The live rig: Livox units and camera streams -> assembled ``SensorFrame``s on one rig clock.

``LiveRig(rig, live)`` starts a ``LivoxHost`` for every unit of the live section and a reader for every
camera stream, all feeding one ``FrameAssembler``. ``frames()`` yields a ``SensorFrame`` per 100 ms
window, released by the wall clock ``latency`` after the window ends: a node or camera that sent
nothing in time is left out of that frame (counted), so the loop never waits on a sensor. Capture time
is the window's start on the rig clock (Unix µs).

``health()`` gives every counter as ``(metric name, labels, value)`` for ``/metrics``.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Iterator

from perception.live.assembler import AssembledWindow, FrameAssembler
from perception.live.av_camera import AvImage
from perception.live.camera import JpegImage, open_camera
from perception.live.livox_host import LivoxHost
from perception.live.rigconfig import LiveConfig
from perception.types import Rig, SensorFrame

__all__ = ["LiveRig"]

log = logging.getLogger(__name__)


class LiveRig:
    """Live sensors of one rig (state: the host, the readers, the assembler, the frame counter)."""

    def __init__(self, rig: Rig, live: LiveConfig):
        self.rig, self.live = rig, live
        self.period_us = int(round(1e6 / rig.rate_hz))
        units = {u.serial: u.unit_map() for u in live.units}
        self.assembler = FrameAssembler(units, [n.node_id for n in rig.nodes],
                                        [c.camera_id for c in live.cameras], self.period_us,
                                        int(live.latency_ms * 1000))
        self.host = LivoxHost(list(units), self.assembler.add_block, bind_ip=live.bind,
                              discovery_port=live.discovery_port, timeout_s=live.timeout_s)
        # decode once per tick: a third of the window latency (50..100 ms), so a packet waits in its socket
        # at most a third of the time its window waits, and a long latency pays the per-batch costs less often
        self.host.tick_s = min(0.1, max(0.05, live.latency_ms / 3000.0))
        self.cameras = [open_camera(c.camera_id, c.url, self.assembler.add_image) for c in live.cameras]
        self.frame_id = 0
        self.decode_cpu_s = 0.0  # thread time decoding camera JPEGs in ``to_frame``
        self.skipped_behind = 0  # windows passed over because the consumer was behind (latest_only)
        self._started = False

    def start(self) -> None:
        if not self._started:
            self._started = True
            self.assembler.start(time.time_ns() // 1000)
            self.host.start()
            for c in self.cameras:
                c.start()

    def stop(self) -> None:
        for c in self.cameras:
            c.stop()
        self.host.stop()

    def windows(self, until_s: float | None = None, latest_only: bool = False) -> Iterator[AssembledWindow]:
        """Assembled windows as the clock releases them (endless unless ``until_s``, a ``time.time()``).

        ``latest_only``: when the consumer fell behind and several windows are ready, yield only the newest
        (the others are counted in ``skipped_behind``), so a slow consumer never lags more and more.
        """
        self.start()
        while until_s is None or time.time() < until_s:
            now_us = time.time_ns() // 1000
            # the next release: the end of the current window plus the latency
            nxt = ((now_us - self.assembler.latency_us) // self.period_us + 1) * self.period_us \
                + self.assembler.latency_us + 1
            time.sleep(max(0.0, (nxt - time.time_ns() // 1000) * 1e-6))
            ready = self.assembler.pop_ready(time.time_ns() // 1000)
            if latest_only and len(ready) > 1:
                self.skipped_behind += len(ready) - 1
                ready = ready[-1:]
            yield from ready

    def frames(self, until_s: float | None = None, latest_only: bool = False) -> Iterator[SensorFrame]:
        """``SensorFrame``s of the assembled windows (clouds in each node's frame); see ``windows``."""
        for w in self.windows(until_s, latest_only):
            yield self.to_frame(w)

    def to_frame(self, w: AssembledWindow) -> SensorFrame:
        """The window as a frame: its camera JPEGs (and video frames, to BGR) decoded here (CPU in ``decode_cpu_s``); one that does not
        decode is left out of the frame and counted in its camera's errors."""
        c0 = time.thread_time()
        images = {}
        for cid, img in w.images.items():
            if isinstance(img, (JpegImage, AvImage)):  # kept encoded / in the stream's pixel format
                img = img.decode()
                if img is None:
                    self._bad_image(cid)
                    continue
            images[cid] = img
        self.decode_cpu_s += time.thread_time() - c0
        frame = SensorFrame(frame_id=self.frame_id, t_capture_us=w.t_start_us, clouds=w.clouds, images=images,
                            rig=self.rig)
        self.frame_id += 1
        return frame

    def _bad_image(self, camera_id: str) -> None:
        for c in self.cameras:
            if c.camera_id == camera_id:
                c.health.errors += 1
                c.rlog.warning("decode", "camera %s: a frame did not decode as an image", camera_id)

    def cpu_s(self) -> float:
        """CPU seconds the live input path has used: the host's loop (receive, decode, clock), the assembler,
        the camera readers (receive; JPEG decoding is in ``decode_cpu_s``, done for the windows made frames)."""
        return self.host.busy_s + self.assembler.cpu_s + sum(c.cpu_s for c in self.cameras)

    def health(self) -> list[tuple[str, dict[str, str], float]]:
        """Every live counter and gauge as (metric, labels, value)."""
        now = time.time()
        out: list[tuple[str, dict[str, str], float]] = []
        for u in self.host.units.values():
            h = u.health
            lab = {"sensor": h.serial, "kind": "lidar"}
            out += [("live_sensor_connected", lab, float(h.connected)),
                    ("live_sensor_packets_total", lab, h.packets),
                    ("live_sensor_packets_per_s", lab, h.packets_per_s(now)),
                    ("live_sensor_lost_packets_total", lab, h.lost_packets),
                    ("live_sensor_duplicates_total", lab, h.duplicates),
                    ("live_sensor_bad_packets_total", lab, h.bad_packets),
                    ("live_sensor_imu_packets_total", lab, h.imu_packets),
                    ("live_sensor_disconnects_total", lab, h.disconnects),
                    ("live_sensor_clock_jumps_total", lab, h.clock_jumps),
                    ("live_sensor_clock_offset_ms", lab, (h.offset_ns or 0) / 1e6),
                    ("live_sensor_last_seen_age_s", lab, now - h.last_seen_s if h.last_seen_s else -1.0)]
        for c in self.cameras:
            h = c.health
            lab = {"sensor": h.camera_id, "kind": "camera"}
            out += [("live_sensor_connected", lab, float(h.connected)),
                    ("live_sensor_frames_total", lab, h.frames),
                    ("live_sensor_errors_total", lab, h.errors),
                    ("live_sensor_clock_jumps_total", lab, h.clock_jumps),
                    ("live_sensor_clock_offset_ms", lab, (h.offset_ns or 0) / 1e6),
                    ("live_sensor_last_seen_age_s", lab, now - h.last_seen_s if h.last_seen_s else -1.0)]
        a = self.assembler
        out.append(("live_windows_total", {}, a.windows))
        out.append(("live_windows_skipped_behind_total", {}, self.skipped_behind))
        out += [("live_window_missing_total", {"sensor": n}, v) for n, v in a.missing_node.items()]
        out += [("live_window_missing_total", {"sensor": c}, v) for c, v in a.missing_camera.items()]
        out += [("live_late_packets_total", {}, a.late_packets), ("live_late_images_total", {}, a.late_images),
                ("live_unknown_serial_broadcasts_total", {}, sum(self.host.unknown_serials.values())),
                ("live_bad_control_frames_total", {}, self.host.bad_control),
                ("live_input_cpu_seconds_total", {}, self.cpu_s()),
                ("live_image_decode_cpu_seconds_total", {}, self.decode_cpu_s)]
        return out
