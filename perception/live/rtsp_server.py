"""One RTSP session of the virtual H.264 camera: requests (RFC 2326) and RTP over TCP-interleaved frames.

The client's requests are read on the session's thread (a ``$`` frame from the client, an RTCP receiver
report, is skipped); after PLAY a sender thread encodes the camera's frames and writes them as RTP packets
on channel 0, ``$ <channel> <length>`` framed on the same connection (writes are serialised by a lock).
"""

from __future__ import annotations

import random
import socket
import threading

from perception.live.virtual_h264 import _AUD, _Encoder, nal_units, rtp_packets

__all__ = ["RtspSession"]

_MAX_HEADERS = 64


class RtspSession:
    """The requests and stream of one RTSP client of ``camera`` (a ``VirtualH264Camera``)."""

    def __init__(self, camera, conn: socket.socket):
        self.camera, self.conn = camera, conn
        self.rfile = conn.makefile("rb")
        self.session = f"{random.getrandbits(32):08X}"
        self.ssrc = random.getrandbits(32)
        self.channel: int | None = None
        self._lock = threading.Lock()
        self._sender: threading.Thread | None = None
        self._done = threading.Event()

    def run(self) -> None:
        try:
            while not self._done.is_set():
                req = self._request()
                if req is None:
                    return
                self._answer(*req)
        finally:
            self._done.set()
            if self._sender is not None:
                self._sender.join(timeout=2)

    def _request(self) -> tuple[str, str, dict[str, str]] | None:
        """(method, url, headers) of the next request; None when the client is gone."""
        while True:
            first = self.rfile.read(1)
            if not first:
                return None
            if first == b"$":  # an interleaved frame from the client (RTCP): skipped
                head = self.rfile.read(3)
                self.rfile.read(int.from_bytes(head[1:3], "big"))
                continue
            line = (first + self.rfile.readline(4096)).decode("latin-1").strip()
            if line:
                break
        parts = line.split()
        if len(parts) != 3 or not parts[2].startswith("RTSP/"):
            raise ValueError(f"not an RTSP request line: {line[:80]!r}")
        headers: dict[str, str] = {}
        for _ in range(_MAX_HEADERS):
            h = self.rfile.readline(4096).decode("latin-1").strip()
            if not h:
                break
            key, _, value = h.partition(":")
            headers[key.strip().lower()] = value.strip()
        length = int(headers.get("content-length", "0") or 0)
        if length:
            self.rfile.read(length)
        return parts[0].upper(), parts[1], headers

    def _reply(self, cseq: str, status: str = "200 OK", headers: dict[str, str] | None = None,
               body: bytes = b"") -> None:
        lines = [f"RTSP/1.0 {status}", f"CSeq: {cseq}", "Server: courtside-virtual-camera"]
        lines += [f"{k}: {v}" for k, v in (headers or {}).items()]
        if body:
            lines.append(f"Content-Length: {len(body)}")
        with self._lock:
            self.conn.sendall(("\r\n".join(lines) + "\r\n\r\n").encode() + body)

    def _answer(self, method: str, url: str, headers: dict[str, str]) -> None:
        cseq = headers.get("cseq", "0")
        sess = {"Session": f"{self.session};timeout=60"}
        if method == "OPTIONS":
            self._reply(cseq, headers={"Public": "OPTIONS, DESCRIBE, SETUP, PLAY, GET_PARAMETER, TEARDOWN"})
        elif method == "DESCRIBE":
            sdp = (b"v=0\r\no=- 0 0 IN IP4 127.0.0.1\r\ns=courtside virtual camera\r\nc=IN IP4 0.0.0.0\r\n"
                   b"t=0 0\r\nm=video 0 RTP/AVP 96\r\na=rtpmap:96 H264/90000\r\n"
                   b"a=fmtp:96 packetization-mode=1\r\na=control:track0\r\n")
            self._reply(cseq, headers={"Content-Type": "application/sdp", "Content-Base": url.rstrip("/") + "/"},
                        body=sdp)
        elif method == "SETUP":
            transport = headers.get("transport", "")
            if "TCP" not in transport.upper():
                self._reply(cseq, "461 Unsupported Transport")
                return
            self.channel = 0
            self._reply(cseq, headers={"Transport": "RTP/AVP/TCP;unicast;interleaved=0-1", **sess})
        elif method == "PLAY":
            if self.channel is None:
                self._reply(cseq, "455 Method Not Valid in This State")
                return
            self._reply(cseq, headers={"Range": "npt=0.000-", **sess})
            if self._sender is None:
                self._sender = threading.Thread(target=self._send, name="virtual-h264-rtp", daemon=True)
                self._sender.start()
        elif method == "GET_PARAMETER":
            self._reply(cseq, headers=sess)
        elif method == "TEARDOWN":
            self._reply(cseq, headers=sess)
            self._done.set()
        else:
            self._reply(cseq, "501 Not Implemented")

    def _send(self) -> None:
        enc = _Encoder(self.camera.fps)
        seq = random.getrandbits(16)
        try:
            for t90, image in self.camera.frames():
                if self._done.is_set():
                    return
                for packet in enc.encode(image, t90):
                    # the delimiter ends the access unit in FFmpeg's parser as soon as it arrives
                    rtp = rtp_packets(nal_units(bytes(packet)) + [_AUD[4:]], seq, t90, self.ssrc)
                    seq += len(rtp)
                    data = b"".join(b"$\x00" + len(p).to_bytes(2, "big") + p for p in rtp)
                    with self._lock:
                        self.conn.sendall(data)
                self.camera.frames_sent += 1
        except OSError:
            self._done.set()
