"""The WebSocket server end to end on loopback: clients, subscriptions, security, bad input, HTTP."""

from __future__ import annotations

import asyncio
import json
import socket
import urllib.error
import urllib.request

import numpy as np
import pytest
from websockets.asyncio.client import connect
from websockets.exceptions import ConnectionClosed, InvalidStatus

from proto import courtside_pb2 as pb
from server import codec
from server.client import StreamClient
from server.local import LocalStream
from server.source import SimulatedSource


def _source(rate: float = 50.0, players: int = 10, seconds: float = 60.0) -> SimulatedSource:
    return SimulatedSource(players=players, seconds=seconds, backend="walkers", rate_hz=rate)


def _get(url: str) -> tuple[int, str]:
    try:
        with urllib.request.urlopen(url, timeout=5) as r:
            return r.status, r.read().decode()
    except urllib.error.HTTPError as e:
        return e.code, e.read().decode()


async def _closed_code(ws) -> int:
    try:
        while True:
            await asyncio.wait_for(ws.recv(), 5)
    except ConnectionClosed as exc:
        return exc.rcvd.code if exc.rcvd else -1


def test_python_client_gets_hello_snapshot_and_50_frames_matching_server_state():
    async def main():
        async with LocalStream(_source(), keep=True) as s:
            await s.wait_frames(3)
            async with StreamClient(s.url) as c:
                hello, snap = c.state.hello, c.state.snapshot
                assert hello.game_id == "sim" and len(hello.roster) == 10 and hello.rate_hz == 50
                assert len(hello.skeleton.joint_names) == 15 and hello.court.name == "basketball"
                assert snap.HasField("frame") and len(snap.frame.players) == 10
                got = [await c.next_frame() for _ in range(50)]
            ids = [e.frame.frame_id for e in got]
            assert ids == list(range(ids[0], ids[0] + 50))  # nothing skipped for a fast reader
            seqs = [e.sequence for e in got]
            assert all(b > a for a, b in zip(seqs, seqs[1:], strict=False))
            for env in got:  # each frame equals what the server published for that frame id
                item = s.published[env.frame.frame_id]
                assert env.capture_time_us == item.t_capture_us
                mine, theirs = codec.decode_frame(env.frame), codec.decode_frame(item.frame)
                assert np.array_equal(mine.ids, theirs.ids)
                assert np.allclose(mine.joints, theirs.joints) and np.allclose(mine.position, theirs.position)
            lat = [(e.send_time_us - e.capture_time_us) for e in got]
            assert min(lat) >= 0
    asyncio.run(main())


def test_subscription_filters_players_joints_and_rate():
    async def main():
        async with LocalStream(_source()) as s:
            async with StreamClient(s.url) as c:
                await c.subscribe(players=[2, 5], max_rate_hz=10, joints=False, channels=[pb.CHANNEL_FRAMES])
                for _ in range(50):  # unfiltered frames may still be in flight
                    env = await c.next_frame()
                    if sorted(p.player_id for p in env.frame.players) == [2, 5]:
                        break
                frames = [await c.next_frame() for _ in range(8)]
            for env in frames:
                assert sorted(p.player_id for p in env.frame.players) == [2, 5]
                assert all(len(p.joints_mm) == 0 for p in env.frame.players)
            gaps = np.diff([e.frame.frame_id for e in frames])
            spacing = np.diff([e.capture_time_us for e in frames])
            assert gaps.min() >= 2 and spacing.min() >= 89_000  # 50 Hz decimated to 10 Hz (less half a frame)
            assert "stats" not in c.state.counts or c.state.counts["stats"] <= 1
    asyncio.run(main())


def test_ping_pong_and_seek_on_live_is_an_error():
    async def main():
        async with LocalStream(_source()) as s:
            async with StreamClient(s.url) as c:
                rtt, offset = await c.ping(nonce=77)
                assert 0 < rtt < 1 and abs(offset) < 0.5
                await c.send(pb.Seek(time_us=1))
                while not c.state.errors:
                    await c.recv(5)
                assert c.state.errors[0].code == pb.ERROR_CODE_NOT_REPLAY
                await c.next_frame()  # still served
    asyncio.run(main())


@pytest.mark.parametrize("bad, code, reason", [
    ("a text message", 1003, "text"),
    (b"\xff\xfe\xfd garbage", 1007, "malformed"),
    (codec.pack(pb.Frame(frame_id=1)), 1008, "server_only"),
    (b"\x00" * 5000, 1009, "too_big"),
])
def test_bad_client_message_closes_only_that_connection(bad, code, reason):
    async def main():
        async with LocalStream(_source()) as s:
            async with StreamClient(s.url) as good:
                async with connect(s.url, compression=None) as ws:
                    await ws.send(bad)
                    assert await _closed_code(ws) == code
                for _ in range(5):
                    await good.next_frame()
            await asyncio.sleep(0.05)
            assert s.metrics.counter("bad_client_messages_total", reason=reason) == 1
            assert (await asyncio.to_thread(_get, s.http + "/healthz"))[0] == 200
    asyncio.run(main())


def test_token_origin_and_per_address_limits():
    async def main():
        opts = {"token": "s3cret", "origins": ["https://ok.example"], "max_per_address": 2}
        async with LocalStream(_source(), server_options=opts) as s:
            with pytest.raises(InvalidStatus) as e:
                await connect(s.url, open_timeout=5)
            assert e.value.response.status_code == 401
            with pytest.raises(InvalidStatus) as e:
                await connect(s.url + "?token=wrong", open_timeout=5)
            assert e.value.response.status_code == 401
            with pytest.raises(InvalidStatus) as e:
                await connect(s.url + "?token=s3cret", origin="https://evil.example", open_timeout=5)
            assert e.value.response.status_code == 403
            a = await StreamClient(s.url, token="s3cret", origin="https://ok.example").connect()
            b = await StreamClient(s.url + "?token=s3cret").connect()
            with pytest.raises(InvalidStatus) as e:
                await connect(s.url + "?token=s3cret", open_timeout=5)
            assert e.value.response.status_code == 429
            await a.next_frame()
            await b.next_frame()
            await a.close()
            await b.close()
            assert s.metrics.counter("rejected_connections_total", reason="token") == 2
    asyncio.run(main())


def test_http_healthz_metrics_and_404():
    async def main():
        async with LocalStream(_source()) as s:
            await s.wait_frames(5)
            async with StreamClient(s.url) as c:
                await c.next_frame()
                status, body = await asyncio.to_thread(_get, s.http + "/healthz")
                assert status == 200 and json.loads(body)["clients"] == 1
                status, text = await asyncio.to_thread(_get, s.http + "/metrics")
                assert status == 200
                for name in ("courtside_clients 1", "courtside_frames_total", "courtside_frames_dropped_total",
                             'courtside_stage_latency_seconds_bucket{stage="encode"', "courtside_bad_inputs_total"):
                    assert name in text, name
                assert (await asyncio.to_thread(_get, s.http + "/nope"))[0] == 404
    asyncio.run(main())


def test_client_that_stops_reading_skips_frames_and_others_are_served():
    async def main():
        src = _source(rate=100.0, players=23)
        async with LocalStream(src, hub_options={"max_buffer": 16 * 1024}) as s:
            stalled = await StreamClient(s.url).connect()
            stalled.ws.transport.get_extra_info("socket").setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)
            stalled.ws.transport.pause_reading()  # stops reading: its socket and our write buffer fill up
            await s.wait_frames(s.hub.frames_published + 2)
            slow = next(c for c in s.hub.clients if c.conn.remote_address[1] == stalled.ws.local_address[1])
            slow.conn.transport.get_extra_info("socket").setsockopt(socket.SOL_SOCKET, socket.SO_SNDBUF, 4096)
            async with StreamClient(s.url) as good:
                first = (await good.next_frame()).frame.frame_id
                frames = [await good.next_frame() for _ in range(150)]
                assert [e.frame.frame_id for e in frames] == list(range(first + 1, first + 151))
            assert slow.dropped > 0 and s.metrics.counter("frames_dropped_total") == slow.dropped
            assert slow.buffered() < 16 * 1024 + 64 * 1024  # bounded (limit + the last message): no queue grows
            stalled.ws.transport.abort()
    asyncio.run(main())


def test_reconnect_after_restart_is_whole_within_two_seconds():
    async def main():
        async with LocalStream(_source()) as s1:
            port = s1.server.port
            c = await StreamClient(s1.url).connect()
            await c.next_frame()
        t0 = asyncio.get_running_loop().time()
        async with LocalStream(_source(), port=port) as s2:
            with pytest.raises(ConnectionClosed):
                while True:  # frames still buffered, then the close
                    await c.recv(2)
            while True:  # a client's reconnect loop
                try:
                    c = await StreamClient(s2.url, open_timeout=1).connect()
                    break
                except OSError:
                    await asyncio.sleep(0.05)
            await c.next_frame()
            whole = asyncio.get_running_loop().time() - t0
            await c.close()
        assert c.state.hello is not None and whole < 2.0
    asyncio.run(main())
