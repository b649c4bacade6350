"""The bus against forgers and outages: a forged or oversized message never reaches an edge viewer; NATS
down at start and killed mid-stream give clear messages, /healthz unhealthy meanwhile, recovery within 2 s."""

from __future__ import annotations

import asyncio
import http.client
import shutil
import socket
import subprocess
import time

import pytest

from perception.errors import ConfigError, DataSourceError
from proto import courtside_pb2 as pb
from server import codec
from server.bus import BusEdge, BusPublisher, subject_for
from server.busconn import BusOptions
from server.busguard import BusGuard
from server.client import StreamClient
from server.commands.edge import check_privacy
from server.local import LocalStream
from server.source import SimulatedSource

NATS = shutil.which("nats-server")
pytestmark = [pytest.mark.timeout(90),
              pytest.mark.skipif(NATS is None, reason="nats-server is not installed (scripts/system-deps.sh)")]


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class Nats:
    """A nats-server on loopback that a test can stop and start again on the same port."""

    def __init__(self, *extra: str):
        self.port, self.extra, self.proc = _free_port(), extra, None

    @property
    def url(self) -> str:
        return f"nats://127.0.0.1:{self.port}"

    def start(self) -> None:
        self.proc = subprocess.Popen([NATS, "-a", "127.0.0.1", "-p", str(self.port), *self.extra],
                                     stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        deadline = time.monotonic() + 10
        while True:
            try:
                socket.create_connection(("127.0.0.1", self.port), 0.2).close()
                return
            except OSError:
                if time.monotonic() > deadline:
                    raise RuntimeError("nats-server did not start") from None
                time.sleep(0.05)

    def stop(self) -> None:
        if self.proc is not None:
            self.proc.kill()
            self.proc.wait(5)
            self.proc = None


@pytest.fixture()
def nats():
    n = Nats()
    n.start()
    yield n
    n.stop()


def _health(port: int) -> tuple[int, str]:
    conn = http.client.HTTPConnection("127.0.0.1", port, timeout=5)
    try:
        conn.request("GET", "/healthz")
        r = conn.getresponse()
        return r.status, r.read().decode()
    finally:
        conn.close()


def _source(game: str = "g"):
    return SimulatedSource(players=4, seconds=600, backend="walkers", rate_hz=20.0, game_id=game, loop=True)


def test_forged_and_oversized_messages_never_reach_edge_viewers(nats):
    async def main():
        async with LocalStream(_source()) as origin:
            bus = BusPublisher(nats.url, origin.hub)
            await bus.connect()
            origin.runner._publish = bus.publish_threadsafe
            await origin.wait_frames(5)
            edge = BusEdge(nats.url, "g", timeout=5, guard=BusGuard(max_bytes=200_000))  # NATS itself caps at 1 MB
            hub = await edge.start()
            async with LocalStream(None, hub=hub) as es, StreamClient(es.url) as viewer:
                await viewer.next_frame()
                import nats as nats_py

                forger = await nats_py.connect(nats.url)
                subject = subject_for("g", "stream")
                big = pb.Frame(frame_id=10**9)
                for i in range(30_000):
                    big.players.add(player_id=i, position_mm=[0, 0, 0])
                old = pb.Frame(frame_id=1)
                old.players.add(player_id=99, position_mm=[1, 2, 3])
                bad_len = pb.Frame(frame_id=10**9)
                bad_len.players.add(player_id=98, position_mm=[1, 2])
                many = pb.Frame(frame_id=10**9)
                for i in range(65):
                    many.players.add(player_id=1000 + i, position_mm=[0, 0, 0])
                forged = [codec.pack(big), codec.pack(old), codec.pack(bad_len), codec.pack(many), b"\x00garbage",
                          codec.pack(codec.make_hello(game_id="evil")), b"x" * 600_000]
                assert len(forged[0]) > 200_000
                for msg in forged:
                    await forger.publish(subject, msg)
                await forger.flush()
                frames = [await viewer.next_frame() for _ in range(20)]
                await forger.close()
            await edge.close()
            await bus.close()
        ids = [e.frame.frame_id for e in frames]
        assert ids == sorted(ids) and max(ids) < 10**6
        for e in frames:
            assert {p.player_id for p in e.frame.players} <= {1, 2, 3, 4}
        assert edge.rejected == len(forged)
        assert hub.metrics.counter('bus_rejected_total{reason="size"}') == 2  # the 30,000 players and 600 kB
    asyncio.run(main())


def test_guard_restarts_after_an_origin_restart():
    g = BusGuard(restart_after=3)
    frame = pb.Frame(frame_id=100)
    g.check(codec.pack(frame))
    frame.frame_id = 0
    for _ in range(2):
        with pytest.raises(Exception, match="frame_id"):
            g.check(codec.pack(frame))
    assert g.check(codec.pack(frame)).frame.frame_id == 0  # the third in a row is a new start


def test_nats_down_at_start_then_up_and_killed_mid_stream():
    n = Nats()  # not started yet

    async def main():
        t0 = time.monotonic()
        with pytest.raises(DataSourceError, match="cannot connect to NATS"):
            await BusEdge(n.url, "g", timeout=1.0).start()
        assert time.monotonic() - t0 < 3
        async with LocalStream(_source()) as origin:
            bus = BusPublisher(n.url, origin.hub)
            bus.connect_in_background()  # what `serve --bus` does: local viewers are served meanwhile
            origin.server.health_info = bus.link.health
            origin.runner._publish = bus.publish_threadsafe
            async with StreamClient(origin.url) as local:
                await local.next_frame()
            status, body = await asyncio.to_thread(_health, origin.server.port)
            assert status == 503 and '"bus": "connecting"' in body
            n.start()
            t_up = time.monotonic()
            while bus.link.state != "connected":
                assert time.monotonic() - t_up < 2.0, "the origin did not join the bus within 2 s"
                await asyncio.sleep(0.05)
            assert (await asyncio.to_thread(_health, origin.server.port))[0] == 200
            edge = BusEdge(n.url, "g", timeout=5, stale_s=1.0)
            hub = await edge.start()
            async with LocalStream(None, hub=hub, server_options={"health_info": edge.link.health}) as es:
                async with StreamClient(es.url) as viewer:
                    await viewer.next_frame()
                    assert (await asyncio.to_thread(_health, es.server.port))[0] == 200
                    n.stop()  # killed mid-stream
                    await asyncio.sleep(1.5)
                    status, body = await asyncio.to_thread(_health, es.server.port)
                    assert status == 503 and "unhealthy" in body
                    n.start()
                    t_back = time.monotonic()
                    before = edge.received
                    while edge.received <= before:
                        assert time.monotonic() - t_back < 2.0, "no frames at the edge within 2 s of NATS' return"
                        await asyncio.sleep(0.02)
                    await viewer.next_frame()
                    assert (await asyncio.to_thread(_health, es.server.port))[0] == 200
            await edge.close()
            await bus.close()

    try:
        asyncio.run(main())
    finally:
        n.stop()


def test_auth_user_password_and_token():
    n = Nats("--user", "edge", "--pass", "s3cret")
    n.start()

    # nats-server answers bad credentials with -ERR 'Authorization Violation' and closes the socket; when the
    # close overtakes the error line the client sees the reset instead (a refusal all the same)
    refused = "refused|Authorization|reset by peer"

    async def main():
        with pytest.raises(DataSourceError, match=refused):
            await BusEdge(n.url, "g", timeout=2).start()
        with pytest.raises(DataSourceError, match=refused):
            await BusEdge(n.url, "g", timeout=2, options=BusOptions(user="edge", password="wrong")).start()
        async with LocalStream(_source()) as origin:
            bus = BusPublisher(n.url, origin.hub, BusOptions(user="edge", password="s3cret"), private=True)
            await bus.connect()
            origin.runner._publish = bus.publish_threadsafe
            await origin.wait_frames(3)
            edge = BusEdge(n.url, "g", timeout=5, options=BusOptions(user="edge", password="s3cret"))
            await edge.start()
            assert edge.origin_policy == {"private": True}  # an edge must then have its own --token
            with pytest.raises(ConfigError, match="--token"):
                check_privacy(edge.origin_policy, None, "g")
            check_privacy(edge.origin_policy, "edge-token", "g")
            await edge.close()
            await bus.close()
        with pytest.raises(ConfigError, match="give both"):
            BusOptions(user="edge").connect_kwargs()

    try:
        asyncio.run(main())
    finally:
        n.stop()
    t = Nats("--auth", "tok123")
    t.start()
    try:
        async def token():
            with pytest.raises(DataSourceError):
                await BusEdge(t.url, "g", timeout=1.5, options=BusOptions(token="nope")).start()
            from server.busconn import BusLink, connect

            nc = await connect(t.url, BusOptions(token="tok123"), BusLink(t.url), deadline_s=3)
            await nc.close()
        asyncio.run(token())
    finally:
        t.stop()


@pytest.mark.skipif(shutil.which("openssl") is None, reason="openssl is not installed")
def test_tls_to_nats(tmp_path):
    key, cert = tmp_path / "key.pem", tmp_path / "cert.pem"
    subprocess.run(["openssl", "req", "-x509", "-newkey", "ec", "-pkeyopt", "ec_paramgen_curve:prime256v1", "-nodes",
                    "-keyout", str(key), "-out", str(cert), "-days", "2", "-subj", "/CN=localhost",
                    "-addext", "subjectAltName=DNS:localhost,IP:127.0.0.1"], check=True, capture_output=True, timeout=30)
    n = Nats("--tls", "--tlscert", str(cert), "--tlskey", str(key))
    n.start()

    async def main():
        from server.busconn import BusLink, connect

        nc = await connect(n.url, BusOptions(tls_ca=str(cert)), BusLink(n.url), deadline_s=5)
        await nc.publish("x", b"y")
        await nc.flush()
        await nc.close()
        with pytest.raises(DataSourceError):  # a client that does not trust the certificate
            await connect(n.url, BusOptions(), BusLink(n.url), deadline_s=1.5)

    try:
        asyncio.run(main())
    finally:
        n.stop()
