"""Emulated Livox SDK 1 devices: the simulator's LiDAR frames as real packets from real UDP sockets.

``EmulatedLivox`` is one device (one Mid-40 unit: a Mid-100 node is three of them), with its own
broadcast code and command port on the loopback address. It speaks the SDK 1 control protocol
(``perception.io.livox.control``): while not connected it broadcasts itself once a second to the
discovery address; it answers handshake, heartbeat, device-info, sampling and disconnect commands; a host
that stops sending heartbeats for ``heartbeat_timeout_s`` is dropped. While sampling it sends data-type-0
packets of 100 points to the host's data port, stamped with its own clock (timestamp type 0: ns since
its boot; or 1: PTP, i.e. Unix time).

Faults (``Faults``), each switchable: packet loss, reordering (a packet held back and sent after the
next), duplicates, a clock jump (the device clock leaps by ``clock_jump_s`` at ``clock_jump_at_s``),
and an unplug (silent for ``unplug_for_s`` from ``unplug_at_s``, then it comes back as if power-cycled:
clock restarted, not connected, broadcasting again).

These are emulators: real wire formats and sockets, simulated sensors.
"""

from __future__ import annotations

import logging
import socket
import time
from dataclasses import dataclass

import numpy as np

from perception.io.livox import control as ctl
from perception.io.livox.packets import packet_dtype

__all__ = ["Faults", "EmulatedLivox", "split_units", "reflectivity"]

log = logging.getLogger(__name__)


@dataclass
class Faults:
    """Switchable faults of one emulated device (probabilities per packet; times in seconds from start)."""

    loss: float = 0.0
    reorder: float = 0.0
    duplicate: float = 0.0
    clock_jump_s: float = 0.0
    clock_jump_at_s: float | None = None
    unplug_at_s: float | None = None
    unplug_for_s: float = 10.0
    seed: int = 0


class EmulatedLivox:
    """One emulated SDK 1 device.

    Args:
        code: broadcast code (serial), up to 15 ASCII characters.
        discovery: (address, port) its broadcasts go to (loopback: 127.0.0.1 and the host's discovery port).
        host_ip: the address it binds its sockets to.
        cmd_port: its command port (0 = any free port; a real device uses 65000).
        timestamp_type: 0 (no sync: ns since boot) or 1 (PTP: Unix ns).
        faults: the faults to inject.
        start_s: the emulator's start on ``time.time()`` (fault times count from it).
    """

    def __init__(self, code: str, discovery: tuple[str, int], host_ip: str = "127.0.0.1", cmd_port: int = 0,
                 dev_type: int = 1, timestamp_type: int = 0, faults: Faults | None = None,
                 start_s: float | None = None):
        self.code, self.dev_type, self.discovery = code, dev_type, discovery
        self.timestamp_type = timestamp_type
        self.faults = faults or Faults()
        self.rng = np.random.default_rng([self.faults.seed, sum(code.encode())])
        self.cmd = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.cmd.bind((host_ip, cmd_port))
        self.cmd.setblocking(False)
        self.data = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.data.bind((host_ip, 0))
        self.data.setsockopt(socket.SOL_SOCKET, socket.SO_SNDBUF, 1 << 20)
        self.start_s = time.time() if start_s is None else start_s
        self.boot_ns = time.time_ns() - int(self.rng.integers(10, 1000)) * 1_000_000_000
        self.host: tuple[str, int] | None = None  # (ip, command port) of the connected host
        self.data_to: tuple[str, int] | None = None
        self.sampling = False
        self.last_heartbeat = 0.0
        self.last_broadcast = 0.0
        self.heartbeat_timeout_s = 3.0
        self._held: bytes | None = None
        self._pending: list[tuple[int, bytes]] = []
        self._seq = 0
        self._jumped = False
        self._down = False
        self.sent = 0  # point packets sent (after loss)
        self.max_lag_ns = 100_000_000
        self.overdue = 0  # packets dropped because the emulator was too late to send them

    @property
    def cmd_port(self) -> int:
        return self.cmd.getsockname()[1]

    def close(self) -> None:
        self.cmd.close()
        self.data.close()

    # -- time and faults --------------------------------------------------------------------------
    def device_ns(self, rig_ns: int) -> int:
        """The device's clock reading at rig (Unix) time ``rig_ns``, with the clock jump once it is due."""
        f = self.faults
        jump = 0
        if f.clock_jump_at_s is not None and rig_ns * 1e-9 - self.start_s >= f.clock_jump_at_s:
            jump = int(f.clock_jump_s * 1e9)
            if not self._jumped:
                self._jumped = True
                log.info("%s: clock jump of %+.3f s", self.code, f.clock_jump_s)
        base = rig_ns if self.timestamp_type == 1 else rig_ns - self.boot_ns
        return base + jump

    def unplugged(self, now: float) -> bool:
        """True while the unplug fault holds; coming back resets the device as a power cycle would."""
        f = self.faults
        down = f.unplug_at_s is not None and f.unplug_at_s <= now - self.start_s < f.unplug_at_s + f.unplug_for_s
        if down and not self._down:
            log.info("%s: unplugged for %.1f s", self.code, f.unplug_for_s)
        if self._down and not down:  # plugged back: rebooted
            self.host = self.data_to = None
            self.sampling = False
            self.boot_ns = time.time_ns()
            self._drain()
        self._down = down
        return down

    def _drain(self) -> None:
        while True:
            try:
                self.cmd.recvfrom(2048)
            except (BlockingIOError, OSError):
                return

    # -- control ----------------------------------------------------------------------------------
    def poll(self, now: float) -> None:
        """Answer pending commands; broadcast when not connected; drop a silent host."""
        if self.unplugged(now):
            self._drain()
            return
        while True:
            try:
                buf, addr = self.cmd.recvfrom(2048)
            except (BlockingIOError, OSError):
                break
            self._command(buf, addr, now)
        if self.host is not None and now - self.last_heartbeat > self.heartbeat_timeout_s:
            log.info("%s: no heartbeat for %.1f s; disconnected", self.code, self.heartbeat_timeout_s)
            self.host = self.data_to = None
            self.sampling = False
        if self.host is None and now - self.last_broadcast >= 1.0:
            self.last_broadcast = now
            self._send_ctl(ctl.MSG, ctl.BROADCAST, ctl.pack_broadcast(self.code, self.dev_type), self.discovery)

    def _send_ctl(self, ptype: int, cmd_id: int, data: bytes, addr: tuple[str, int], seq: int | None = None) -> None:
        if seq is None:
            self._seq = (self._seq + 1) & 0xFFFF
            seq = self._seq
        try:
            self.cmd.sendto(ctl.pack_frame(ptype, seq, 0, cmd_id, data), addr)
        except OSError as exc:
            log.debug("%s: send to %s failed: %s", self.code, addr, exc)

    def _command(self, buf: bytes, addr: tuple[str, int], now: float) -> None:
        try:
            fr = ctl.parse_frame(buf)
        except Exception as exc:  # noqa: BLE001 - a bad frame is ignored, as a device would
            log.debug("%s: bad control frame from %s: %s", self.code, addr, exc)
            return
        if fr.cmd_set != 0 or fr.packet_type == ctl.ACK:
            return
        if fr.cmd_id == ctl.HANDSHAKE:
            ip, data_port, _cmd_port, _sensor = ctl.parse_handshake(fr.data)
            self.host, self.data_to = addr, (ip, data_port)
            self.last_heartbeat = now
            self._send_ctl(ctl.ACK, ctl.HANDSHAKE, b"\0", addr, fr.seq)
            return
        if self.host is None or addr != self.host:
            return
        self.last_heartbeat = now
        if fr.cmd_id == ctl.HEARTBEAT:
            state = 1 if self.sampling else 3
            self._send_ctl(ctl.ACK, ctl.HEARTBEAT, ctl.pack_heartbeat_ack(state), addr, fr.seq)
        elif fr.cmd_id == ctl.SAMPLING:
            self.sampling = bool(fr.data[:1] == b"\x01")
            self._send_ctl(ctl.ACK, ctl.SAMPLING, b"\0", addr, fr.seq)
        elif fr.cmd_id == ctl.DEVICE_INFO:
            self._send_ctl(ctl.ACK, ctl.DEVICE_INFO, b"\0" + bytes((3, 2, 0, 0)), addr, fr.seq)
        elif fr.cmd_id == ctl.DISCONNECT:
            self._send_ctl(ctl.ACK, ctl.DISCONNECT, b"\0", addr, fr.seq)
            self.host = self.data_to = None
            self.sampling = False

    # -- point data -------------------------------------------------------------------------------
    def schedule(self, points: np.ndarray, t0_ns: int, span_ns: int) -> None:
        """Queue ``points`` ((N, 4) x, y, z m, reflectivity 0..255) captured over [t0, t0 + span) rig time:
        packets of 100, packet ``k`` stamped ``t0 + k * span / packets``, each sent once its time has come
        (``pump``), as a device sends a packet right after it fired. All packets are built here at once."""
        n = len(points)
        npk = max(1, -(-n // 100))
        step = span_ns // npk
        stamps = [t0_ns + k * step for k in range(npk)]
        rec = np.zeros(npk, packet_dtype(0))
        padded = np.zeros((npk * 100, 4))
        padded[:n] = points[:, :4]
        padded[:, :3] = np.round(padded[:, :3] * 1000.0)
        pts = rec["pts"]  # (npk, 100) view
        for c, name in enumerate(("x0", "y0", "z0", "r0")):
            pts[name] = padded[:, c].reshape(npk, 100)
        hdr = rec["hdr"]
        hdr["version"], hdr["slot"], hdr["id"], hdr["ts_type"] = 5, 1, 1, self.timestamp_type
        # the device time is written when the packet is sent (``pump``): a reboot or clock jump in between
        # must show in it, as on a device
        blob = rec.tobytes()
        size = rec.dtype.itemsize
        self._pending += [(t, blob[k * size:(k + 1) * size]) for k, t in enumerate(stamps)]

    def pump(self, now: float) -> int:
        """Send every queued packet whose time has come (dropped while not sampling or unplugged); returns
        the datagrams sent."""
        now_ns = int(now * 1e9)
        due = 0
        while due < len(self._pending) and self._pending[due][0] <= now_ns:
            due += 1
        if not due:
            return 0
        batch, self._pending = self._pending[:due], self._pending[due:]
        if not self.sampling or self.data_to is None or self.unplugged(now):
            return 0
        # a device sends each packet right after it fired; one the emulator could not send within max_lag_s
        # (its process starved of CPU) is dropped and counted, as a device with a full send buffer would
        fresh = [b for b in batch if now_ns - b[0] <= self.max_lag_ns]
        self.overdue += len(batch) - len(fresh)
        batch = fresh
        f = self.faults
        draws = self.rng.random((len(batch), 3))
        sent = 0
        for k, (stamp, pkt) in enumerate(batch):
            if draws[k, 0] < f.loss:
                continue
            pkt = pkt[:10] + self.device_ns(stamp).to_bytes(8, "little") + pkt[18:]
            out = [pkt, pkt] if draws[k, 2] < f.duplicate else [pkt]
            if self._held is not None:
                out.append(self._held)
                self._held = None
            elif draws[k, 1] < f.reorder:
                self._held = out.pop(0)
            for b in out:
                try:
                    self.data.sendto(b, self.data_to)
                    sent += 1
                except OSError:
                    break
        self.sent += sent
        return sent


def split_units(cloud: np.ndarray, units: int) -> list[np.ndarray]:
    """A node's cloud shared among its units in order (the simulator concatenates its units' points)."""
    return np.array_split(cloud, max(units, 1))


def reflectivity(cloud: np.ndarray) -> np.ndarray:
    """(N, 4) with intensity 0..1 (the simulator's) -> reflectivity 0..255 in column 3."""
    out = np.array(cloud[:, :4], np.float64)
    out[:, 3] = np.clip(np.round(out[:, 3] * 255.0), 0, 255)
    return out

