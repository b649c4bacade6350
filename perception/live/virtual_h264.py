"""A virtual H.264 camera (an emulator): the published images encoded live and served on loopback.

Two wire formats, each a real protocol a reader (FFmpeg, VLC, our ``AvReader``) speaks:

- ``rtsp``: a minimal RTSP 1.0 server (RFC 2326: OPTIONS, DESCRIBE, SETUP, PLAY, GET_PARAMETER,
  TEARDOWN) sending RTP over the RTSP connection (TCP-interleaved, channel 0), H.264 packetised per
  RFC 6184 (single NAL unit packets and FU-A fragments, the marker bit on an access unit's last packet).
  A client asking for RTP over UDP gets 461 Unsupported Transport.
- ``tcp``: MPEG-TS over a raw TCP connection (``tcp://HOST:PORT``, FFmpeg's muxer);
- ``http``: the same MPEG-TS as the body of an HTTP/1.0 response (``http://HOST:PORT/stream.ts``).

Each client gets its own encoder (libx264, zero latency, so its stream starts with an IDR frame). A frame's
timestamp is the camera clock at its capture (90 kHz, since the camera started), so a reader maps it onto
the rig clock as a camera's PTS. The images are simulated or recorded; the protocols and sockets are real.
"""

from __future__ import annotations

import logging
import socket
import struct
import threading
import time
from fractions import Fraction

import cv2
import numpy as np

from perception.live.latest import LatestSlot

__all__ = ["VirtualH264Camera", "nal_units", "rtp_packets"]

log = logging.getLogger(__name__)
_TB = Fraction(1, 90_000)
_MTU = 1400


def nal_units(annexb: bytes) -> list[bytes]:
    """The NAL units of an Annex B byte stream (start codes 00 00 01 / 00 00 00 01 removed)."""
    out, i, n = [], 0, len(annexb)
    starts = []
    while True:
        j = annexb.find(b"\x00\x00\x01", i)
        if j < 0:
            break
        starts.append(j + 3)
        i = j + 3
    for k, s in enumerate(starts):
        e = starts[k + 1] - 3 if k + 1 < len(starts) else n
        nal = annexb[s:e]
        if k + 1 < len(starts) and nal.endswith(b"\x00"):
            nal = nal[:-1]  # the leading zero of the next four-byte start code
        if nal:
            out.append(nal)
    return out


def rtp_packets(nals: list[bytes], seq: int, ts: int, ssrc: int, mtu: int = _MTU) -> list[bytes]:
    """RTP packets (RFC 3550 header, payload type 96) of one access unit, H.264 per RFC 6184."""
    payloads: list[bytes] = []
    for nal in nals:
        if len(nal) <= mtu:
            payloads.append(nal)
            continue
        ind, typ, body = (nal[0] & 0xE0) | 28, nal[0] & 0x1F, nal[1:]  # FU-A
        for k in range(0, len(body), mtu):
            flags = (0x80 if k == 0 else 0) | (0x40 if k + mtu >= len(body) else 0)
            payloads.append(bytes((ind, flags | typ)) + body[k:k + mtu])
    out = []
    for k, p in enumerate(payloads):
        marker = 0x80 if k == len(payloads) - 1 else 0
        out.append(struct.pack("!BBHII", 0x80, marker | 96, (seq + k) & 0xFFFF, ts & 0xFFFFFFFF, ssrc) + p)
    return out


_AUD = b"\x00\x00\x00\x01\x09\xf0"  # an access unit delimiter NAL (type 9)


def _with_aud(packet, stream):
    """The packet with an access unit delimiter after its frame: FFmpeg's H.264 parser then knows the frame
    ended when its last byte arrives, instead of when the next frame begins (one frame period later)."""
    import av

    q = av.Packet(bytes(packet) + _AUD)
    q.pts, q.dts, q.time_base, q.is_keyframe, q.stream = packet.pts, packet.dts, packet.time_base, \
        packet.is_keyframe, stream
    return q


class _Encoder:
    """libx264 for one client: BGR images in, packets out (Annex B access units; ``container``: its stream's)."""

    def __init__(self, fps: float, container=None):
        import av

        self.stream = None if container is None else container.add_stream("libx264", rate=round(fps))
        self.ctx = av.CodecContext.create("libx264", "w") if container is None else self.stream.codec_context
        self.ctx.time_base = _TB
        self.ctx.framerate = Fraction(fps).limit_denominator(1000)
        self.ctx.pix_fmt = "yuv420p"
        self.ctx.options = {"preset": "ultrafast", "tune": "zerolatency", "g": str(int(fps))}
        self._opened = False

    def encode(self, image: np.ndarray, pts90k: int) -> list:
        import av

        if not self._opened:
            self.ctx.width, self.ctx.height = image.shape[1] // 2 * 2, image.shape[0] // 2 * 2
            self._opened = True
        frame = av.VideoFrame.from_ndarray(np.ascontiguousarray(image[: self.ctx.height, : self.ctx.width]),
                                           format="bgr24").reformat(format="yuv420p")
        frame.pts, frame.time_base = pts90k, _TB
        return list(self.ctx.encode(frame))


class VirtualH264Camera:
    """H.264 over RTSP (``protocol="rtsp"``), MPEG-TS over TCP (``"tcp"``) or HTTP (``"http"``) on ``host:port``
    (0 = a free port).

    ``publish(jpeg_or_bgr, rig_ns)`` hands every connected client the image, stamped with the camera time
    of ``rig_ns``; ``url`` is what a reader opens.
    """

    def __init__(self, host: str = "127.0.0.1", port: int = 0, protocol: str = "rtsp", fps: float = 10.0):
        if protocol not in ("rtsp", "tcp", "http"):
            raise ValueError(f"protocol must be rtsp, tcp or http, got {protocol!r}")
        self.protocol, self.fps = protocol, fps
        self.t0_ns = time.time_ns()
        self.clients = 0
        self.frames_sent = 0
        self._latest = LatestSlot()  # (90 kHz time, JPEG / BGR)
        self._conns: set[socket.socket] = set()
        self._sock = socket.create_server((host, port))
        self._sock.settimeout(0.5)
        self._thread = threading.Thread(target=self._accept, name="virtual-h264", daemon=True)
        self._thread.start()

    @property
    def url(self) -> str:
        host, port = self._sock.getsockname()[:2]
        return {"rtsp": f"rtsp://{host}:{port}/stream", "tcp": f"tcp://{host}:{port}",
                "http": f"http://{host}:{port}/stream.ts"}[self.protocol]

    def camera_time_us(self, rig_ns: int) -> int:
        """The camera clock (µs since it started) at rig time ``rig_ns``."""
        return (rig_ns - self.t0_ns) // 1000

    def publish(self, image: bytes | np.ndarray, rig_ns: int | None = None) -> None:
        """Send one image (JPEG bytes or a BGR array) to every client, stamped with the camera time of ``rig_ns``
        (a JPEG is decoded by each client's sender thread, not by the caller)."""
        if self.clients == 0:
            return
        t90 = self.camera_time_us(time.time_ns() if rig_ns is None else rig_ns) * 9 // 100
        self._latest.put((t90, image))

    @property
    def closed(self) -> bool:
        return self._latest.closed

    def frames(self):
        """Yield each newly published (90 kHz time, BGR image) until the camera closes (one client's view);
        a JPEG that does not decode is skipped."""
        for t90, image in self._latest.follow():
            if isinstance(image, (bytes, bytearray)):
                image = cv2.imdecode(np.frombuffer(image, np.uint8), cv2.IMREAD_COLOR)
                if image is None:
                    continue
            yield t90, image

    def _accept(self) -> None:
        while not self._latest.closed:
            try:
                conn, _ = self._sock.accept()
            except TimeoutError:
                continue
            except OSError:
                return
            conn.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
            target = self._serve_rtsp if self.protocol == "rtsp" else self._serve_ts
            threading.Thread(target=self._client, args=(target, conn), name="virtual-h264-client",
                             daemon=True).start()

    def _client(self, target, conn: socket.socket) -> None:
        self.clients += 1
        self._conns.add(conn)
        try:
            target(conn)
        except (OSError, ValueError) as exc:  # a client that went away or sent garbage ends its own stream
            log.debug("virtual camera client ended: %s", exc)
        finally:
            self.clients -= 1
            self._conns.discard(conn)
            conn.close()

    def _serve_ts(self, conn: socket.socket) -> None:
        import av

        if self.protocol == "http":  # one GET, then the stream as the response body
            request = conn.makefile("rb").readline(4096)
            if not request.startswith(b"GET "):
                raise ValueError(f"not an HTTP GET: {request[:60]!r}")
            conn.sendall(b"HTTP/1.0 200 OK\r\nContent-Type: video/mp2t\r\nCache-Control: no-cache\r\n\r\n")
        out = av.open(conn.makefile("wb", buffering=0), "w", format="mpegts",
                      options={"flush_packets": "1", "omit_video_pes_length": "0"})
        enc = _Encoder(self.fps, out)
        try:
            for t90, image in self.frames():
                for p in enc.encode(image, t90):
                    out.mux(_with_aud(p, enc.stream))
                self.frames_sent += 1
        finally:
            out.close()

    def _serve_rtsp(self, conn: socket.socket) -> None:
        from perception.live.rtsp_server import RtspSession

        RtspSession(self, conn).run()

    def close(self) -> None:
        self._latest.close()
        self._sock.close()
        for conn in list(self._conns):  # wakes the clients' threads blocked reading
            try:
                conn.shutdown(socket.SHUT_RDWR)
            except OSError:
                pass
        self._thread.join(timeout=2)

