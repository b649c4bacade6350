"""The ready array (server.ready): viewers sent to without a look, and every path that takes one out of it.

A frame written after a Close (either side's), to a descriptor closed and reused by another viewer, or with
the wrong filter after a Subscribe, would be a bug; each test drives one such path over loopback.
"""

from __future__ import annotations

import asyncio
import base64
import os
import socket
import struct

import numpy as np
import pytest

from server import codec
from server.app import StreamServer
from server.client import StreamClient
from server.hub import Hub, Published, Subscription
from server.ready import ReadyViewers
from server.sendloop import HAVE_COMPILED
from server.source import SimulatedSource

pytestmark = pytest.mark.skipif(not HAVE_COMPILED, reason="the ready array needs the compiled send loop (numba)")


def _items(n: int) -> tuple[list[Published], object]:
    src = SimulatedSource(players=6, seconds=n / 10 + 1, backend="walkers")
    out = []
    for st in src.states():
        f = codec.encode_frame(st.tracks, st.poses)
        out.append(Published(st.frame_id, st.t_capture_us, f, f.SerializeToString()))
        if len(out) == n:
            break
    return out, src.info


async def _raw_viewer(port: int) -> socket.socket:
    """A WebSocket viewer by hand (so the test sees every byte the server sends, Close included)."""
    s = socket.create_connection(("127.0.0.1", port), timeout=5)
    key = base64.b64encode(os.urandom(16)).decode()
    s.sendall((f"GET / HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n"
               f"Sec-WebSocket-Key: {key}\r\nSec-WebSocket-Version: 13\r\n\r\n").encode())
    s.setblocking(False)
    return s


def _client_frame(opcode: int, payload: bytes) -> bytes:
    mask = os.urandom(4)
    masked = bytes(b ^ mask[i % 4] for i, b in enumerate(payload))
    return bytes([0x80 | opcode, 0x80 | len(payload)]) + mask + masked


async def _read_all(s: socket.socket, seconds: float = 0.5) -> bytes:
    got = bytearray()
    loop = asyncio.get_running_loop()
    end = loop.time() + seconds
    while loop.time() < end:
        try:
            chunk = s.recv(1 << 16)
            if not chunk:
                break
            got += chunk
        except BlockingIOError:
            await asyncio.sleep(0.01)
        except OSError:
            break
    return bytes(got)


def _frames(data: bytes) -> list[tuple[int, bytes]]:
    """(opcode, payload) of each server frame after the HTTP response."""
    i = data.index(b"\r\n\r\n") + 4
    out = []
    while i + 2 <= len(data):
        op, n = data[i] & 0x0F, data[i + 1] & 0x7F
        i += 2
        if n == 126:
            n, i = struct.unpack(">H", data[i:i + 2])[0], i + 2
        elif n == 127:
            n, i = struct.unpack(">Q", data[i:i + 8])[0], i + 8
        out.append((op, data[i:i + n]))
        i += n
    return out


async def _settle(hub: Hub, n: int) -> None:
    for _ in range(200):
        if len(hub.clients) >= n:
            return
        await asyncio.sleep(0.01)
    raise AssertionError("viewers did not connect")


async def _gone(hub: Hub, tries: int) -> bool:
    """Wait up to ``tries`` x 10 ms for every viewer to be gone; whether they are."""
    for _ in range(tries):
        if not hub.clients:
            return True
        await asyncio.sleep(0.01)
    return not hub.clients


async def _served(n_items: int):
    items, info = _items(n_items)
    hub = Hub(info)
    server = StreamServer(hub, "127.0.0.1", 0)
    await server.start()
    return hub, server, items


def _kinds(frames: list[tuple[int, bytes]]) -> list[str]:
    return ["close" if op == 8 else codec.unpack(p).WhichOneof("payload") for op, p in frames]


@pytest.mark.parametrize("who", ["viewer", "server"])
def test_no_frame_after_a_close(who):
    """A viewer's Close, or the server's (bad input), takes the viewer out before the next frame."""
    async def main():
        hub, server, items = await _served(6)
        try:
            s = await _raw_viewer(server.port)
            await _settle(hub, 1)
            for it in items[:2]:
                hub.publish(it)
            assert len(hub._ready) == 1  # the viewer is sent to without a look now
            msg = _client_frame(8, struct.pack(">H", 1000)) if who == "viewer" else _client_frame(1, b"text")
            s.sendall(msg)
            await asyncio.sleep(0.2)
            for it in items[2:]:
                hub.publish(it)
            kinds = _kinds(_frames(await _read_all(s)))
            assert kinds[:2] == ["hello", "snapshot"] and "close" in kinds, kinds
            assert kinds.index("close") == len(kinds) - 1, kinds  # nothing after the Close
            assert kinds.count("frame") == 2, kinds
            s.close()
        finally:
            await server.stop()
    asyncio.run(main())


def test_a_reused_descriptor_gets_each_frame_once():
    """A viewer reset mid-stream: its descriptor, reused by the next viewer, is not in the array twice."""
    async def main():
        hub, server, items = await _served(8)
        try:
            a = await _raw_viewer(server.port)
            await _settle(hub, 1)
            hub.publish(items[0])
            (old,) = hub._ready.clients
            fd_a = old.link[4]
            a.setsockopt(socket.SOL_SOCKET, socket.SO_LINGER, struct.pack("ii", 1, 0))
            a.close()  # a reset: the server's socket is closed and its descriptor free
            await _gone(hub, 100)
            b = await _raw_viewer(server.port)
            await _settle(hub, 1)
            for it in items[1:]:
                hub.publish(it)
            (new,) = hub.clients
            assert new.link[4] == fd_a  # the same descriptor, now another viewer's
            assert len(hub._ready) == 1 and hub._ready.clients[0] is new
            frames = _frames(await _read_all(b))
            kinds = _kinds(frames)
            ids = [codec.unpack(p).frame.frame_id for (op, p), k in zip(frames, kinds, strict=True) if k == "frame"]
            assert kinds[:2] == ["hello", "snapshot"] and ids == [it.frame_id for it in items[1:]], (kinds, ids)
            b.close()
        finally:
            await server.stop()
    asyncio.run(main())


def test_connection_lost_reports_before_the_descriptor_is_reused():
    """Between asyncio's ``connection_lost`` (then the socket's close) and the handler's own cleanup, a frame
    must not reach whatever reuses the descriptor (here a socket pair made in that window)."""
    async def main():
        hub, server, items = await _served(4)
        try:
            a = await _raw_viewer(server.port)
            await _settle(hub, 1)
            hub.publish(items[0])
            (old,) = hub._ready.clients
            fd_a = old.link[4]
            old.conn.transport.abort()
            await asyncio.sleep(0)  # connection_lost runs and the socket closes; the handler has not run yet
            assert old in hub.clients and old.conn.transport.get_extra_info("socket").fileno() == -1
            pair = socket.socketpair()
            mine = next(s for s in pair if s.fileno() == fd_a)  # the lowest free descriptor: the viewer's
            other = pair[1] if mine is pair[0] else pair[0]
            hub.publish(items[1])
            other.setblocking(False)
            with pytest.raises(BlockingIOError):
                other.recv(1 << 16)  # nothing was sent to the descriptor's new owner
            for x in (*pair, a):
                x.close()
        finally:
            await server.stop()
    asyncio.run(main())


def test_a_subscribe_takes_effect_on_the_next_frame():
    """A viewer in the array that subscribes to two players gets only those from then on."""
    async def main():
        hub, server, items = await _served(6)
        try:
            async with StreamClient(f"ws://127.0.0.1:{server.port}/") as c:
                await _settle(hub, 1)
                hub.publish(items[0])
                assert (await c.next_frame()).frame.frame_id == items[0].frame_id and len(hub._ready) == 1
                ids = [p.player_id for p in items[0].frame.players][:2]
                await c.subscribe(players=ids)
                (client,) = hub.clients
                for _ in range(100):
                    if client.sub.players is not None:
                        break
                    await asyncio.sleep(0.01)
                for it in items[1:]:
                    hub.publish(it)
                for it in items[1:]:
                    env = await c.next_frame()
                    assert env.frame == codec.filter_frame(it.frame, frozenset(ids))
                assert not hub._ready.clients
        finally:
            await server.stop()
    asyncio.run(main())


def test_a_subscription_set_between_report_and_handler_takes_effect():
    """A subscription changed with no message in between (the handler may run after a publish has put the
    viewer back in the array) still takes the viewer out."""
    async def main():
        hub, server, items = await _served(3)
        try:
            async with StreamClient(f"ws://127.0.0.1:{server.port}/") as c:
                await _settle(hub, 1)
                hub.publish(items[0])
                await c.next_frame()
                (client,) = hub._ready.clients
                ids = frozenset([p.player_id for p in items[0].frame.players][:1])
                hub.set_subscription(client, Subscription(players=ids))
                hub.publish(items[1])
                env = await c.next_frame()
                assert env.frame == codec.filter_frame(items[1].frame, ids) and not hub._ready.clients
        finally:
            await server.stop()
    asyncio.run(main())


class _Conn:
    watcher = None


class _Client:
    def __init__(self):
        self.conn, self.sent, self.last_frame_us = _Conn(), 0, 0


def test_ready_viewers_keep_descriptors_in_step():
    """Admit, drop from the middle (the last moves into the gap), report, settle; counters brought up to date."""
    r = ReadyViewers()
    cs = [_Client() for _ in range(100)]
    for i, c in enumerate(cs):
        r.admit(c, 1000 + i)
    r.frames, r.last_us = 3, 77
    rng = np.random.default_rng(0)
    gone = set(rng.choice(100, 40, replace=False).tolist())
    for i in sorted(gone)[:20]:
        assert r.drop(cs[i]) and not r.drop(cs[i])
    for i in sorted(gone)[20:]:
        cs[i].conn.watcher(cs[i].conn)  # the connection reports a change
    r.settle()
    kept = [i for i in range(100) if i not in gone]
    assert sorted(r.fds[:len(r)].tolist()) == [1000 + i for i in kept]
    assert all(r.fds[r.pos[c.conn]] == 1000 + cs.index(c) for c in r.clients)
    assert all(cs[i].sent == 3 and cs[i].last_frame_us == 77 and cs[i].conn.watcher is None for i in gone)
    assert all(cs[i].sent == 0 and cs[i].conn.watcher is not None for i in kept)


@pytest.mark.parametrize("prompt", [True, False])
def test_the_server_closes_tcp_once_both_close_frames_are_exchanged(prompt, monkeypatch):
    """RFC 6455 §7.1.1: after the viewer's Close and the server's reply the server closes the TCP connection at
    once (the viewer still holding its end open) with ``COURTSIDE_PROMPT_CLOSE=1``; else websockets half-closes and
    keeps the connection until the viewer's end of stream (the default)."""
    monkeypatch.setattr("server.ready.PROMPT_CLOSE", prompt)

    async def main():
        hub, server, items = await _served(2)
        try:
            s = await _raw_viewer(server.port)
            await _settle(hub, 1)
            hub.publish(items[0])
            s.sendall(_client_frame(8, struct.pack(">H", 1000) + b"bye"))  # the viewer's socket stays open
            gone = await _gone(hub, 50)
            frames = _frames(await _read_all(s, 0.3))
            assert frames[-1] == (8, struct.pack(">H", 1000) + b"bye")  # the Close echoed, last
            assert gone is prompt  # without the prompt close the server waits for the viewer's end of stream
            s.close()
            await _gone(hub, 100)
            assert not hub.clients and not server.per_address
        finally:
            await server.stop()
    asyncio.run(main())


def test_a_server_initiated_close_ends_with_the_viewers_reply(monkeypatch):
    """The server's own Close (a bad message): with the prompt close the viewer's reply completes the
    handshake and the server's handler ends at once, while the viewer's socket is still open."""
    monkeypatch.setattr("server.ready.PROMPT_CLOSE", True)
    async def main():
        hub, server, items = await _served(1)
        try:
            s = await _raw_viewer(server.port)
            await _settle(hub, 1)
            s.sendall(_client_frame(1, b"text"))  # 1003: text is not accepted
            frames = _frames(await _read_all(s, 0.3))
            assert frames[-1][0] == 8 and struct.unpack(">H", frames[-1][1][:2])[0] == 1003
            assert hub.clients  # the server waits for the viewer's reply
            s.sendall(_client_frame(8, frames[-1][1][:2]))
            await _gone(hub, 50)
            assert not hub.clients
            s.close()
        finally:
            await server.stop()
    asyncio.run(main())


@pytest.mark.parametrize("prompt", [True, False])
def test_close_of_a_closed_connection_returns_at_once(prompt, monkeypatch):
    """``close()`` on a connection already closed (the handler's last step) neither waits nor raises."""
    monkeypatch.setattr("server.ready.PROMPT_CLOSE", prompt)
    async def main():
        hub, server, items = await _served(1)
        try:
            s = await _raw_viewer(server.port)
            await _settle(hub, 1)
            (client,) = hub.clients
            conn = client.conn
            s.close()
            await asyncio.wait_for(conn.wait_closed(), 5)
            await asyncio.wait_for(conn.close(), 0.05)
            assert conn.close_code == 1006  # no handshake: the viewer just went away
        finally:
            await server.stop()
    asyncio.run(main())
