"""Video camera streams through PyAV (FFmpeg): RTSP, H.264 / MPEG-TS over TCP or HTTP, video files.

``AvReader`` opens the URL with ``av.open`` (RTSP over TCP-interleaved RTP; ``tcp://HOST:PORT`` MPEG-TS;
``http(s)://…`` a video container such as ``.ts``; a file), decodes every frame (H.264 frames depend on
each other) and hands it on as an ``AvImage``: still YUV, converted to BGR only when a window becomes a
frame. The frame's camera time is its presentation timestamp (PTS, in the stream's time base); a
``ClockSync`` maps it onto the rig clock (offset = least receive - PTS, so an arbitrary PTS origin, as
RTSP's, costs nothing; a PTS that jumps, as on a wrap or a camera restart, is detected as a clock jump).
A file is paced by its PTS, one frame at its time, as a camera would send it. FFmpeg reads the first
frames of a network stream while probing it and hands them over in one burst: those of the first
``warmup_s`` after the stream opened only feed the clock (their receive time says nothing of their
capture), so a (re)connected camera's frames start half a second later, every one on the right time.

Failures (refused connection, timeout, a stream that ends or does not decode) raise from
``_read_stream`` and are counted, logged once a minute and retried by ``camera._Reader``.
"""

from __future__ import annotations

import logging
import threading
import time
import urllib.parse

import numpy as np

from perception.live.camera import _Reader

log = logging.getLogger(__name__)

__all__ = ["AvReader", "AvImage", "av_options", "VIDEO_SUFFIXES"]

# http(s) URLs whose path ends so are video containers read by PyAV; other http(s) URLs are MJPEG
VIDEO_SUFFIXES = (".ts", ".m2ts", ".mts", ".h264", ".264", ".mp4", ".mkv", ".flv", ".m3u8")


class AvImage:
    """A decoded video frame kept in its own pixel format: ``decode()`` gives the (H, W, 3) BGR array."""

    __slots__ = ("frame",)

    def __init__(self, frame):
        self.frame = frame

    def decode(self) -> np.ndarray | None:
        try:
            return self.frame.to_ndarray(format="bgr24")
        except (ValueError, MemoryError):
            return None


def av_options(url: str) -> dict[str, str]:
    """FFmpeg options for ``url``: low latency on network streams, RTSP over TCP."""
    scheme = urllib.parse.urlsplit(url).scheme
    if scheme in ("", "file"):
        return {}
    opts = {"probesize": "65536", "analyzeduration": "200000"}  # start within a few frames
    if scheme in ("rtsp", "rtsps"):
        opts["rtsp_transport"] = "tcp"
    return opts


class AvReader(_Reader):
    """A video stream decoded by PyAV; camera time = the frame's PTS."""

    _container = None
    warmup_s = 0.5  # frames of a network stream's first half second only feed the clock (see the module doc)

    def _close(self) -> None:
        # FFmpeg's context belongs to the reader thread: closed there (a blocked read ends by its timeout)
        if threading.current_thread() is not self._thread:
            return
        container, self._container = self._container, None
        if container is not None:
            container.close()

    def _decode(self, packet) -> list:
        """The packet's frames; a packet that does not decode (a lost or damaged one) is counted and skipped."""
        import av

        if packet.size <= 6 and bytes(packet).lstrip(b"\x00")[1:2] == b"\x09":
            return []  # an access unit delimiter on its own (a frame's end): no picture to decode
        try:
            return packet.decode()
        except av.FFmpegError as exc:
            self.health.errors += 1
            self.rlog.warning("decode", "camera %s: a packet did not decode (%s)", self.camera_id, exc)
            return []

    def _read_stream(self) -> None:
        import av

        scheme = urllib.parse.urlsplit(self.url).scheme
        paced = scheme in ("", "file")
        try:
            self._container = av.open(self.url, options=av_options(self.url),
                                      timeout=(self.timeout_s, self.timeout_s))
        except av.FFmpegError as exc:  # refused, unreachable, not a video: one line, no traceback
            raise OSError(f"cannot open: {exc}") from None
        if not self._container.streams.video:
            raise OSError("no video stream")
        stream = self._container.streams.video[0]
        stream.thread_type = "SLICE"  # frame threading would hold frames back
        tb = stream.time_base
        self.health.connected = True
        self.clock.reset()  # a new session's PTS have their own origin (RTSP starts them anew)
        log.info("camera %s connected (%s, %s)", self.camera_id, self.url, stream.codec_context.name)
        start = None  # (wall ns, pts ns) of the first frame of a paced file
        warm_until = 0 if paced else time.time_ns() + int(self.warmup_s * 1e9)
        c0 = time.thread_time()
        try:
            for packet in self._container.demux(stream):
                if self._stop.is_set():
                    return
                for frame in self._decode(packet):
                    ts = frame.pts if frame.pts is not None else frame.dts  # (FFmpeg may leave one unset)
                    pts_ns = None if ts is None else ts * tb.numerator * 1_000_000_000 // tb.denominator
                    if paced and pts_ns is not None:  # waiting is no CPU: thread time leaves it out
                        start = start or (time.time_ns(), pts_ns)
                        self._stop.wait(max(0.0, (start[0] + pts_ns - start[1] - time.time_ns()) * 1e-9))
                    recv = time.time_ns()
                    if recv < warm_until:  # the probe's frames come in a burst: they only teach the clock
                        if pts_ns is not None:
                            self.clock.map(pts_ns, recv)
                        continue
                    self._emit(AvImage(frame), pts_ns, recv)
                self.cpu_s += time.thread_time() - c0
                c0 = time.thread_time()
        except av.FFmpegError as exc:
            raise OSError(f"stream broke: {exc}") from None
        raise OSError("the stream ended")
