"""Hostile and careless replay clients: freezing speeds, Seek past the end, an evil Origin, --loop pacing.

Every test keeps a well-behaved viewer connected and checks that it is still served at the recording's
10 Hz while (and after) the other client misbehaves. Recordings are written directly (no pacing), so
each test costs about the seconds of playback it measures.
"""

from __future__ import annotations

import asyncio
import time
import urllib.request

import pytest

from proto import courtside_pb2 as pb
from server import codec
from server.client import StreamClient
from server.hub import Published
from server.local import LocalStream
from server.recorder import Recorder
from server.replay import RecordingSource
from server.source import SimulatedSource

pytestmark = pytest.mark.timeout(60)


def write_recording(path, seconds: float = 4.0, rate_hz: float = 10.0, players: int = 4, stats: bool = True) -> None:
    """A recording of a walkers game at ``rate_hz`` (with a Stats message each second when ``stats``)."""
    src = SimulatedSource(players=players, seconds=seconds, backend="walkers", rate_hz=rate_hz)
    with Recorder(path, codec.make_hello(game_id="hostile", rate_hz=rate_hz), index_every=20) as rec:
        for st in src.states():
            frame = codec.encode_frame(st.tracks, st.poses)
            msg = codec.encode_stats({}, st.frame_id) if stats and st.frame_id % int(rate_hz) == 0 else None
            rec.write_published(Published(st.frame_id, 1_000_000 + st.t_capture_us, frame,
                                          frame.SerializeToString(), msg))


async def frames_in(client: StreamClient, seconds: float) -> int:
    """Frames (and Seek snapshots) a viewer receives in ``seconds`` of wall time."""
    n, end = 0, time.monotonic() + seconds
    while (left := end - time.monotonic()) > 0:
        try:
            env = await client.recv(left)
        except (asyncio.TimeoutError, TimeoutError):
            break
        n += env.WhichOneof("payload") in ("frame", "snapshot")
    return n


async def wait_for(client: StreamClient, kind: str, timeout: float = 5.0) -> pb.Envelope:
    end = time.monotonic() + timeout
    while True:
        env = await client.recv(max(0.01, end - time.monotonic()))
        if env.WhichOneof("payload") == kind:
            return env


def http_status(url: str) -> int:
    with urllib.request.urlopen(url, timeout=5) as r:
        return r.status


def serve(path, token: str | None = "ctl", loop: bool = False, **server):
    return LocalStream(RecordingSource(path, loop=loop), server_options={"control_token": token, **server})


def test_freezing_speed_is_refused_and_viewers_keep_10hz(tmp_path):
    path = tmp_path / "r.csrec"
    write_recording(path)

    async def main():
        async with serve(path) as s, StreamClient(s.url) as viewer, StreamClient(s.url) as evil:
            await evil.subscribe(channels=[pb.CHANNEL_EVENTS])  # it reads no frames (and so closes quickly)
            await viewer.next_frame()
            for speed in (1e-30, -5.0, float("nan"), float("inf"), 17.0, 0.01):
                await evil.send(pb.Seek(speed=speed, token="ctl"))
                err = await wait_for(evil, "error")
                assert err.error.field == "seek.speed" and err.error.code == pb.ERROR_CODE_BAD_REQUEST
            assert 13 <= await frames_in(viewer, 1.5) <= 17
            # the slowest allowed speed, then back to 1: the worker is not deaf while it waits
            await evil.send(pb.Seek(speed=1 / 16, token="ctl"))
            await asyncio.sleep(0.3)
            await evil.send(pb.Seek(speed=1.0, token="ctl"))
            await asyncio.sleep(0.15)
            assert 8 <= await frames_in(viewer, 1.0) <= 12
            assert s.runner.alive and s.runner.error is None
    asyncio.run(main())


def test_seek_past_the_end_pauses_and_the_server_stays(tmp_path):
    path = tmp_path / "r.csrec"
    write_recording(path, seconds=3.0)

    async def main():
        async with serve(path) as s, StreamClient(s.url) as viewer, StreamClient(s.url) as ctl:
            await ctl.subscribe(channels=[pb.CHANNEL_EVENTS])
            end = s.hub.info.end_time_us
            await ctl.send(pb.Seek(time_us=end + 10**15, token="ctl"))
            snap = await wait_for(viewer, "snapshot")
            assert snap.capture_time_us == end  # clamped to the last frame
            await asyncio.sleep(0.3)
            assert await frames_in(viewer, 0.5) == 0  # paused at the end, nobody was closed
            assert s.runner.alive
            assert await asyncio.to_thread(http_status, f"{s.http}/healthz") == 200
            await ctl.send(pb.Seek(relative_us=-(10**15), token="ctl"))  # before the start: the first frame
            snap = await wait_for(viewer, "snapshot")
            assert snap.capture_time_us == s.hub.info.start_time_us
            assert 8 <= await frames_in(viewer, 1.0) <= 12
            # and the natural end of playback pauses too
            await ctl.send(pb.Seek(time_us=end - 300_000, token="ctl"))
            assert 3 <= await frames_in(viewer, 1.0) <= 5  # the snapshot and the last 3 frames
            assert s.runner.alive and await frames_in(viewer, 0.5) == 0
    asyncio.run(main())


def test_evil_origin_cannot_seek_and_viewers_keep_10hz(tmp_path):
    path = tmp_path / "r.csrec"
    write_recording(path)

    async def main():
        # no control token: nobody may seek (the documented policy), whatever Origin they come from
        async with serve(path, token=None) as s, StreamClient(s.url) as viewer:
            async with StreamClient(s.url, origin="http://evil.example") as evil:
                await evil.subscribe(channels=[pb.CHANNEL_EVENTS])
                await viewer.next_frame()
                for msg in (pb.Seek(time_us=10**15), pb.Seek(speed=1e-30), pb.Seek(pause=True)):
                    await evil.send(msg)
                    err = await wait_for(evil, "error")
                    assert err.error.code == pb.ERROR_CODE_UNAUTHORIZED and err.error.field == "seek.token"
                assert 13 <= await frames_in(viewer, 1.5) <= 17
        # with an Origin allow-list, the evil page does not even connect
        async with serve(path, origins=["http://good.example"]) as s, StreamClient(s.url) as viewer:
            with pytest.raises(Exception, match="403"):
                async with StreamClient(s.url, origin="http://evil.example"):
                    pass
            assert 8 <= await frames_in(viewer, 1.0) <= 12
    asyncio.run(main())


def test_loop_paces_every_pass_and_stats_survive(tmp_path, caplog):
    path = tmp_path / "r.csrec"
    write_recording(path, seconds=1.0, stats=False)  # 10 frames a pass; the live stats engine computes them

    async def main():
        async with serve(path, loop=True) as s, StreamClient(s.url) as viewer:
            await viewer.next_frame()
            t0 = time.monotonic()
            times, stats = [], 0
            while time.monotonic() - t0 < 3.0:
                env = await viewer.recv(2)
                if env.WhichOneof("payload") == "frame":
                    times.append(time.monotonic() - t0)
                stats += env.WhichOneof("payload") == "stats"
            rates = [sum(1 for t in times if k <= t < k + 1) for k in range(3)]
            assert all(9 <= r <= 11 for r in rates), rates  # 10 Hz in each of 3 passes
            assert 29 <= len(times) <= 31
            assert stats >= 2 and s.runner.alive and s.runner.error is None
    asyncio.run(main())
    assert not [r for r in caplog.records if "stats engine failed" in r.getMessage()]


def test_a_seek_while_paused_shows_the_target_frame_and_stays_paused(tmp_path):
    path = tmp_path / "r.csrec"
    write_recording(path, seconds=3.0)

    async def main():
        async with serve(path) as s, StreamClient(s.url) as viewer, StreamClient(s.url) as ctl:
            await ctl.subscribe(channels=[pb.CHANNEL_EVENTS])
            await viewer.next_frame()  # read up to now: a frame sent before the viewer joined or after is not queued
            await ctl.send(pb.Seek(pause=True, token="ctl"))
            await asyncio.sleep(0.3)
            assert await frames_in(viewer, 0.4) == 0
            target = s.hub.info.start_time_us + 1_500_000
            await ctl.send(pb.Seek(time_us=target, token="ctl"))
            snap = await wait_for(viewer, "snapshot")
            assert snap.capture_time_us == target  # the frame the viewer scrubbed to, at once
            assert await frames_in(viewer, 0.5) == 0  # and still paused
            await ctl.send(pb.Seek(resume=True, token="ctl"))
            assert 3 <= await frames_in(viewer, 0.5) <= 7
    asyncio.run(main())
