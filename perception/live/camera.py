"""Camera streams: a virtual MJPEG-over-HTTP camera (for tests and emulation) and the readers.

MJPEG over HTTP is ``multipart/x-mixed-replace``: each part has its own headers and one JPEG. The virtual
camera adds ``X-Timestamp-Us``: the frame's time on the camera's own clock (µs since it started); a
reader maps it onto the rig clock with a ``ClockSync`` (offset = least receive - camera time). A part
without that header (most IP cameras) is stamped with its receive time.

Readers (``open_camera(url)``): ``http://`` / ``https://`` MJPEG (``MjpegReader``, our own multipart
parser over ``http.client``, JPEGs decoded by OpenCV); a V4L2 device ``/dev/videoN`` or its index through
``cv2.VideoCapture`` (``OpenCvReader``, camera time = ``CAP_PROP_POS_MSEC``); ``rtsp://`` H.264,
``tcp://`` MPEG-TS, an ``http(s)`` video container and files through PyAV (``av_camera.AvReader``,
camera time = the frame's PTS). A reader runs in its own thread and calls
``sink(camera_id, t_rig_us, image)``; an unreachable or broken stream is counted in ``errors``, logged at
most once a minute, and retried every ``retry_s``.

``VirtualCamera`` is an emulator: a real HTTP server and wire format, simulated images.
"""

from __future__ import annotations

import http.client
import logging
import os
import socket
import threading
import time
import urllib.parse
from collections.abc import Callable
from dataclasses import dataclass
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer

import cv2
import numpy as np

from perception.live.clock import ClockSync
from perception.live.latest import LatestSlot
from perception.live.livox_host import RateLimitedLog

__all__ = ["VirtualCamera", "MjpegReader", "OpenCvReader", "CameraHealth", "open_camera", "BOUNDARY"]

log = logging.getLogger(__name__)
BOUNDARY = "courtsideframe"


class VirtualCamera:
    """An MJPEG-over-HTTP server on ``host:port`` (0 = a free port) serving what ``publish`` is given.

    ``GET /stream.mjpg`` streams every published frame to each client; ``GET /`` answers 200.
    """

    def __init__(self, host: str = "127.0.0.1", port: int = 0):
        self._latest = LatestSlot()  # (camera time us, jpeg)
        self.t0_ns = time.time_ns()
        self.clients = 0
        cam = self

        class Handler(BaseHTTPRequestHandler):
            protocol_version = "HTTP/1.0"

            def log_message(self, fmt, *args):  # quiet
                return

            def do_GET(self):  # noqa: N802 - http.server's name
                if self.path.split("?")[0] != "/stream.mjpg":
                    self.send_response(200 if self.path == "/" else 404)
                    self.end_headers()
                    return
                self.send_response(200)
                self.send_header("Content-Type", f"multipart/x-mixed-replace; boundary={BOUNDARY}")
                self.end_headers()
                cam.clients += 1
                try:
                    cam._stream(self.wfile)
                except (BrokenPipeError, ConnectionResetError, OSError):
                    pass
                finally:
                    cam.clients -= 1

        self.server = ThreadingHTTPServer((host, port), Handler)
        self.server.daemon_threads = True
        self._thread = threading.Thread(target=self.server.serve_forever, name="virtual-camera", daemon=True)
        self._thread.start()

    @property
    def url(self) -> str:
        host, port = self.server.server_address[:2]
        return f"http://{host}:{port}/stream.mjpg"

    def camera_time_us(self, rig_ns: int) -> int:
        """The camera clock (µs since it started) at rig time ``rig_ns``."""
        return (rig_ns - self.t0_ns) // 1000

    def publish(self, jpeg: bytes, rig_ns: int | None = None) -> None:
        """Send one JPEG to every client, stamped with the camera time of ``rig_ns`` (default now)."""
        t = self.camera_time_us(time.time_ns() if rig_ns is None else rig_ns)
        self._latest.put((t, jpeg))

    def _stream(self, out) -> None:
        for t_us, jpeg in self._latest.follow():
            head = (f"--{BOUNDARY}\r\nContent-Type: image/jpeg\r\nContent-Length: {len(jpeg)}\r\n"
                    f"X-Timestamp-Us: {t_us}\r\n\r\n").encode()
            out.write(head + jpeg + b"\r\n")
            out.flush()

    def close(self) -> None:
        self._latest.close()
        self.server.shutdown()
        self.server.server_close()


class JpegImage(bytes):
    """A camera frame still JPEG-encoded (an MJPEG part): ``decode`` it when the image is needed."""

    @staticmethod
    def looks_whole(data: bytes) -> bool:
        """Starts with SOI and ends with EOI (a cut or garbled part is refused without decoding it)."""
        return len(data) > 4 and data[:2] == b"\xff\xd8" and data.rstrip(b"\0")[-2:] == b"\xff\xd9"

    def decode(self) -> np.ndarray | None:
        """(H, W, 3) uint8 BGR, or None when it does not decode."""
        return cv2.imdecode(np.frombuffer(self, np.uint8), cv2.IMREAD_COLOR)


@dataclass
class CameraHealth:
    """Health of one camera stream (what ``/metrics`` shows)."""

    camera_id: str
    url: str
    connected: bool = False
    frames: int = 0
    errors: int = 0  # failed connects, broken streams, undecodable images
    reconnects: int = 0
    clock_jumps: int = 0
    last_seen_s: float = 0.0
    offset_ns: int | None = None


class _Reader:
    """The thread, retry and health shared by the readers."""

    def __init__(self, camera_id: str, url: str, sink: Callable, retry_s: float = 1.0, timeout_s: float = 3.0):
        self.camera_id, self.url, self.sink = camera_id, url, sink
        self.retry_s, self.timeout_s = retry_s, timeout_s
        self.health = CameraHealth(camera_id, url)
        self.clock = ClockSync(window=64)
        self.rlog = RateLimitedLog(log)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name=f"camera-{camera_id}", daemon=True)
        self.cpu_s = 0.0  # thread time reading the stream (each frame as it is read; the rest when it ends)

    def start(self) -> None:
        self._thread.start()

    def stop(self) -> None:
        self._stop.set()
        self._close()
        self._thread.join(timeout=5)

    def _close(self) -> None:
        return None

    def _run(self) -> None:
        while not self._stop.is_set():
            c0, counted = time.thread_time(), self.cpu_s
            try:
                self._read_stream()
            except Exception as exc:  # noqa: BLE001 - any stream failure: count, log, retry
                if self._stop.is_set():
                    break
                self.health.errors += 1
                self.rlog.warning("stream", "camera %s (%s): %s: %s; retrying every %.1f s", self.camera_id,
                                  self.url, type(exc).__name__, exc, self.retry_s)
            finally:
                self.health.connected = False
                self._close()
                # the stream's whole CPU (connecting too), without what its frames already counted
                self.cpu_s = counted + max(time.thread_time() - c0, self.cpu_s - counted)
            self.health.reconnects += 1
            self._stop.wait(self.retry_s)

    def _read_stream(self) -> None:
        raise NotImplementedError

    def _emit(self, image: np.ndarray | JpegImage | None, device_ns: int | None, recv_ns: int) -> None:
        if image is None:
            self.health.errors += 1
            self.rlog.warning("decode", "camera %s: a frame did not decode as an image", self.camera_id)
            return
        t = recv_ns if device_ns is None else self.clock.map(device_ns, recv_ns)
        self.health.clock_jumps, self.health.offset_ns = self.clock.jumps, self.clock.offset_ns
        if t is None:
            return
        self.health.frames += 1
        self.health.last_seen_s = recv_ns * 1e-9
        self.sink(self.camera_id, t // 1000, image)


class MjpegReader(_Reader):
    """MJPEG over HTTP (``multipart/x-mixed-replace``), camera time from ``X-Timestamp-Us`` when present."""

    _conn: http.client.HTTPConnection | None = None
    _sock: socket.socket | None = None

    def _close(self) -> None:
        conn, self._conn = self._conn, None
        if conn is not None:
            try:
                if self._sock is not None:
                    self._sock.shutdown(socket.SHUT_RDWR)  # wakes a read blocked in the reader thread
            except OSError:
                pass
            try:
                conn.close()
            except OSError:
                pass

    def _read_stream(self) -> None:
        u = urllib.parse.urlsplit(self.url)
        cls = http.client.HTTPSConnection if u.scheme == "https" else http.client.HTTPConnection
        self._conn = cls(u.hostname, u.port, timeout=self.timeout_s)
        self._conn.connect()
        self._sock = self._conn.sock
        self._conn.request("GET", (u.path or "/") + (f"?{u.query}" if u.query else ""))
        resp = self._conn.getresponse()
        ctype = resp.getheader("Content-Type", "")
        if resp.status != 200 or "multipart" not in ctype:
            raise OSError(f"HTTP {resp.status}, Content-Type {ctype!r}: not an MJPEG stream")
        self.health.connected = True
        log.info("camera %s connected (%s)", self.camera_id, self.url)
        while not self._stop.is_set():
            c0 = time.thread_time()  # CPU only: the waits for data do not count
            headers = self._part_headers(resp)
            length = int(headers.get("content-length", "-1"))
            if length < 0:
                raise OSError("a part without Content-Length")
            body = resp.read(length)
            recv = time.time_ns()
            if len(body) < length:
                raise OSError("the stream ended inside a frame")
            # kept as JPEG: decoded only when a window becomes a frame (``LiveRig.to_frame``)
            jpeg = JpegImage(body) if JpegImage.looks_whole(body) else None
            stamp = headers.get("x-timestamp-us")
            self._emit(jpeg, int(stamp) * 1000 if stamp and stamp.isdigit() else None, recv)
            self.cpu_s += time.thread_time() - c0

    @staticmethod
    def _part_headers(resp) -> dict[str, str]:
        headers: dict[str, str] = {}
        started = False
        for _ in range(64):
            line = resp.readline(4096)
            if not line:
                raise OSError("the stream ended")
            text = line.decode("latin-1").strip()
            if not text:
                if started and headers:
                    return headers
                continue
            if text.startswith("--"):
                started = True
                continue
            key, _, value = text.partition(":")
            headers[key.strip().lower()] = value.strip()
            started = True
        raise OSError("no frame in 64 header lines")


class OpenCvReader(_Reader):
    """A USB / V4L2 camera (``/dev/videoN`` or a device index) through ``cv2.VideoCapture``; camera time = the
    stream position where the backend gives one, else the receive time."""

    _cap = None

    def _close(self) -> None:
        cap, self._cap = self._cap, None
        if cap is not None:
            cap.release()

    def _read_stream(self) -> None:
        src: str | int = int(self.url) if self.url.isdigit() else self.url
        if isinstance(src, str) and src.startswith("/dev/") and not os.path.exists(src):
            raise OSError(f"no such video device {src} (is the camera plugged in?)")
        self._cap = cv2.VideoCapture(src, cv2.CAP_V4L2) if isinstance(src, str) and src.startswith("/dev/") \
            else cv2.VideoCapture(src)
        if not self._cap.isOpened():
            raise OSError("cv2.VideoCapture cannot open it (not a camera, or in use)")
        self.health.connected = True
        while not self._stop.is_set():
            ok, image = self._cap.read()
            recv = time.time_ns()
            if not ok:
                raise OSError("the stream ended or broke")
            pos_ms = self._cap.get(cv2.CAP_PROP_POS_MSEC)
            self._emit(image, int(pos_ms * 1e6) if pos_ms > 0 else None, recv)


def open_camera(camera_id: str, url: str, sink: Callable, retry_s: float = 1.0) -> _Reader:
    """The reader for ``url`` (not started): ``http(s)://`` MJPEG (``MjpegReader``) unless its path ends in a
    video suffix; ``/dev/videoN`` or a device index through OpenCV (``OpenCvReader``); anything else
    (``rtsp://``, ``tcp://`` MPEG-TS, ``http(s)://….ts``, a file) through PyAV (``av_camera.AvReader``)."""
    from perception.live.av_camera import VIDEO_SUFFIXES, AvReader

    u = urllib.parse.urlsplit(url)
    if u.scheme in ("http", "https") and not u.path.lower().endswith(VIDEO_SUFFIXES):
        cls: type[_Reader] = MjpegReader
    elif url.isdigit() or url.startswith("/dev/"):
        cls = OpenCvReader
    else:
        cls = AvReader
    return cls(camera_id, url, sink, retry_s=retry_s)


def free_port(host: str = "127.0.0.1") -> int:
    """A TCP port nobody listens on now (for tests)."""
    with socket.socket() as s:
        s.bind((host, 0))
        return s.getsockname()[1]
