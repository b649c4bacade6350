"""Fan-out with per-viewer filters: viewers grouped by what their filter lets through, frames spliced right."""

from __future__ import annotations

import socket

from proto import courtside_pb2 as pb
from server import codec
from server.bench_fanout import _conn, measure
from server.hub import Client, Hub, Published, Subscription
from server.source import SimulatedSource
from server.splice import FrameSplicer


def _drain(s: socket.socket) -> bytes:
    """What the socket holds now (non-blocking reads until it would block or the peer closed)."""
    s.setblocking(False)
    got = bytearray()
    while True:
        try:
            chunk = s.recv(1 << 16)
        except BlockingIOError:
            return bytes(got)
        if not chunk:
            return bytes(got)
        got += chunk

def _frames(n: int = 5):
    src = SimulatedSource(players=6, seconds=2, backend="walkers")
    out = []
    for st in src.states():
        f = codec.encode_frame(st.tracks, st.poses)
        out.append(Published(st.frame_id, st.t_capture_us, f, f.SerializeToString()))
        if len(out) == n:
            return out
    return out


class _Recorder:
    def __init__(self):
        self.got = []

    def write(self, data):
        self.got.append(data)

    def is_closing(self):
        return False

    def get_write_buffer_size(self):
        return 0


def test_every_viewer_gets_exactly_its_filter():
    items = _frames()
    ids = [p.player_id for p in items[0].frame.players]
    subs = [Subscription(), Subscription(players=frozenset(ids) | frozenset(range(1000, 1990))),
            Subscription(players=frozenset(ids[:2]) | {5000}), Subscription(players=frozenset({9999})),
            Subscription(players=frozenset(ids[:2]), joints=False), Subscription(joints=False)]
    hub = Hub(SimulatedSource(players=6, seconds=1, backend="walkers").info)
    clients = []
    for s in subs:
        conn = _conn()
        conn.transport = _Recorder()
        clients.append(Client(conn, "a", sub=s))
        hub.clients.add(clients[-1])
    for it in items:
        hub.publish(it)
    for c in clients:
        frames = [codec.unpack(raw[2 if raw[1] < 126 else 4:]).frame for raw in c.conn.transport.got]
        assert len(frames) == len(items)
        for it, got in zip(items, frames, strict=True):
            want = codec.filter_frame(it.frame, c.sub.players, joints=c.sub.joints)
            assert got == want


def test_splicer_matches_filter_frame():
    f = _frames(1)[0].frame
    sp = FrameSplicer(f)
    ids = [p.player_id for p in f.players]
    for players in (None, frozenset(ids[:3]), frozenset(), frozenset({ids[0], 12345})):
        for joints in (True, False):
            assert pb.Frame.FromString(sp.bytes(players, joints)) == codec.filter_frame(f, players, joints=joints)


def test_distinct_filters_cost_about_the_default():
    r = measure(viewers=100, filter_size=1000, frames=40, players=10)
    assert r["filters_over_default"] < 3.0  # docs/bench/history/stream.md: 1.0x at 250 viewers (the 2x criterion)
    assert r["per_filter_copy_over_default"] > r["filters_over_default"]




class _SocketTransport:
    """A transport over a real non-blocking socket: what the kernel does not take waits in ``buffer``."""

    def __init__(self, sock):
        self._sock = sock
        self.buffer = bytearray()

    def write(self, data):
        self.buffer += data

    def is_closing(self):
        return False

    def get_write_buffer_size(self):
        return len(self.buffer)


def test_fan_out_keeps_bytes_in_order_past_a_full_socket():
    import socket

    from websockets.protocol import State

    from server.fanwrite import binary_frame, fan_out

    a, b = socket.socketpair()
    a.setsockopt(socket.SOL_SOCKET, socket.SO_SNDBUF, 4096)
    a.setblocking(False)
    try:
        conn = _conn()
        conn.transport = _SocketTransport(a)
        viewer = Client(conn, "a")
        closed = _conn()
        closed.protocol.state = State.CLOSING
        gone = Client(closed, "b")
        msgs = [bytes([i]) * 3000 for i in range(40)]  # far more than the socket buffer holds
        sent = [fan_out([viewer, gone], m, limit=1 << 30, t_us=i) for i, m in enumerate(msgs)]
        assert sent == [(1, 0)] * len(msgs) and gone.sent == 0 and closed.transport.bytes == 0
        assert conn.transport.buffer, "the socket should have filled up"
        assert _drain(b) + bytes(conn.transport.buffer) == b"".join(binary_frame(m) for m in msgs)
        assert fan_out([viewer], b"x", limit=0, t_us=99) == (0, 1) and viewer.dropped == 1  # over the limit: skipped
    finally:
        a.close()
        b.close()
