"""The multi-process fan-out (server.pool): workers share the port, viewers get the same stream and policy."""

from __future__ import annotations

import asyncio
import os
import urllib.error
import urllib.request

import pytest
from websockets.asyncio.client import connect
from websockets.exceptions import InvalidStatus

from proto import courtside_pb2 as pb
from server import codec
from server.hub import Published
from server.metrics import Metrics
from server.pool import PoolHub, WorkerPool, pack_item, resolve_workers, unpack_item, workers_arg
from server.runner import SourceRunner
from server.source import SimulatedSource


def _get(url: str, token: str | None = None) -> int:
    req = urllib.request.Request(url, headers={"Authorization": f"Bearer {token}"} if token else {})
    try:
        with urllib.request.urlopen(req, timeout=10) as r:
            return r.status
    except urllib.error.HTTPError as e:
        return e.code


def test_resolve_workers_and_argument():
    assert resolve_workers("3") == 3 and resolve_workers(0) == 0
    cores = os.cpu_count() or 1
    assert resolve_workers("auto") == (cores - 1 if cores >= 4 else 0)
    for bad in ("-1", "x", "1000"):
        with pytest.raises(ValueError, match="--stream-workers"):
            resolve_workers(bad)
    import argparse

    with pytest.raises(argparse.ArgumentTypeError):
        workers_arg("many")


def test_item_round_trip_keeps_bytes():
    src = SimulatedSource(players=4, seconds=2, backend="walkers")
    st = next(iter(src.states()))
    f = codec.encode_frame(st.tracks, st.poses)
    ev = pb.Event()
    item = Published(st.frame_id, st.t_capture_us, f, f.SerializeToString(), pb.Stats(frame_id=3), [ev], 123, True,
                     [pb.PlayerProfile(player_id=7)])
    back = unpack_item(pack_item(item))
    assert back.frame_bytes == item.frame_bytes and back.frame == f and back.jump and back.t_ready_us == 123
    assert back.stats.frame_id == 3 and len(back.events) == 1 and back.roster[0].player_id == 7


async def _frames(url: str, n: int) -> list[pb.Envelope]:
    out = []
    async with connect(url, open_timeout=20) as ws:
        while len(out) < n:
            env = codec.unpack(await asyncio.wait_for(ws.recv(), 20))
            out.append(env)
    return out


def test_two_workers_serve_the_stream_with_the_token_policy():
    async def main():
        src = SimulatedSource(players=5, seconds=60, backend="walkers", rate_hz=20)
        hub = PoolHub(src.info, Metrics())
        loop = asyncio.get_running_loop()
        runner = SourceRunner(src, hub, loop)
        pool = WorkerPool(hub, 2, "127.0.0.1", 0, {"token": "sekret", "max_per_address": 64},
                          health=lambda: True)
        await pool.start()
        runner.start()
        try:
            base = f"http://127.0.0.1:{pool.port}"
            assert await asyncio.to_thread(_get, base + "/healthz") == 200
            assert await asyncio.to_thread(_get, base + "/metrics") == 401
            assert await asyncio.to_thread(_get, base + "/metrics", "sekret") == 200
            with pytest.raises(InvalidStatus):
                async with connect(pool.url, open_timeout=20):
                    pass
            runs = await asyncio.gather(*(_frames(pool.url + "?token=sekret", 8) for _ in range(6)))
            for envs in runs:
                kinds = [e.WhichOneof("payload") for e in envs]
                assert kinds[:2] == ["hello", "snapshot"] and kinds.count("frame") >= 4
                ids = [e.frame.frame_id for e in envs if e.WhichOneof("payload") == "frame"]
                assert ids == sorted(ids) and len(envs[2 + kinds[2:].index("frame")].frame.players) == 5
            await asyncio.sleep(1.2)
            assert pool.report_total("frames_total") > 0 and len(pool.pids()) == 2
        finally:
            await asyncio.to_thread(runner.stop)
            await pool.stop()
        assert all(link.proc.returncode is not None for link in pool.links)

    asyncio.run(asyncio.wait_for(main(), 120))


def test_seek_through_a_worker_reaches_the_runner(tmp_path):
    from server.client import StreamClient
    from server.hub import Hub
    from server.local import LocalStream
    from server.recorder import Recorder
    from server.replay import RecordingSource

    path = tmp_path / "game.csrec"

    async def record():
        game = SimulatedSource(players=4, seconds=2.0, backend="walkers", rate_hz=50.0)
        rec = Recorder(path, Hub(game.info).hello)
        async with LocalStream(game, recorder=rec) as s:
            while s.runner.alive:
                await asyncio.sleep(0.05)
        rec.close()

    asyncio.run(record())

    async def main():
        src = RecordingSource(path)
        t0 = src.reader.start_time_us
        hub = PoolHub(src.info, Metrics())
        runner = SourceRunner(src, hub, asyncio.get_running_loop())
        pool = WorkerPool(hub, 2, "127.0.0.1", 0, {"control_token": "ctl"}, control=runner)
        await pool.start()
        runner.start()
        try:
            async with StreamClient(pool.url) as ctl:
                assert ctl.state.hello.is_replay
                await ctl.next_frame()
                await ctl.send(pb.Seek(time_us=t0 + 1_500_000, token="ctl"))
                while True:
                    env = await ctl.recv(10)
                    if env.WhichOneof("payload") == "snapshot":
                        break
                assert abs(env.capture_time_us - (t0 + 1_500_000)) <= 25_000
        finally:
            await asyncio.to_thread(runner.stop)
            await pool.stop()

    asyncio.run(asyncio.wait_for(main(), 120))
