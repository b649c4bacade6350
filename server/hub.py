"""The fan-out hub: latest state, viewers, subscriptions and latest-frame-wins sending.

Runs on the asyncio loop's thread only (the source worker hands it ``Published`` items through
``loop.call_soon_threadsafe``). Sending never awaits: each frame is serialised and framed once per
subscription variant and written to the viewers whose transport write buffer holds at most ``max_buffer``
bytes (``server.fanwrite.fan_out``: the same bytes for every viewer, straight to its socket); a viewer above
it skips this frame (latest-frame-wins: frames are full state, so the next one makes it whole) and the drop
is counted. ``naive=True`` instead awaits ``send`` per viewer in turn (the baseline of ``courtside bench stream``).

Subscriptions: viewers are grouped by what their filter lets through this frame (the filter's ids
present in the frame, and joints on / off), not by the filter itself, so 250 viewers with 250 different
1,000-id filters cost about as much as 250 with none: the number of distinct variants is bounded by the
subsets of the players on court that viewers actually ask for (docs/bench/history/stream.md).

Sequence numbers: one counter for the whole stream, +1 per broadcast message; a viewer sees gaps where
it skipped or decimated frames. Hello, Snapshot, Pong and Error carry the current value.
"""

from __future__ import annotations

import asyncio
import collections
import logging
import math
from collections.abc import Callable
from dataclasses import dataclass, field

import websockets
from websockets.protocol import State

from proto import courtside_pb2 as pb
from server import codec
from server.fanwrite import binary_frame, fan_out, warm, write_broadcast, write_now, write_shared
from server.metrics import Metrics
from server.ready import ReadyViewers, WatchedConnection
from server.sendloop import HAVE_COMPILED
from server.source import GameInfo
from server.splice import FrameSplicer, envelope_head, with_head

__all__ = ["Subscription", "Client", "Published", "Hub", "WRITERS", "write_shared", "write_broadcast", "write_now",
           "binary_frame"]

log = logging.getLogger(__name__)


@dataclass(slots=True)
class Subscription:
    """What one viewer wants (Subscribe message); the default is everything at the full rate."""

    frames: bool = True
    stats: bool = True
    events: bool = True
    players: frozenset[int] | None = None  # None = all
    max_rate_hz: float = 0.0  # 0 = sensor rate
    joints: bool = True
    plain: bool = field(init=False, repr=False, compare=False)  # everything at the full rate (the fan-out's short path)

    def __post_init__(self) -> None:
        self.plain = self.frames and self.joints and self.players is None and not self.max_rate_hz

    @property
    def variant(self) -> tuple[frozenset[int] | None, bool]:
        """Viewers with the same variant share one serialised frame."""
        return self.players, self.joints

    @classmethod
    def from_message(cls, msg: pb.Subscribe) -> Subscription:
        """Build from a Subscribe message.

        Raises:
            ValueError: a value is out of range (the message names the field).
        """
        rate = float(msg.max_rate_hz)
        if not math.isfinite(rate) or rate < 0 or rate > 1000:
            raise ValueError("subscribe.max_rate_hz: must be a number in [0, 1000]")
        if len(msg.player_ids) > 1000:
            raise ValueError("subscribe.player_ids: more than 1000 ids")
        chans = set(msg.channels)
        if any(c not in (pb.CHANNEL_FRAMES, pb.CHANNEL_STATS, pb.CHANNEL_EVENTS) for c in chans):
            raise ValueError("subscribe.channels: unknown channel value")
        every = not chans
        return cls(frames=every or pb.CHANNEL_FRAMES in chans, stats=every or pb.CHANNEL_STATS in chans,
                   events=every or pb.CHANNEL_EVENTS in chans,
                   players=frozenset(msg.player_ids) if len(msg.player_ids) else None,
                   max_rate_hz=rate, joints=not msg.joints_off)


@dataclass(eq=False, slots=True)
class Client:
    """One viewer connection as the hub sees it."""

    conn: object  # websockets ServerConnection (or anything with .transport and .protocol.state)
    address: str
    sub: Subscription = field(default_factory=Subscription)
    control: bool = False  # may send Seek
    last_frame_us: int = -(1 << 62)  # capture time of the last frame sent (for decimation)
    sent: int = 0
    dropped: int = 0
    effective: tuple | None = None  # (subscription, on-court ids, the ids its filter lets through) of the hub
    link: tuple | None = field(default=None, repr=False)  # what the fan-out needs of conn (server.fanwrite.link_of)

    def buffered(self) -> int:
        """Bytes waiting in this connection's transport write buffer."""
        transport = getattr(self.conn, "transport", None)
        return transport.get_write_buffer_size() if transport is not None else 0

    def is_open(self) -> bool:
        protocol = getattr(self.conn, "protocol", None)
        return protocol is None or protocol.state is State.OPEN


@dataclass
class Published:
    """One frame's worth of stream data, prepared by the source worker."""

    frame_id: int
    t_capture_us: int
    frame: pb.Frame
    frame_bytes: bytes  # frame.SerializeToString(), done in the worker
    stats: pb.Stats | None = None
    events: list[pb.Event] = field(default_factory=list)
    t_ready_us: int = 0  # when the worker finished preparing it (for the added-latency metric)
    jump: bool = False  # first frame after a Seek: viewers get a Snapshot holding it instead of a Frame
    roster: list[pb.PlayerProfile] = field(default_factory=list)  # changed roster entries (sent before the frame)
    periods: dict | None = None  # with stats: (player_id, period) -> PlayerStats split (origin server only)


WRITERS = {"shared": write_shared, "broadcast": write_broadcast}


def _clean_fd(c: Client) -> int:
    """The socket descriptor of a viewer that may join the ready array now (a watched, open, plain
    connection with the default subscription and nothing queued), else -1."""
    link = c.link
    if link is None or not c.sub.plain or not isinstance(c.conn, WatchedConnection):
        return -1
    p, t, sock, plain, fd = link
    if (sock is None or not plain or p.state is not State.OPEN or p.expect_continuation_frame or t.is_closing()
            or t.get_write_buffer_size()):
        return -1
    return fd


class Hub:
    """Latest state and every viewer of one game.

    Args:
        info: the game (for Hello).
        metrics: where counters go.
        max_buffer: write-buffer bytes above which a viewer skips a frame.
        recent_events: how many events a Snapshot carries.
        naive: await each viewer's send in turn instead (benchmark baseline only).
        write: the non-blocking writer: "shared" (default, one frame for all), "broadcast"
            (websockets.broadcast) or a callable ``(connections, data)``.
    """

    def __init__(self, info: GameInfo, metrics: Metrics | None = None, *, max_buffer: int = 64 * 1024,
                 recent_events: int = 32, naive: bool = False,
                 write: str | Callable[[list, bytes], None] = "shared"):
        self.metrics = metrics or Metrics()
        for name in ("frames_total", "frames_dropped_total", "messages_sent_total", "bytes_sent_total",
                     "bad_inputs_total", "bad_client_messages_total", "rejected_connections_total",
                     "connections_total", "client_messages_total"):
            self.metrics.inc(name, 0)  # present in /metrics from the start
        self.metrics.set("clients", 0)
        self.max_buffer = max_buffer
        self.naive = naive
        self._write = WRITERS[write] if isinstance(write, str) else write
        if self._write is write_shared:
            warm()  # the compiled send loop loaded before the first frame, not during it
        self.clients: set[Client] = set()
        # viewers a frame goes to without a look (server.ready); the others are checked every frame
        self._ready = ReadyViewers() if self._write is write_shared and HAVE_COMPILED and not naive else None
        self.sequence = 0
        self.latest: Published | None = None
        self._latest_stats: pb.Stats | None = None
        self._heatmaps: dict[int, pb.PlayerStatsMsg] = {}  # the heatmaps of the latest Stats that carried them
        self.latest_stats_us: int | None = None  # capture time of latest_stats
        self.first_capture_us: int | None = None  # capture time of the first frame published
        self.latest_periods: dict | None = None  # the per-period splits that came with latest_stats (or None)
        self.units = "kmh"  # the speed unit chosen for the viewers (serve --units; /stats.json "units")
        self.recent = collections.deque(maxlen=recent_events)
        self.roster: dict[int, pb.PlayerProfile] = {}  # entries changed since Hello (Snapshot.roster)
        self.frames_published = 0
        self._present: frozenset[int] = frozenset()
        self._periods: dict[float, int] = {}  # decimation period per max_rate_hz
        self._naive_task: asyncio.Task | None = None
        self._naive_queue: asyncio.Queue | None = None
        self.set_info(info)

    # -- game description ----------------------------------------------------------------------
    def set_info(self, info: GameInfo) -> None:
        """(Re)build the Hello message (a replay changes it when it opens another file)."""
        self.info = info
        if info.hello is not None:
            self.hello = info.hello
            self.hello_bytes = self.hello.SerializeToString()
            return
        self.hello = codec.make_hello(game_id=info.game_id, court=info.court, rig=info.rig,
                                      profiles=info.profiles, rate_hz=info.rate_hz, is_replay=info.is_replay,
                                      start_time_us=info.start_time_us, end_time_us=info.end_time_us)
        self.hello_bytes = self.hello.SerializeToString()

    @property
    def latest_stats(self) -> pb.Stats | None:
        """The latest Stats message (a late joiner's snapshot gets it, with each player's latest heatmap)."""
        return self._latest_stats

    @latest_stats.setter
    def latest_stats(self, stats: pb.Stats | None) -> None:
        self._latest_stats = stats
        grids = {int(p.player_id): p for p in (stats.players if stats is not None else ()) if len(p.heatmap)}
        if grids:  # a Stats that carries heatmaps carries every player's: it replaces the held ones
            self._heatmaps = grids

    def _stats_with_heatmaps(self) -> pb.Stats:
        """latest_stats with the latest heatmap of each player whose entry carries none (Stats carry the
        grids only every ``heatmap_period_s``: a viewer joining between two would have none until the next)."""
        out = pb.Stats()
        out.CopyFrom(self._latest_stats)
        for p in out.players:
            held = self._heatmaps.get(int(p.player_id))
            if not len(p.heatmap) and held is not None:
                p.heatmap_nx, p.heatmap_ny = held.heatmap_nx, held.heatmap_ny
                p.heatmap.extend(held.heatmap)
        return out

    def hello_message(self) -> bytes:
        return codec.pack_bytes("hello", self.hello_bytes, sequence=self.sequence)

    def snapshot_message(self, sub: Subscription | None = None) -> bytes:
        """Everything a late joiner needs after Hello: latest frame (filtered), stats and recent events."""
        snap = pb.Snapshot()
        t = 0
        if self.latest is not None:
            t = self.latest.t_capture_us
            if sub is None or sub.variant == (None, True):
                snap.frame.ParseFromString(self.latest.frame_bytes)
            else:
                snap.frame.CopyFrom(codec.filter_frame(self.latest.frame, sub.players, joints=sub.joints))
        if self._latest_stats is not None:
            snap.stats.CopyFrom(self._stats_with_heatmaps())
        snap.recent_events.extend(self.recent)
        snap.roster.extend(self.roster.values())
        return codec.pack(snap, sequence=self.sequence, capture_time_us=t)

    # -- viewers -------------------------------------------------------------------------------
    def add(self, client: Client) -> None:
        self.clients.add(client)
        self.metrics.set("clients", len(self.clients))
        self.metrics.inc("connections_total")

    def remove(self, client: Client) -> None:
        self.clients.discard(client)
        if self._ready is not None:
            self._ready.drop(client)
        self.metrics.set("clients", len(self.clients))

    def set_subscription(self, client: Client, sub: Subscription) -> None:
        """Change a viewer's subscription (it is checked in Python again from the next frame)."""
        client.sub = sub
        client.last_frame_us = -(1 << 62)
        if self._ready is not None:
            self._ready.drop(client)

    def viewer_count(self) -> int:
        """Viewers connected (a PoolHub counts its workers' viewers)."""
        return len(self.clients)

    # -- publishing ----------------------------------------------------------------------------
    def publish(self, item: Published) -> None:
        """Send one frame (and its stats / events) to every subscribed viewer, never blocking."""
        t0 = codec.now_us()
        self._note(item, t0)
        if self.naive:
            self._publish_naive(item)
            return
        if item.jump:
            if item.stats is not None:
                self.latest_stats, self.latest_stats_us = item.stats, item.t_capture_us
            self.recent.clear()
            self.sequence += 1
            self.broadcast_snapshot()
            return
        self.sequence += 1
        if self._ready is not None:
            self._ready.settle()
        self._send_frames(item, self._group(item))
        self._send_side(item)
        self.metrics.observe("fanout", (codec.now_us() - t0) * 1e-6)

    def _note(self, item: Published, t0: int) -> None:
        """Bookkeeping of a published item: latest state, counters, hand-off time, roster."""
        self.latest = item
        if self.first_capture_us is None:
            self.first_capture_us = item.t_capture_us
        self.frames_published += 1
        self.metrics.inc("frames_total")
        if item.t_ready_us:
            self.metrics.observe("handoff", max(0, t0 - item.t_ready_us) * 1e-6)
        if item.roster:
            self._send_roster(item.roster, item.t_capture_us)
        if item.stats is not None:
            self.latest_periods = item.periods

    def _group(self, item: Published) -> dict[tuple, list]:
        """The viewers due this frame, grouped by what their filter lets through (``(players, joints)``).

        Viewers with the default subscription take a short path (no rate or filter checks); a filtered
        viewer's variant is cached while its subscription and the players on court do not change.
        """
        ready = self._ready
        slow = self.clients - ready.members if ready else self.clients  # the viewers checked in Python
        plain = [c for c in slow if c.sub.plain]
        if len(plain) == len(slow):
            return {(None, True): plain} if plain or ready else {}
        variants: dict[tuple, list] = {}
        present = None  # this frame's player ids, computed for the first filtered viewer
        t_us = item.t_capture_us
        for c in slow:
            s = c.sub
            if s.plain:
                continue
            if not s.frames or (s.max_rate_hz > 0 and t_us - c.last_frame_us < self._period(s.max_rate_hz)):
                continue
            if s.players is None:
                key = (None, s.joints)
            else:
                if present is None:
                    present = self._present_ids(item.frame)
                eff = c.effective
                if eff is None or eff[0] is not s or eff[1] is not present:  # cached while both are unchanged
                    shown = s.players & present
                    eff = c.effective = (s, present, (None if shown == present else shown, s.joints))
                key = eff[2]  # a filter that keeps everyone on court is no filter
            if key[0] is None and key[1]:
                plain.append(c)
            else:
                variants.setdefault(key, []).append(c)
        if plain or ready:
            variants[(None, True)] = plain
        return variants

    def _period(self, rate_hz: float) -> int:
        """Decimation period (us) of a ``max_rate_hz``: half a source frame early, so 5 Hz of 10 Hz is every 2nd."""
        p = self._periods.get(rate_hz)
        if p is None:
            p = self._periods[rate_hz] = int(1e6 / rate_hz) - int(0.5e6 / max(self.info.rate_hz, 1))
        return p

    def _send_frames(self, item: Published, variants: dict[tuple, list]) -> None:
        """One message per variant, written to its viewers; those over ``max_buffer`` skip it (counted)."""
        splicer = None
        head = envelope_head("frame", sequence=self.sequence, capture_time_us=item.t_capture_us)
        sent = sent_bytes = dropped = 0
        for (players, joints), clients in variants.items():
            if players is None and joints:
                payload = item.frame_bytes
            else:
                splicer = splicer or FrameSplicer(item.frame)
                payload = splicer.bytes(players, joints)
            data = with_head(head, payload)
            n, d = self._fan(clients, data, item.t_capture_us)
            if players is None and joints and self._ready is not None:
                n += self._fan_ready(clients, data, item.t_capture_us)
            sent, dropped, sent_bytes = sent + n, dropped + d, sent_bytes + len(data) * n
        if sent:
            self.metrics.inc("messages_sent_total", sent)
            self.metrics.inc("bytes_sent_total", sent_bytes)
        if dropped:
            self.metrics.inc("frames_dropped_total", dropped)

    def _fan(self, clients: list[Client], data: bytes, t_us: int) -> tuple[int, int]:
        """Write one frame message to ``clients`` below the buffer limit: ``(sent, dropped)``."""
        if self._write is write_shared:
            return fan_out(clients, data, self.max_buffer, t_us)
        due, dropped = [], 0
        for c in clients:
            if c.buffered() > self.max_buffer:
                c.dropped += 1
                dropped += 1
                continue
            c.last_frame_us = t_us
            c.sent += 1
            due.append(c.conn)
        if due:
            self._write(due, data)
        return len(due), dropped

    def _fan_ready(self, checked: list[Client], data: bytes, t_us: int) -> int:
        """``data`` to the ready viewers, then admit those of ``checked`` (plain viewers just written to in
        Python) that are clean now: how many ready viewers were sent to."""
        ready = self._ready
        n = ready.send(binary_frame(data), t_us)
        for c in checked:
            fd = _clean_fd(c)
            if fd >= 0:
                ready.admit(c, fd)
        return n

    def _send_side(self, item: Published) -> None:
        """The item's Stats (latest wins) and events (always sent)."""
        if item.stats is not None:
            self.latest_stats, self.latest_stats_us = item.stats, item.t_capture_us
            self._send_channel("stats", item.stats.SerializeToString(), item.t_capture_us, lambda s: s.stats,
                               latest_wins=True)  # the next Stats replaces it; events always go
        for ev in item.events:
            self.recent.append(ev)
            self._send_channel("event", ev.SerializeToString(), item.t_capture_us, lambda s: s.events)

    def _present_ids(self, frame: pb.Frame) -> frozenset[int]:
        """The frame's player ids; the same object as last frame's while they do not change."""
        ids = frozenset(p.player_id for p in frame.players)
        if ids != self._present:
            self._present = ids
        return self._present

    def _send_channel(self, name: str, payload: bytes, t_us: int, wants, latest_wins: bool = False) -> None:
        conns = [c.conn for c in self.clients if wants(c.sub) and not (latest_wins and c.buffered() > self.max_buffer)]
        if not conns:
            return
        self.sequence += 1
        data = codec.pack_bytes(name, payload, sequence=self.sequence, capture_time_us=t_us)
        self._write(conns, data)
        self.metrics.inc("messages_sent_total", len(conns))

    def _send_roster(self, entries: list[pb.PlayerProfile], t_us: int) -> None:
        """Remember changed roster entries (for Snapshots) and send them to every viewer, unfiltered."""
        for p in entries:
            self.roster[int(p.player_id)] = p
        conns = [c.conn for c in self.clients]
        if self.naive or not conns:
            return
        self.sequence += 1
        data = codec.pack(pb.Roster(players=entries), sequence=self.sequence, capture_time_us=t_us)
        self._write(conns, data)
        self.metrics.inc("messages_sent_total", len(conns))

    def broadcast_snapshot(self) -> None:
        """Send a fresh Snapshot to every viewer (after a Seek jumped the replay)."""
        for c in list(self.clients):
            self._write([c.conn], self.snapshot_message(c.sub))

    def _publish_naive(self, item: Published) -> None:
        self.sequence += 1
        data = codec.pack_bytes("frame", item.frame_bytes, sequence=self.sequence, capture_time_us=item.t_capture_us)
        if self._naive_queue is None:
            self._naive_queue = asyncio.Queue()
            self._naive_task = asyncio.get_running_loop().create_task(self._naive_send())
        self._naive_queue.put_nowait(data)  # unbounded, as a naive server is: a slow round delays the rest

    async def _naive_send(self) -> None:
        while True:
            data = await self._naive_queue.get()
            clients = list(self.clients)
            for c in clients:
                try:
                    await c.conn.send(data)
                    c.sent += 1
                except websockets.ConnectionClosed:
                    pass
            self.metrics.inc("messages_sent_total", len(clients))
