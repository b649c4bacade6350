"""NATS scale-out with a real nats-server on loopback: origin publishes once, edges fan out."""

from __future__ import annotations

import asyncio
import shutil
import socket
import subprocess
import time

import numpy as np
import pytest

from server import codec
from server.bus import BusEdge, BusPublisher, decode_snapshot_reply, encode_snapshot_reply, subject_for
from server.client import StreamClient
from server.hub import Hub
from server.local import LocalStream
from server.source import SimulatedSource

NATS = shutil.which("nats-server")


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture()
def nats_url():
    if NATS is None:
        pytest.skip("nats-server is not installed (scripts/system-deps.sh installs it; apt-get install nats-server)")
    port = _free_port()
    proc = subprocess.Popen([NATS, "-a", "127.0.0.1", "-p", str(port)], stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 10
    while True:
        try:
            socket.create_connection(("127.0.0.1", port), 0.2).close()
            break
        except OSError:
            if time.monotonic() > deadline or proc.poll() is not None:
                proc.kill()
                pytest.fail("nats-server did not start")
            time.sleep(0.05)
    yield f"nats://127.0.0.1:{port}"
    proc.terminate()
    proc.wait(5)


def test_subject_names_are_safe():
    assert subject_for("game 1.a*", "stream") == "courtside.game_1_a_.stream"


def test_snapshot_reply_round_trip():
    src = SimulatedSource(players=3, seconds=1, backend="walkers")
    hub = Hub(src.info)
    hello, snap, _t = decode_snapshot_reply(encode_snapshot_reply(hub))
    assert hello.game_id == "sim" and len(hello.roster) == 3 and not snap.HasField("frame")


def test_origin_to_late_edge_via_nats(nats_url):
    async def main():
        src = SimulatedSource(players=6, seconds=60, backend="walkers", rate_hz=50.0, game_id="g-7")
        async with LocalStream(src) as origin:
            bus = BusPublisher(nats_url, origin.hub)
            await bus.connect()
            origin.runner._publish = bus.publish_threadsafe  # what `serve --bus` wires
            await origin.wait_frames(20)  # the edge joins late
            edge = BusEdge(nats_url, "g-7", timeout=5)
            hub = await edge.start()
            assert hub.latest is not None  # the late edge starts from the origin's snapshot
            async with LocalStream(None, hub=hub) as edge_server:
                async with StreamClient(edge_server.url) as viewer, StreamClient(origin.url) as direct:
                    assert viewer.state.hello.game_id == "g-7" and len(viewer.state.hello.roster) == 6
                    assert viewer.state.snapshot.HasField("frame")
                    frames = [await viewer.next_frame() for _ in range(30)]
                    ids = [e.frame.frame_id for e in frames]
                    assert ids == list(range(ids[0], ids[0] + 30))
                    # the same frame through the edge and straight from the origin
                    want = frames[-1].frame.frame_id
                    while True:
                        env = await direct.next_frame()
                        if env.frame.frame_id >= want:
                            break
                    assert env.frame.frame_id == want
                    a, b = codec.decode_frame(frames[-1].frame), codec.decode_frame(env.frame)
                    assert np.array_equal(a.joints, b.joints, equal_nan=True)
                    assert frames[-1].capture_time_us == env.capture_time_us
            await edge.close()
            await bus.close()
            assert bus.published >= 30 and edge.received >= 30
    asyncio.run(main())
