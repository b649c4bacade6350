"""Replay a recording through the server: recorded Hello and times, speed, Seek with the control token."""

from __future__ import annotations

import asyncio

from proto import courtside_pb2 as pb
from server.client import StreamClient
from server.hub import Hub
from server.local import LocalStream
from server.recorder import Recorder
from server.replay import RecordingSource
from server.source import SimulatedSource


def _record(path, seconds: float = 3.0) -> None:
    src = SimulatedSource(players=6, seconds=seconds, backend="walkers", rate_hz=50.0)

    async def main():
        rec = Recorder(path, Hub(src.info).hello)
        async with LocalStream(src, recorder=rec) as s:
            while s.runner.alive:
                await asyncio.sleep(0.05)
        rec.close()

    asyncio.run(main())


def test_replay_with_seek(tmp_path):
    path = tmp_path / "game.csrec"
    _record(path)

    async def main():
        src = RecordingSource(path)
        assert len(src.reader) == 150  # every frame of the 3 s game at 50 Hz
        t0, t1 = src.reader.start_time_us, src.reader.end_time_us
        async with LocalStream(src, speed=1.0, server_options={"control_token": "ctl"}) as s:
            async with StreamClient(s.url) as viewer, StreamClient(s.url) as ctl:
                h = viewer.state.hello
                assert h.is_replay and h.start_time_us == t0 and h.end_time_us == t1
                first = await viewer.next_frame()
                assert t0 <= first.capture_time_us <= t1
                # without the token a Seek is refused and that connection closed
                await viewer.send(pb.Seek(time_us=t0 + 2_500_000))
                while not viewer.state.errors:
                    await viewer.recv(5)
                assert viewer.state.errors[0].code == pb.ERROR_CODE_UNAUTHORIZED
                # with it, the replay jumps: a Snapshot, then frames from the new position
                await ctl.send(pb.Seek(time_us=t0 + 2_500_000, token="ctl"))
                while True:
                    env = await ctl.recv(5)
                    if env.WhichOneof("payload") == "snapshot":
                        break
                assert abs(env.capture_time_us - (t0 + 2_500_000)) <= 25_000  # the snapshot holds the new frame
                assert env.snapshot.frame.frame_id > first.frame.frame_id
                env = await ctl.next_frame()
                assert env.capture_time_us >= t0 + 2_450_000
                await ctl.send(pb.Seek(relative_us=-2_000_000, speed=4.0, token="ctl"))
                while (await ctl.recv(5)).WhichOneof("payload") != "snapshot":
                    pass
                env = await ctl.next_frame()
                assert env.capture_time_us < t0 + 1_500_000
    asyncio.run(main())
