"""Scale-out on NATS: one origin server publishes each game once; edge servers fan it out.

Subjects (``<game>`` is the game id with characters NATS does not allow in a token replaced by ``_``)::

    courtside.<game>.stream     every Envelope the origin broadcasts (Frame, Stats, Event), in order
    courtside.<game>.snapshot   request / reply: Hello + the latest Snapshot, for an edge that joins late

A snapshot reply is ``u32 len(hello) | hello Envelope | snapshot Envelope``. The origin (``courtside
serve --bus URL``) runs ``BusPublisher``; ``courtside edge --bus URL --game ID`` runs ``BusEdge``, which
feeds a local Hub exactly as the source worker would, so edge viewers get the same Hello, Snapshot and
Frames (with the edge's own sequence numbers).
"""

from __future__ import annotations

import asyncio
import logging
import re
import struct

from perception.errors import DataSourceError, ProtocolError
from perception.geometry.courts import get_court
from proto import courtside_pb2 as pb
from server import codec
from server.hub import Hub, Published
from server.source import GameInfo

__all__ = ["subject_for", "BusPublisher", "BusEdge", "encode_snapshot_reply", "decode_snapshot_reply"]

log = logging.getLogger(__name__)


def subject_for(game_id: str, kind: str) -> str:
    """The NATS subject of a game's ``stream`` or ``snapshot``."""
    token = re.sub(r"[^A-Za-z0-9_-]", "_", game_id) or "_"
    return f"courtside.{token}.{kind}"


def encode_snapshot_reply(hub: Hub) -> bytes:
    """Hello + Snapshot of ``hub`` for a late-joining edge."""
    hello = hub.hello_message()
    return struct.pack("<I", len(hello)) + hello + hub.snapshot_message()


def decode_snapshot_reply(data: bytes) -> tuple[pb.Hello, pb.Snapshot, int]:
    """Returns: (Hello, Snapshot, snapshot capture time). Raises: ProtocolError for bad bytes."""
    if len(data) < 4:
        raise ProtocolError("snapshot_reply", f"{len(data)} bytes is too short")
    (n,) = struct.unpack_from("<I", data)
    hello = codec.unpack(data[4:4 + n])
    snap = codec.unpack(data[4 + n:])
    if hello.WhichOneof("payload") != "hello" or snap.WhichOneof("payload") != "snapshot":
        raise ProtocolError("snapshot_reply", "expected a Hello and a Snapshot")
    return hello.hello, snap.snapshot, snap.capture_time_us


class BusPublisher:
    """Publish a hub's game on NATS (besides serving it locally).

    Args:
        url: ``nats://host:4222``.
        hub: the origin's hub (for the snapshot replies and local viewers).
    """

    def __init__(self, url: str, hub: Hub):
        self.url, self.hub = url, hub
        self.nc = None
        self.published = 0
        self._loop: asyncio.AbstractEventLoop | None = None
        self._queue: asyncio.Queue | None = None
        self._pump: asyncio.Task | None = None

    async def connect(self) -> None:
        """Raises: DataSourceError when the NATS server cannot be reached."""
        import nats

        try:
            self.nc = await nats.connect(self.url, connect_timeout=3, max_reconnect_attempts=-1,
                                         allow_reconnect=True)
        except Exception as exc:  # noqa: BLE001 - nats-py raises several unrelated types
            raise DataSourceError(self.url, f"cannot connect to NATS: {exc}") from None
        self._loop = asyncio.get_running_loop()
        self._queue = asyncio.Queue(maxsize=256)
        self._pump = self._loop.create_task(self._run())
        game = self.hub.info.game_id

        async def reply(msg):
            await msg.respond(encode_snapshot_reply(self.hub))

        await self.nc.subscribe(subject_for(game, "snapshot"), cb=reply)
        log.info("publishing game %s on %s (%s)", game, self.url, subject_for(game, "stream"))

    def publish_threadsafe(self, item: Published) -> None:
        """The runner's publish hook (worker thread): local viewers and the bus."""
        self._loop.call_soon_threadsafe(self._on_item, item)

    def _on_item(self, item: Published) -> None:
        self.hub.publish(item)
        try:
            self._queue.put_nowait(item)
        except asyncio.QueueFull:
            self.hub.metrics.inc("bus_dropped_total")

    async def _run(self) -> None:
        subject = subject_for(self.hub.info.game_id, "stream")
        seq = 0
        while True:
            item = await self._queue.get()
            t = item.t_capture_us
            msgs = []
            if item.roster:
                msgs.append(codec.pack(pb.Roster(players=item.roster), capture_time_us=t))
            if item.stats is not None:
                msgs.append(codec.pack(item.stats, capture_time_us=t))
            msgs.extend(codec.pack(ev, capture_time_us=t) for ev in item.events)
            seq += 1
            msgs.append(codec.pack_bytes("frame", item.frame_bytes, sequence=seq, capture_time_us=t))
            try:
                for m in msgs:
                    await self.nc.publish(subject, m)
                self.published += 1
                self.hub.metrics.inc("bus_published_total")
            except Exception as exc:  # noqa: BLE001 - keep serving local viewers when the bus is down
                self.hub.metrics.inc("bus_errors_total")
                log.warning("NATS publish failed: %s", exc)

    async def close(self) -> None:
        if self._pump is not None:
            self._pump.cancel()
        if self.nc is not None:
            try:
                await self.nc.drain()
            except Exception:  # noqa: BLE001 - closing anyway
                pass


class BusEdge:
    """Feed a local hub from a game on NATS.

    ``await edge.start()`` requests the snapshot (retrying until the origin answers, up to
    ``timeout`` seconds), builds the hub from its Hello and subscribes to the stream.

    Args:
        url: ``nats://host:4222``.
        game_id: the game to fan out.
        timeout: how long to wait for the origin's snapshot.
    Raises (start):
        DataSourceError: no NATS server, or no origin answered in time.
    """

    def __init__(self, url: str, game_id: str, *, timeout: float = 10.0, max_buffer: int = 64 * 1024):
        self.url, self.game_id, self.timeout, self.max_buffer = url, game_id, timeout, max_buffer
        self.nc = None
        self.hub: Hub | None = None
        self.received = 0
        self._pending_stats: pb.Stats | None = None
        self._pending_events: list[pb.Event] = []
        self._pending_roster: list[pb.PlayerProfile] = []

    async def start(self, metrics=None) -> Hub:
        import nats

        try:
            self.nc = await nats.connect(self.url, connect_timeout=3, max_reconnect_attempts=-1)
        except Exception as exc:  # noqa: BLE001
            raise DataSourceError(self.url, f"cannot connect to NATS: {exc}") from None
        loop = asyncio.get_running_loop()
        deadline = loop.time() + self.timeout
        while True:
            try:
                reply = await self.nc.request(subject_for(self.game_id, "snapshot"), b"", timeout=1.0)
                break
            except Exception as exc:  # noqa: BLE001 - no responders / timeout: the origin is not up yet
                if loop.time() > deadline:
                    raise DataSourceError(self.url, f"no origin answered for game '{self.game_id}': {exc}") from None
                await asyncio.sleep(0.2)
        hello, snap, t_us = decode_snapshot_reply(reply.data)
        try:
            court = get_court(hello.court.name or "basketball")
        except KeyError:
            court = get_court("basketball")
        info = GameInfo(game_id=hello.game_id, court=court, rate_hz=hello.rate_hz or 10.0,
                        is_replay=hello.is_replay, description=f"edge of game '{hello.game_id}' via {self.url}",
                        hello=hello)
        from server.metrics import Metrics

        self.hub = Hub(info, metrics or Metrics(), max_buffer=self.max_buffer)
        if snap.HasField("frame"):
            self.hub.latest = Published(int(snap.frame.frame_id), t_us, snap.frame, snap.frame.SerializeToString())
        if snap.HasField("stats"):
            self.hub.latest_stats = snap.stats
        self.hub.recent.extend(snap.recent_events)
        self.hub.roster.update({int(p.player_id): p for p in snap.roster})
        await self.nc.subscribe(subject_for(self.game_id, "stream"), cb=self._on_msg)
        return self.hub

    async def _on_msg(self, msg) -> None:
        try:
            env = codec.unpack(msg.data)
        except ProtocolError as exc:
            self.hub.metrics.inc("bad_inputs_total")
            log.warning("bad message on the bus: %s", exc)
            return
        kind = env.WhichOneof("payload")
        if kind == "stats":
            self._pending_stats = env.stats
        elif kind == "event":
            self._pending_events.append(env.event)
        elif kind == "roster":
            self._pending_roster.extend(env.roster.players)
        elif kind == "frame":
            self.received += 1
            item = Published(int(env.frame.frame_id), env.capture_time_us, env.frame, env.frame.SerializeToString(),
                             self._pending_stats, self._pending_events, codec.now_us(),
                             roster=self._pending_roster)
            self._pending_stats, self._pending_events, self._pending_roster = None, [], []
            self.hub.publish(item)

    async def close(self) -> None:
        if self.nc is not None:
            try:
                await self.nc.drain()
            except Exception:  # noqa: BLE001
                pass
