"""Load generator for ``courtside bench stream``: many cheap WebSocket viewers in one process.

Each viewer is a minimal RFC 6455 client on a raw asyncio Protocol (handshake, then reading) so
thousands fit in one process. "Probe" viewers read every frame (answering Pings and Close) and record
``receive time - send time`` and ``receive time - capture time`` (same machine, same clock; the
Envelope's head fields are read without parsing the frame), and ``arrival time - send time`` with the
kernel's receive time stamp of the bytes (``SO_TIMESTAMPNS``: when they reached the viewer's socket,
before this process was scheduled to read them). The other viewers ("sinks") only count bytes, so the
load generator spends its CPU on reading sockets, like real viewers, rather than on Python parsing. The
bench turns keepalive pings off. With the ``batch`` scheduling policy (``SCHED_BATCH``) the process does
not preempt others when it wakes: on a machine it shares with the server under test, its viewers' wake-ups
then wait for the server's time slice instead of cutting into its fan-out. Run as
``python -m server.loadgen URL N PROBES SECONDS [STALLED [POLL_S [normal|batch [PROBE_POLL_S]]]]`` (prints one
JSON line after "ready"); ``courtside bench stream`` starts these processes itself. With ``PROBE_POLL_S`` > 0
(an option of ``scripts/stream_ab.py``, never the bench's default) the probes are read in sweeps too, every
``PROBE_POLL_S`` seconds, so no send of the server wakes a reader on loopback (a viewer on another machine
wakes on its own CPU); their arrival stamps stay exact, their receive times then include the sweep's wait.
"""

from __future__ import annotations

import asyncio
import base64
import json
import os
import socket
import struct
import sys
import time
from urllib.parse import urlsplit

from proto import courtside_pb2 as pb

__all__ = ["Viewer", "run_viewers", "main", "envelope_head", "SCHEDULERS"]

SCHEDULERS = ("normal", "batch")  # the load generator's CPU scheduling policy (see courtside bench stream --loadgen-sched)


def _next_frame(buf: bytearray) -> tuple[int, bytes] | None:
    """Take one whole WebSocket frame ``(opcode, payload)`` off the front of ``buf``, or None (incomplete)."""
    if len(buf) < 2:
        return None
    n = buf[1] & 0x7F
    head = 2
    if n == 126:
        if len(buf) < 4:
            return None
        n, head = struct.unpack_from(">H", buf, 2)[0], 4
    elif n == 127:
        if len(buf) < 10:
            return None
        n, head = struct.unpack_from(">Q", buf, 2)[0], 10
    if len(buf) < head + n:
        return None
    op = buf[0] & 0x0F
    payload = bytes(buf[head:head + n])
    del buf[:head + n]
    return op, payload


_FRAME_TAG = (12 << 3) | 2  # Envelope.frame, length-delimited
_SO_TIMESTAMPNS = getattr(socket, "SO_TIMESTAMPNS", 35)  # Linux: SCM_TIMESTAMPNS has the same value
_ANC = socket.CMSG_SPACE(16)  # one struct timespec


def envelope_head(payload: bytes) -> tuple[int, int, int, bool] | None:
    """``(sequence, capture_time_us, send_time_us, is_frame)`` of an Envelope from its leading varint fields
    (1-4, protobuf wire format) without parsing the payload; None when the bytes are not laid out that way
    (the caller then parses the whole message)."""
    fields = [0, 0, 0, 0, 0]
    i, n = 0, len(payload)
    while i < n:
        tag, i = _varint_at(payload, i)
        if tag is None:
            return None
        num, wire = tag >> 3, tag & 7
        if wire != 0 or not 1 <= num <= 4:
            if tag != _FRAME_TAG and not 10 <= num <= 17:
                return None
            signed = [v - (1 << 64) if v >= 1 << 63 else v for v in fields]  # int64 varints
            return signed[2], signed[3], signed[4], tag == _FRAME_TAG
        fields[num], i = _varint_at(payload, i)
        if fields[num] is None:
            return None
    return None


def _varint_at(buf: bytes, i: int) -> tuple[int | None, int]:
    value = shift = 0
    while i < len(buf) and shift < 70:
        b = buf[i]
        i += 1
        value |= (b & 0x7F) << shift
        if not b & 0x80:
            return value, i
        shift += 7
    return None, i


class Viewer(asyncio.Protocol):
    """One raw WebSocket viewer."""

    def __init__(self, host: str, port: int, path: str, probe: bool, t_start_us: list[int], stall: bool = False,
                 polled: bool = False, probe_polled: bool = False):
        self.host, self.port, self.path, self.probe = host, port, path, probe
        self.probe_polled = probe_polled and probe and not stall  # read by drain_stamped() sweeps
        self.polled = polled and not probe and not stall  # a sink read by drain() sweeps, off the event loop
        self.stall = stall  # stops reading right after the handshake (a frozen viewer)
        self.t_start_us = t_start_us  # shared: latencies before t_start_us[0] are warm-up
        self.buf = bytearray()
        self.open = False
        self.ready = asyncio.get_running_loop().create_future()
        self.closed = asyncio.get_running_loop().create_future()
        self.messages = 0
        self.bytes = 0
        self.latencies_us: list[int] = []  # receive - capture time (sensor to client)
        self.added_us: list[int] = []  # receive - server send time (fan-out + network + client)
        self.arrival_us: list[int] = []  # kernel arrival in this socket - server send time (fan-out + network)
        self.transport = None
        self.last_seq = 0
        self.gaps = 0
        self.fd = -1  # a polled sink's socket (see drain)
        self.rsock: socket.socket | None = None  # a probe's own reading socket (a dup, see _read_stamped)

    def connection_made(self, transport) -> None:
        self.transport = transport
        key = base64.b64encode(os.urandom(16)).decode()
        req = (f"GET {self.path} HTTP/1.1\r\nHost: {self.host}:{self.port}\r\nUpgrade: websocket\r\n"
               f"Connection: Upgrade\r\nSec-WebSocket-Key: {key}\r\nSec-WebSocket-Version: 13\r\n\r\n")
        transport.write(req.encode())

    def data_received(self, data: bytes) -> None:
        self.bytes += len(data)
        if self.open and not self.probe:
            return  # a sink only counts bytes (the bench turns keepalive pings off)
        self.buf += data
        if not self.open and not self._handshake():
            return
        self._feed(time.time_ns() // 1000, None)

    def _feed(self, now: int, arrival: int | None) -> None:
        while True:
            msg = _next_frame(self.buf)
            if msg is None:
                return
            self._on_frame(msg[0], msg[1], now, arrival)

    def _stamped_reading(self) -> None:
        """A probe reads its socket itself from now on, with ``recvmsg`` and the kernel's receive time stamps
        (SO_TIMESTAMPNS): a dup of the transport's socket on the loop, the transport's own reading paused
        (it still writes: Pong, Close)."""
        sock = self.transport.get_extra_info("socket")
        try:
            self.rsock = socket.socket(fileno=os.dup(sock.fileno()))
            self.rsock.setblocking(False)
            self.rsock.setsockopt(socket.SOL_SOCKET, _SO_TIMESTAMPNS, 1)
        except OSError:
            self.rsock = None
            return  # stays on data_received (no arrival times)
        self.transport.pause_reading()
        if not self.probe_polled:
            asyncio.get_running_loop().add_reader(self.rsock.fileno(), self._read_stamped)

    def drain_stamped(self) -> None:
        """A polled probe: read everything its socket holds (``run_viewers(probe_poll_s=...)``)."""
        while self.rsock is not None and self._read_stamped():
            pass

    def _read_stamped(self) -> bool:
        """One ``recvmsg`` of a probe; True when it read data."""
        try:
            data, anc, _, _ = self.rsock.recvmsg(1 << 16, _ANC)
        except (BlockingIOError, InterruptedError):
            return False
        except OSError:
            data, anc = b"", []
        now = time.time_ns() // 1000
        if not data:
            self._stop_stamped()
            self.transport.close()
            return False
        arrival = None
        for level, kind, d in anc:
            if level == socket.SOL_SOCKET and kind == _SO_TIMESTAMPNS and len(d) >= 16:
                sec, ns = struct.unpack_from("qq", d)
                arrival = sec * 1_000_000 + ns // 1000
        self.bytes += len(data)
        self.buf += data
        self._feed(now, arrival)
        return True

    def _stop_stamped(self) -> None:
        if self.rsock is not None:
            try:
                if not self.probe_polled:
                    asyncio.get_running_loop().remove_reader(self.rsock.fileno())
            except RuntimeError:
                pass  # the loop is closing
            self.rsock.close()
            self.rsock = None

    def _handshake(self) -> bool:
        """Consume the HTTP answer; True when frames may follow in ``buf`` (a probe past a good handshake)."""
        end = self.buf.find(b"\r\n\r\n")
        if end < 0:
            return False
        status = bytes(self.buf[:12])
        del self.buf[:end + 4]
        if b" 101" not in status:
            if not self.ready.done():
                self.ready.set_exception(ConnectionError(f"handshake refused: {status!r}"))
            self.transport.close()
            return False
        self.open = True
        if not self.ready.done():
            self.ready.set_result(True)
        if self.stall:
            self.transport.pause_reading()
            return False
        if not self.probe:
            self.buf.clear()
            if self.polled:
                self.transport.pause_reading()
                self.fd = self.transport.get_extra_info("socket").fileno()
            return False
        self._stamped_reading()
        return True

    def _on_frame(self, op: int, payload: bytes, now: int, arrival: int | None = None) -> None:
        if op == 0x2:
            self.messages += 1
            if self.probe:
                self._measure(payload, now, arrival)
        elif op == 0x9:  # ping -> pong (masked)
            self._send(0xA, payload)
        elif op == 0x8:
            self._send(0x8, payload[:2])
            self.transport.close()

    def _measure(self, payload: bytes, now: int, arrival: int | None) -> None:
        head = envelope_head(payload)
        if head is None:
            env = pb.Envelope.FromString(payload)
            head = env.sequence, env.capture_time_us, env.send_time_us, env.WhichOneof("payload") == "frame"
        seq, capture, send, is_frame = head
        if is_frame and capture >= self.t_start_us[0] > 0:
            self.latencies_us.append(now - capture)
            self.added_us.append(now - send)
            if arrival is not None:
                self.arrival_us.append(arrival - send)
            if self.last_seq and seq > self.last_seq + 1:
                self.gaps += 1
            self.last_seq = seq

    def drain(self) -> None:
        """A polled sink: read what the kernel holds for it without the event loop (``run_viewers(poll_s=...)``)."""
        try:
            while True:
                data = os.read(self.fd, 1 << 16)
                if not data:
                    self.open = False
                    return
                self.bytes += len(data)
                if len(data) < 1 << 16:
                    return
        except BlockingIOError:
            return
        except OSError:
            self.open = False

    def _send(self, op: int, payload: bytes) -> None:
        mask = os.urandom(4)
        masked = bytes(b ^ mask[i % 4] for i, b in enumerate(payload))
        self.transport.write(bytes([0x80 | op, 0x80 | len(payload)]) + mask + masked)

    def connection_lost(self, exc) -> None:
        self.open = False
        self._stop_stamped()
        if not self.ready.done():
            self.ready.set_exception(ConnectionError("closed during the handshake"))
        if not self.closed.done():
            self.closed.set_result(True)

    def close(self) -> None:
        if self.transport is not None and not self.transport.is_closing():
            self._send(0x8, struct.pack(">H", 1000))
            self.transport.close()


async def _sweep(viewers: list[Viewer], period: float, probes: bool = False) -> None:
    """Drain every polled sink (``probes``: every polled probe) each ``period`` seconds."""
    while True:
        _drain_all(viewers, probes)
        await asyncio.sleep(period)


def _drain_all(viewers: list[Viewer], probes: bool) -> None:
    for v in viewers:
        if probes and v.probe_polled:
            v.drain_stamped()
        elif not probes and v.fd >= 0 and v.open:
            v.drain()


async def run_viewers(url: str, n: int, probes: int, seconds: float, warmup: float = 1.0,
                      ready_line: bool = True, wait_go: bool = False, stalled: int = 0, poll_s: float = 0.0,
                      probe_poll_s: float = 0.0) -> dict:
    """Open ``n`` viewers (``probes`` of them measuring), read for ``seconds``, return the counts.

    With ``wait_go``, after printing "ready" wait for a line on stdin before the warm-up starts (the
    bench aligns its processes' windows this way). With ``poll_s`` > 0 the sinks are not on the event
    loop: one sweep every ``poll_s`` seconds reads each sink's socket (one read per sink per sweep instead
    of one wake-up per frame), so the load generator costs the server's cores far less; the kernel
    buffers the frames in between (``poll_s`` x rate x frame size per sink). With ``probe_poll_s`` > 0 the
    probes are swept too, every ``probe_poll_s`` seconds (no reader on the event loop at all).
    """
    parts = urlsplit(url)
    loop = asyncio.get_running_loop()
    t_start = [0]
    viewers: list[Viewer] = []
    failed = 0
    gate = asyncio.Semaphore(32)  # handshakes in flight

    async def open_one(i: int) -> None:
        nonlocal failed
        v = Viewer(parts.hostname, parts.port, parts.path or "/", i < probes, t_start, stall=i >= n - stalled,
                   polled=poll_s > 0, probe_polled=probe_poll_s > 0)
        async with gate:
            try:
                await asyncio.wait_for(loop.create_connection(lambda: v, parts.hostname, parts.port), 30)
                await asyncio.wait_for(v.ready, 30)
                viewers.append(v)
            except (OSError, ConnectionError, asyncio.TimeoutError):
                failed += 1

    await asyncio.gather(*(open_one(i) for i in range(n)))
    sweepers = [loop.create_task(_sweep(viewers, period, probes)) for period, probes
                in ((poll_s, False), (probe_poll_s, True)) if period > 0]
    if ready_line:
        print("ready", flush=True)
    if wait_go:
        await loop.run_in_executor(None, sys.stdin.readline)
    await asyncio.sleep(warmup)
    t_start[0], mono0, cpu0 = time.time_ns() // 1000, time.monotonic(), os.times()
    base = sum(v.messages for v in viewers if not v.stall)
    bytes0 = sum(v.bytes for v in viewers if not v.stall)
    await asyncio.sleep(seconds)
    mono1 = time.monotonic()  # the window's end, before any viewer closes
    for task in sweepers:
        task.cancel()
    _drain_all(viewers, False)
    _drain_all(viewers, True)
    return _result(viewers, failed, base, bytes0, (mono0, mono1), cpu0)


def _result(viewers: list[Viewer], failed: int, base: int, bytes0: int, window: tuple, cpu0) -> dict:
    """`run_viewers`' counts at the window's end (``base`` / ``bytes0``: the counts at its start); closes them."""
    msgs = sum(v.messages for v in viewers if not v.stall) - base  # probes only
    sink_bytes = sum(v.bytes for v in viewers if not v.stall) - bytes0
    cpu = os.times()
    lat, added = [x for v in viewers for x in v.latencies_us], [x for v in viewers for x in v.added_us]
    still_open = sum(1 for v in viewers if v.open and not v.stall)
    for v in viewers:
        v.close()
    return {"viewers": len(viewers), "stalled": sum(1 for v in viewers if v.stall), "failed": failed, "open_at_end": still_open, "messages": msgs,
            "latencies_us": lat, "added_us": added, "arrival_us": [x for v in viewers for x in v.arrival_us],
            "window_bytes": sink_bytes, "probes": sum(1 for v in viewers if v.probe), "bytes": sum(v.bytes for v in viewers),
            "gaps": sum(v.gaps for v in viewers),
            "window_mono": list(window),  # CLOCK_MONOTONIC (system-wide): the window, before any viewer closed
            "cpu_s": round(cpu.user + cpu.system - cpu0.user - cpu0.system, 3)}  # this process's CPU in the window


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if len(argv) not in (4, 5, 6, 7, 8) or (len(argv) >= 7 and argv[6] not in SCHEDULERS):
        print("usage: python -m server.loadgen URL N PROBES SECONDS [STALLED [POLL_S [normal|batch [PROBE_POLL_S]]]]",
              file=sys.stderr)
        return 2
    url, n, probes, seconds = argv[0], int(argv[1]), int(argv[2]), float(argv[3])
    stalled = int(argv[4]) if len(argv) >= 5 else 0
    poll = float(argv[5]) if len(argv) >= 6 else 0.0
    probe_poll = float(argv[7]) if len(argv) == 8 else 0.0
    if len(argv) >= 7 and argv[6] == "batch":
        os.sched_setscheduler(0, os.SCHED_BATCH, os.sched_param(0))  # no wake-up preemption of the server
    result = asyncio.run(run_viewers(url, n, probes, seconds, wait_go=True, stalled=stalled, poll_s=poll,
                                     probe_poll_s=probe_poll))
    print(json.dumps(result), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
