"""One access policy for every route: tokens on data routes, /healthz open, /metrics token, Host list, methods."""

from __future__ import annotations

import asyncio
import http.client
import logging

import pytest
from websockets.datastructures import Headers

from server.access import AccessPolicy, client_address, default_hosts, redact
from server.client import StreamClient
from server.commands.common import page_routes
from server.local import LocalStream
from server.source import SimulatedSource

pytestmark = pytest.mark.timeout(60)
DATA_ROUTES = ["/", "/viewer", "/stats.json", "/overlay"]


def _request(port: int, method: str, path: str, headers: dict | None = None) -> tuple[int, bytes, dict]:
    conn = http.client.HTTPConnection("127.0.0.1", port, timeout=5)
    try:
        conn.request(method, path, headers=headers or {})
        r = conn.getresponse()
        return r.status, r.read(), dict(r.getheaders())
    finally:
        conn.close()


def _source():
    return SimulatedSource(players=3, backend="walkers", rate_hz=20.0, loop=True)


def test_private_server_guards_every_data_route():
    async def main():
        opts = {"token": "s3cret", "metrics_token": "m3trics", "routes": page_routes}
        async with LocalStream(_source(), server_options=opts) as s:
            await s.wait_frames(2)
            port = s.server.port
            get = lambda *a, **k: asyncio.to_thread(_request, port, *a, **k)  # noqa: E731
            for route in DATA_ROUTES:
                assert (await get("GET", route))[0] == 401, route
                assert (await get("GET", route + "?token=wrong"))[0] == 401, route
                assert (await get("GET", route + "?token=s3cret"))[0] == 200, route
                assert (await get("GET", route, {"Authorization": "Bearer s3cret"}))[0] == 200, route
            assert (await get("GET", "/healthz"))[0] == 200
            assert (await get("GET", "/metrics"))[0] == 401
            assert (await get("GET", "/metrics?token=s3cret"))[0] == 401  # its own token
            assert (await get("GET", "/metrics", {"Authorization": "Bearer m3trics"}))[0] == 200
            assert (await get("GET", "/nothing?token=s3cret"))[0] == 404
            with pytest.raises(Exception, match="401"):
                async with StreamClient(s.url):
                    pass
            async with StreamClient(s.url, token="s3cret") as c:
                await c.next_frame()
            m = s.metrics.render()
            assert 'rejected_connections_total{reason="token"}' in m
    asyncio.run(main())


def test_methods_and_hosts():
    async def main():
        async with LocalStream(_source()) as s:
            port = s.server.port
            get = lambda *a, **k: asyncio.to_thread(_request, port, *a, **k)  # noqa: E731
            for method in ("POST", "PUT", "DELETE", "OPTIONS", "PATCH"):
                status, _body, headers = await get(method, "/healthz")
                assert status == 405 and headers["Allow"] == "GET, HEAD"
            status, body, headers = await get("HEAD", "/")
            assert status == 200 and body == b"" and int(headers["Content-Length"]) > 100
            assert (await get("GET", "/healthz", {"Host": "evil.example"}))[0] == 421  # DNS rebinding
            assert (await get("GET", "/healthz", {"Host": "evil.example:80"}))[0] == 421
            for host in (f"127.0.0.1:{port}", f"localhost:{port}", "localhost", f"[::1]:{port}"):
                assert (await get("GET", "/healthz", {"Host": host}))[0] == 200, host
        async with LocalStream(_source(), server_options={"allowed_hosts": ["game.example"]}) as s:
            port = s.server.port
            assert (await asyncio.to_thread(_request, port, "GET", "/healthz"))[0] == 421
            assert (await asyncio.to_thread(_request, port, "GET", "/healthz", {"Host": "game.example"}))[0] == 200
    asyncio.run(main())


def test_tokens_are_never_logged(caplog):
    async def main():
        async with LocalStream(_source(), server_options={"token": "tok-XYZ-123"}) as s:
            await s.wait_frames(2)
            async with StreamClient(s.url, token="tok-XYZ-123") as c:
                await c.next_frame()
            await asyncio.to_thread(_request, s.server.port, "GET", "/?token=tok-XYZ-123")
            await asyncio.to_thread(_request, s.server.port, "GET", "/ws?token=tok-XYZ-123&x=1")

    caplog.set_level(logging.DEBUG, logger="websockets")  # a command run earlier in this process may have quietened it
    with caplog.at_level(logging.DEBUG):
        asyncio.run(main())
    text = "\n".join(r.getMessage() for r in caplog.records)
    assert "GET" in text  # the websockets debug log did record the requests
    assert "tok-XYZ-123" not in text


def test_policy_units():
    h = Headers
    pol = AccessPolicy(token="t", hosts=default_hosts("127.0.0.1"), trusted_proxies=["10.0.0.0/8"])
    assert pol.check("GET", "/healthz", h([("Host", "127.0.0.1:1")])) is None
    assert pol.check("GET", "/3d", h([("Host", "localhost")])).status == 401  # any new page is guarded too
    assert pol.check("GET", "/3d?token=t", h([("Host", "localhost")])) is None
    assert pol.check("GET", "/static/js/main.js", h([("Host", "localhost")])) is None  # code, no game data
    assert pol.check("GET", "/stats.json", h([("Host", "localhost")])).status == 401
    assert pol.check("GET", "/staticx", h([("Host", "localhost")])).status == 401
    assert pol.check("BREW", "/", h()).status == 405
    assert default_hosts("0.0.0.0") is None and "localhost" in default_hosts("::1")
    trusted = pol.is_trusted
    assert client_address("10.0.0.5", ["203.0.113.7, 10.0.0.9"], trusted) == "203.0.113.7"
    assert client_address("10.0.0.5", ["198.51.100.1, 203.0.113.7"], trusted) == "203.0.113.7"  # right-most
    assert client_address("192.0.2.1", ["203.0.113.7"], trusted) == "192.0.2.1"  # not a proxy: ignored
    assert client_address("10.0.0.5", ["not-an-ip"], trusted) == "10.0.0.5"
    assert client_address("10.0.0.5", [], trusted) == "10.0.0.5"
    assert redact("GET /ws?token=abc&x=1 HTTP/1.1") == "GET /ws?token=***&x=1 HTTP/1.1"
    assert redact("Authorization: Bearer abc.def") == "Authorization: Bearer ***"
