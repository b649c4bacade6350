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
import json
import logging
import re
import struct

from perception.errors import DataSourceError, ProtocolError
from perception.geometry.courts import get_court
from proto import courtside_pb2 as pb
from server import codec
from server.busconn import BusLink, BusOptions, connect
from server.busguard import BusGuard
from server.hub import Hub, Published
from server.source import GameInfo

__all__ = ["subject_for", "BusPublisher", "BusEdge", "encode_snapshot_reply", "decode_snapshot_reply",
           "decode_snapshot_reply_policy"]

log = logging.getLogger(__name__)


def subject_for(game_id: str, kind: str) -> str:
    """The NATS subject of a game's ``stream`` or ``snapshot``."""
    token = re.sub(r"[^A-Za-z0-9_-]", "_", game_id) or "_"
    return f"courtside.{token}.{kind}"


_REPLY_V2 = b"CSB2"


def encode_snapshot_reply(hub: Hub, private: bool = False) -> bytes:
    """Hello + Snapshot of ``hub`` for a late-joining edge, and the origin's access policy.

    Layout: ``"CSB2" | u32 len(hello) | hello | u32 len(snapshot) | snapshot | policy JSON``
    (``{"private": bool}``: whether the origin's viewers need a token; the token itself never goes on the bus).
    """
    hello, snap = hub.hello_message(), hub.snapshot_message()
    policy = json.dumps({"private": bool(private)}).encode()
    return _REPLY_V2 + struct.pack("<I", len(hello)) + hello + struct.pack("<I", len(snap)) + snap + policy


def decode_snapshot_reply(data: bytes) -> tuple[pb.Hello, pb.Snapshot, int]:
    """Returns: (Hello, Snapshot, snapshot capture time). Raises: ProtocolError for bad bytes."""
    hello, snap, t, _policy = decode_snapshot_reply_policy(data)
    return hello, snap, t


def decode_snapshot_reply_policy(data: bytes) -> tuple[pb.Hello, pb.Snapshot, int, dict]:
    """As ``decode_snapshot_reply``, with the origin's policy (``{}`` from an origin that sends none)."""
    policy: dict = {}
    try:
        if data.startswith(_REPLY_V2):
            (n,) = struct.unpack_from("<I", data, 4)
            hello_b = data[8:8 + n]
            (m,) = struct.unpack_from("<I", data, 8 + n)
            snap_b = data[12 + n:12 + n + m]
            policy = json.loads(data[12 + n + m:] or b"{}")
        else:
            (n,) = struct.unpack_from("<I", data)
            hello_b, snap_b = data[4:4 + n], data[4 + n:]
    except (struct.error, ValueError) as exc:
        raise ProtocolError("snapshot_reply", f"malformed: {exc}") from None
    hello = codec.unpack(hello_b)
    snap = codec.unpack(snap_b)
    if hello.WhichOneof("payload") != "hello" or snap.WhichOneof("payload") != "snapshot":
        raise ProtocolError("snapshot_reply", "expected a Hello and a Snapshot")
    return hello.hello, snap.snapshot, snap.capture_time_us, policy if isinstance(policy, dict) else {}


class BusPublisher:
    """Publish a hub's game on NATS (besides serving it locally).

    Args:
        url: ``nats://host:4222``.
        hub: the origin's hub (for the snapshot replies and local viewers).
    """

    def __init__(self, url: str, hub: Hub, options: BusOptions | None = None, private: bool = False):
        self.url, self.hub, self.options, self.private = url, hub, options, private
        self.nc = None
        self.published = 0
        self.link = BusLink(url)
        self._loop: asyncio.AbstractEventLoop | None = None
        self._queue: asyncio.Queue | None = None
        self._pump: asyncio.Task | None = None
        self._connecting: asyncio.Task | None = None

    async def connect(self, deadline_s: float | None = 10.0) -> None:
        """Connect now (retrying up to ``deadline_s``). Raises: DataSourceError (unreachable, refused)."""
        self._setup()
        await self._connect(deadline_s)

    def connect_in_background(self) -> None:
        """Serve local viewers at once and join the bus when it is up (retrying with back-off forever)."""
        self._setup()
        self._connecting = self._loop.create_task(self._connect(None))

    def _setup(self) -> None:
        self.options.connect_kwargs() if self.options else None  # refuse a bad option before anything runs
        self._loop = asyncio.get_running_loop()
        self._queue = asyncio.Queue(maxsize=256)
        self._pump = self._loop.create_task(self._run())

    async def _connect(self, deadline_s: float | None) -> None:
        try:
            self.nc = await connect(self.url, self.options, self.link, deadline_s=deadline_s)
        except DataSourceError as exc:
            if deadline_s is not None:
                raise
            log.error("%s; local viewers are still served", exc)
            return
        game = self.hub.info.game_id

        async def reply(msg):
            await msg.respond(encode_snapshot_reply(self.hub, self.private))

        await self.nc.subscribe(subject_for(game, "snapshot"), cb=reply)
        log.info("publishing game %s on %s (%s)", game, self.link.health()["bus_url"], subject_for(game, "stream"))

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
            if self.nc is None or self.link.state != "connected":
                self.hub.metrics.inc("bus_dropped_total")  # not on the bus (yet): local viewers only
                continue
            try:
                for m in msgs:
                    await self.nc.publish(subject, m)
                self.published += 1
                self.link.frame()
                self.hub.metrics.inc("bus_published_total")
            except Exception as exc:  # noqa: BLE001 - keep serving local viewers when the bus is down
                self.hub.metrics.inc("bus_errors_total")
                log.warning("NATS publish failed: %s", exc)

    async def close(self) -> None:
        for task in (self._pump, self._connecting):
            if task is not None:
                task.cancel()
        if self.nc is not None:
            try:
                await self.nc.drain()
            except Exception:  # noqa: BLE001 - closing anyway
                pass


class BusEdge:
    """Feed a local hub from a game on NATS, re-broadcasting only messages that pass ``BusGuard``.

    ``await edge.start()`` connects (retrying with back-off), requests the snapshot (retrying until the
    origin answers, up to ``timeout`` seconds in all), builds the hub from its Hello and subscribes to
    the stream.

    Args:
        url: ``nats://host:4222``.
        game_id: the game to fan out.
        timeout: how long to wait for NATS and the origin's snapshot.
        options: NATS auth / TLS.
        guard: the message checks (default ``BusGuard()``).
        stale_s: /healthz is unhealthy when the last frame is older than this.
    Raises (start):
        DataSourceError: NATS refused us, or no origin answered in time.
    """

    def __init__(self, url: str, game_id: str, *, timeout: float = 10.0, max_buffer: int = 64 * 1024,
                 options: BusOptions | None = None, guard: BusGuard | None = None, stale_s: float = 3.0):
        self.url, self.game_id, self.timeout, self.max_buffer = url, game_id, timeout, max_buffer
        self.options = options
        self.guard = guard or BusGuard()
        self.link = BusLink(url, stale_s=stale_s)
        self.nc = None
        self.hub: Hub | None = None
        self.origin_policy: dict = {}
        self.received = 0
        self.rejected = 0
        self._pending_stats: pb.Stats | None = None
        self._pending_events: list[pb.Event] = []
        self._pending_roster: list[pb.PlayerProfile] = []

    async def start(self, metrics=None) -> Hub:
        loop = asyncio.get_running_loop()
        deadline = loop.time() + self.timeout
        self.nc = await connect(self.url, self.options, self.link, deadline_s=self.timeout)
        while True:
            try:
                reply = await self.nc.request(subject_for(self.game_id, "snapshot"), b"", timeout=1.0)
                break
            except Exception as exc:  # noqa: BLE001 - no responders / timeout: the origin is not up yet
                if loop.time() > deadline:
                    raise DataSourceError(self.link.health()["bus_url"],
                                          f"no origin answered for game '{self.game_id}': {type(exc).__name__}") \
                        from None
                await asyncio.sleep(0.2)
        hello, snap, t_us, self.origin_policy = decode_snapshot_reply_policy(reply.data)
        try:
            court = get_court(hello.court.name or "basketball")
        except KeyError:
            court = get_court("basketball")
        info = GameInfo(game_id=hello.game_id, court=court, rate_hz=hello.rate_hz or 10.0,
                        is_replay=hello.is_replay, description=f"edge of game '{hello.game_id}' via "
                        f"{self.link.health()['bus_url']}", hello=hello)
        from server.metrics import Metrics

        self.hub = Hub(info, metrics or Metrics(), max_buffer=self.max_buffer)
        if snap.HasField("frame"):
            self.hub.latest = Published(int(snap.frame.frame_id), t_us, snap.frame, snap.frame.SerializeToString())
            self.guard.last_frame_id = int(snap.frame.frame_id)
        if snap.HasField("stats"):
            self.hub.latest_stats = snap.stats
        self.hub.recent.extend(snap.recent_events)
        self.hub.roster.update({int(p.player_id): p for p in snap.roster})
        self.link.frame()
        await self.nc.subscribe(subject_for(self.game_id, "stream"), cb=self._on_msg)
        return self.hub

    async def _on_msg(self, msg) -> None:
        try:
            env = self.guard.check(msg.data)
        except ProtocolError as exc:
            self.rejected += 1
            self.hub.metrics.inc("bus_rejected_total", reason=exc.field.split(".")[0])
            log.warning("refused a bus message: %s", exc.reason)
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
            self.link.frame()
            item = Published(int(env.frame.frame_id), env.capture_time_us, env.frame, env.frame.SerializeToString(),
                             self._pending_stats, self._pending_events[:64], codec.now_us(),
                             roster=self._pending_roster[:self.guard.max_players])
            self._pending_stats, self._pending_events, self._pending_roster = None, [], []
            self.hub.publish(item)

    async def close(self) -> None:
        if self.nc is not None:
            try:
                await self.nc.drain()
            except Exception:  # noqa: BLE001
                pass
