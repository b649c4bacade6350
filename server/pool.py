"""Multi-process fan-out on one machine: worker processes share the port, the publisher feeds them.

``courtside serve --stream-workers N`` keeps the source, the runner and the encoding in the main process
and starts N worker processes (``server.pool_worker``). Every worker listens on the same host and port
with ``SO_REUSEPORT`` (the kernel spreads new connections over them) and runs its own ``StreamServer`` and
``Hub``: the same access policy (tokens, Host / Origin lists, per-address limit, TLS), the same
latest-frame-wins writer, its own viewers. The main process serialises each frame once (the runner's
``frame_bytes``) and writes one small message per worker over a Unix socket pair; a worker only parses
it and writes the bytes to its viewers, so the per-viewer cost spreads over the cores.

Messages on the socket pair are a 4-byte big-endian length and a pickle (both ends are this program):

- main -> worker: ``("config", dict)`` once, ``("item", ...)`` per frame, ``("health", ok, info)``
  when the runner's health or the bus state changes, ``("stop",)``.
- worker -> main: ``("ready", port)``, ``("report", counts)`` once a second, ``("cmd", name, kwargs)``
  for replay control (a viewer's Seek with the control token, applied by the main process's runner).

A worker whose socket backs up (more than ``max_backlog`` bytes unsent: it is stalled) skips frames
(latest-frame-wins, counted in ``stream_worker_skips_total``); Hello-changing messages, roster changes
and post-Seek frames are never skipped. A worker that dies is logged and counted; the others go on.
With workers, ``/metrics`` and ``/healthz`` are answered by the worker that accepts the request (its own
viewers and counters), and ``--max-per-address`` applies per worker.
"""

from __future__ import annotations

import asyncio
import dataclasses
import logging
import os
import pickle
import socket
import struct
import sys
import time
from pathlib import Path

from server.hub import Hub, Published

__all__ = ["PoolHub", "WorkerPool", "resolve_workers", "workers_arg", "pack_item", "unpack_item", "read_message", "frame_message",
           "proc_cpu_seconds"]

log = logging.getLogger(__name__)
_LEN = struct.Struct(">I")


def resolve_workers(value: str | int) -> int:
    """``--stream-workers``: an integer >= 0, or ``auto`` (cores - 1 on a machine with 4 or more cores, else 0).

    Raises: ValueError naming the argument.
    """
    if str(value).strip().lower() == "auto":
        cores = os.cpu_count() or 1
        return cores - 1 if cores >= 4 else 0
    try:
        n = int(value)
    except (TypeError, ValueError):
        raise ValueError(f"--stream-workers: {value!r} is not an integer or 'auto'") from None
    if not 0 <= n <= 256:
        raise ValueError(f"--stream-workers: {n} is outside [0, 256]")
    return n


def workers_arg(text: str) -> int:
    """argparse type of ``--stream-workers`` (see ``resolve_workers``)."""
    import argparse

    try:
        return resolve_workers(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc).split(": ", 1)[1]) from None


def frame_message(obj: tuple) -> bytes:
    """One length-prefixed message of the socket pair."""
    data = pickle.dumps(obj, protocol=pickle.HIGHEST_PROTOCOL)
    return _LEN.pack(len(data)) + data


async def read_message(reader: asyncio.StreamReader) -> tuple | None:
    """The next message, or None at the end of the stream."""
    try:
        head = await reader.readexactly(_LEN.size)
        return pickle.loads(await reader.readexactly(_LEN.unpack(head)[0]))
    except (asyncio.IncompleteReadError, ConnectionError):
        return None


def pack_item(item: Published) -> tuple:
    """A Published as plain bytes (the frame is not serialised again)."""
    return ("item", item.frame_id, item.t_capture_us, item.t_ready_us, item.jump, item.frame_bytes,
            item.stats.SerializeToString() if item.stats is not None else None,
            [e.SerializeToString() for e in item.events], [p.SerializeToString() for p in item.roster])


def unpack_item(msg: tuple) -> Published:
    """The Published of an ``("item", ...)`` message."""
    from proto import courtside_pb2 as pb

    _, frame_id, t_capture, t_ready, jump, frame_bytes, stats, events, roster = msg
    return Published(frame_id, t_capture, pb.Frame.FromString(frame_bytes), frame_bytes,
                     pb.Stats.FromString(stats) if stats is not None else None,
                     [pb.Event.FromString(e) for e in events], t_ready, jump,
                     [pb.PlayerProfile.FromString(p) for p in roster])


def proc_cpu_seconds(pid: int) -> tuple[float, float]:
    """(user, system) CPU seconds of process ``pid`` (from /proc; zeros when it is gone)."""
    try:
        with open(f"/proc/{pid}/stat") as f:
            fields = f.read().rsplit(")", 1)[1].split()
    except OSError:
        return 0.0, 0.0
    tick = os.sysconf("SC_CLK_TCK")
    return int(fields[11]) / tick, int(fields[12]) / tick


class PoolHub(Hub):
    """The main process's hub under a WorkerPool: keeps the latest state, forwards every frame to the workers."""

    pool: WorkerPool | None = None

    def publish(self, item: Published) -> None:
        super().publish(item)  # no viewers here: bookkeeping only (latest, counters, roster)
        if self.pool is not None:
            self.pool.send(item)

    def viewer_count(self) -> int:
        return self.pool.viewer_count() if self.pool is not None else 0


@dataclasses.dataclass
class _Link:
    """The main process's end of one worker."""

    index: int
    proc: asyncio.subprocess.Process
    reader: asyncio.StreamReader
    writer: asyncio.StreamWriter
    report: dict = dataclasses.field(default_factory=dict)
    alive: bool = True
    task: asyncio.Task | None = None


class WorkerPool:
    """Start ``workers`` fan-out processes on ``host:port`` and feed them ``hub``'s frames.

    Args:
        hub: the main process's PoolHub (its Hello and metrics).
        workers: how many processes.
        host, port: where the workers listen (port 0: a free port, reserved here first).
        options: StreamServer keyword options for every worker (picklable; TLS as ``tls_cert`` / ``tls_key``
            paths, not a context).
        control: the SourceRunner (Seek from a viewer), or None.
        health: the runner's liveness check, or None.
        health_info: extra /healthz fields (the bus state), or None.
        max_backlog: unsent bytes to a worker above which it skips a frame.
    """

    def __init__(self, hub: PoolHub, workers: int, host: str, port: int, options: dict, *, control=None,
                 health=None, health_info=None, max_backlog: int = 4 << 20):
        self.hub, self.workers, self.host, self.port = hub, workers, host, port
        self.options, self.control, self.health, self.health_info = options, control, health, health_info
        self.max_backlog = max_backlog
        self.links: list[_Link] = []
        self._reserve: socket.socket | None = None
        self._health_task: asyncio.Task | None = None
        self._last_health = None
        hub.pool = self
        hub.metrics.inc("stream_worker_skips_total", 0)
        hub.metrics.inc("stream_worker_exits_total", 0)

    @property
    def metrics(self):
        return self.hub.metrics

    @property
    def url(self) -> str:
        scheme = "wss" if self.options.get("tls_cert") else "ws"
        host = f"[{self.host}]" if ":" in self.host else self.host
        return f"{scheme}://{host}:{self.port}/"

    def pids(self) -> list[int]:
        return [link.proc.pid for link in self.links]

    def viewer_count(self) -> int:
        return sum(link.report.get("clients", 0) for link in self.links if link.alive)

    def report_total(self, name: str) -> float:
        """The sum of one reported counter over the workers (``messages_sent_total``, ``fanout_n`` ...)."""
        return sum(link.report.get(name, 0) for link in self.links)

    async def start(self, timeout: float = 60.0) -> None:
        """Reserve the port, start the workers and wait until each listens.

        Raises: OSError when the address cannot be used; RuntimeError when a worker does not start.
        """
        family = socket.AF_INET6 if ":" in self.host else socket.AF_INET
        self._reserve = socket.socket(family, socket.SOCK_STREAM)
        self._reserve.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEPORT, 1)
        self._reserve.bind((self.host, self.port))  # bound, never listening: it only holds the port
        self.port = self._reserve.getsockname()[1]
        info = dataclasses.replace(self.hub.info, hello=None, profiles=[])  # the Hello goes as its bytes
        config = {"host": self.host, "port": self.port, "options": self.options, "info": info,
                  "hello": self.hub.hello_bytes,
                  "control": self.control is not None,
                  "exit_at_end": bool(getattr(self.control, "exit_at_end", False))}
        try:
            await asyncio.wait_for(asyncio.gather(*(self._spawn(i, config) for i in range(self.workers))), timeout)
        except BaseException:
            await self.stop()
            raise
        self._health_task = asyncio.get_running_loop().create_task(self._watch_health())

    async def _spawn(self, index: int, config: dict) -> None:
        ours, theirs = socket.socketpair()
        root = str(Path(__file__).resolve().parent.parent)  # this checkout's server package, first
        env = dict(os.environ, PYTHONPATH=os.pathsep.join(p for p in (root, os.environ.get("PYTHONPATH")) if p))
        proc = await asyncio.create_subprocess_exec(sys.executable, "-m", "server.pool_worker", str(theirs.fileno()),
                                                    str(index), pass_fds=(theirs.fileno(),), env=env,
                                                    stdin=asyncio.subprocess.DEVNULL)
        theirs.close()
        reader, writer = await asyncio.open_connection(sock=ours)
        link = _Link(index, proc, reader, writer)
        self.links.append(link)
        writer.write(frame_message(("config", config)))
        msg = await read_message(reader)
        if not msg or msg[0] != "ready":
            raise RuntimeError(f"stream worker {index} did not start: {msg!r}")
        link.task = asyncio.get_running_loop().create_task(self._read(link))

    def send(self, item: Published) -> None:
        """Hand one frame to every worker (never blocks; a backed-up worker skips plain frames)."""
        data = frame_message(pack_item(item))
        must = item.jump or bool(item.roster)
        for link in self.links:
            if not link.alive or link.writer.is_closing():
                continue
            if not must and link.writer.transport.get_write_buffer_size() > self.max_backlog:
                self.metrics.inc("stream_worker_skips_total")
                continue
            link.writer.write(data)

    def _broadcast(self, msg: tuple) -> None:
        data = frame_message(msg)
        for link in self.links:
            if link.alive and not link.writer.is_closing():
                link.writer.write(data)

    async def _read(self, link: _Link) -> None:
        while True:
            msg = await read_message(link.reader)
            if msg is None:
                break
            if msg[0] == "report":
                link.report = msg[1]
            elif msg[0] == "cmd" and self.control is not None:
                try:
                    self.control.command(msg[1], **msg[2])
                except (ValueError, TypeError, KeyError) as exc:
                    log.warning("stream worker %d: bad control command %r: %s", link.index, msg[1], exc)
        link.alive = False
        if link.writer is not None and not link.writer.is_closing():
            log.error("stream worker %d (pid %d) exited; %d workers left", link.index, link.proc.pid,
                      sum(1 for x in self.links if x.alive))
            self.metrics.inc("stream_worker_exits_total")

    async def _watch_health(self) -> None:
        while True:
            ok = self.health() if self.health is not None else True
            extra = self.health_info() if self.health_info is not None else None
            state = (bool(ok), extra)
            if state != self._last_health:
                self._last_health = state
                self._broadcast(("health", *state))
            await asyncio.sleep(0.5)

    async def stop(self, timeout: float = 5.0) -> None:
        """Stop the workers (they close their viewers) and release the port."""
        if self._health_task is not None:
            self._health_task.cancel()
        for link in self.links:
            if not link.writer.is_closing():
                link.writer.write(frame_message(("stop",)))
                link.writer.close()
        deadline = time.monotonic() + timeout
        for link in self.links:
            try:
                await asyncio.wait_for(link.proc.wait(), max(0.1, deadline - time.monotonic()))
            except asyncio.TimeoutError:
                link.proc.kill()
                await link.proc.wait()
            if link.task is not None:
                link.task.cancel()
        if self._reserve is not None:
            self._reserve.close()
            self._reserve = None
