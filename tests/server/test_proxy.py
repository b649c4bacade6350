"""The documented reverse proxy (docs/proxy/nginx.conf) in front of the server: the WebSocket upgrade
passes, the client address comes from X-Forwarded-For only through the trusted proxy, per-address limits
hold behind it, and a client cannot spoof its address."""

from __future__ import annotations

import asyncio
import http.client
import shutil
import socket
import subprocess
import time
from pathlib import Path

import pytest
from websockets.asyncio.client import connect

from server.local import LocalStream
from server.source import SimulatedSource

NGINX = shutil.which("nginx")
CONF = Path(__file__).resolve().parents[2] / "docs" / "proxy" / "nginx.conf"
pytestmark = [pytest.mark.timeout(60),
              pytest.mark.skipif(NGINX is None, reason="nginx is not installed (scripts/system-deps.sh: nginx-light)")]


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture()
def proxy(tmp_path):
    """Start nginx with the documented config pointed at a port the test serves on; yields (proxy, upstream)."""
    front, back = _free_port(), _free_port()
    text = CONF.read_text()
    for old, new in (("listen 127.0.0.1:8080;", f"listen 127.0.0.1:{front};"),
                     ("server 127.0.0.1:8765;", f"server 127.0.0.1:{back};"),
                     ("pid /run/courtside-nginx.pid;", f"pid {tmp_path}/nginx.pid;"),
                     ("error_log /var/log/nginx/courtside-error.log;", f"error_log {tmp_path}/error.log;")):
        assert old in text, old
        text = text.replace(old, new)
    conf = tmp_path / "nginx.conf"
    conf.write_text(text)
    proc = subprocess.Popen([NGINX, "-p", str(tmp_path), "-c", str(conf), "-g", "daemon off;"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    deadline = time.monotonic() + 10
    while True:
        try:
            socket.create_connection(("127.0.0.1", front), 0.2).close()
            break
        except OSError:
            if proc.poll() is not None or time.monotonic() > deadline:
                proc.kill()
                pytest.fail(f"nginx did not start: {proc.stderr.read().decode()[-500:]}")
            time.sleep(0.05)
    yield front, back
    proc.terminate()
    proc.wait(10)


async def _viewer(port: int, source_ip: str, headers: dict | None = None):
    """A raw WebSocket client from ``source_ip`` (any 127.x address is loopback); returns it after Hello."""
    ws = await connect(f"ws://127.0.0.1:{port}/", compression=None, open_timeout=5, local_addr=(source_ip, 0),
                       additional_headers=headers)
    await ws.recv()
    return ws


def _get(port: int, method: str, path: str) -> int:
    conn = http.client.HTTPConnection("127.0.0.1", port, timeout=5)
    try:
        conn.request(method, path)
        return conn.getresponse().status
    finally:
        conn.close()


def test_nginx_proxy_forwards_the_viewer_address(proxy):
    front, back = proxy

    async def main():
        src = SimulatedSource(players=3, seconds=60, backend="walkers", rate_hz=20.0, loop=True)
        opts = {"trusted_proxies": ["127.0.0.1"], "max_per_address": 2, "token": "t"}
        async with LocalStream(src, port=back, server_options=opts) as s:
            assert await asyncio.to_thread(_get, front, "GET", "/healthz") == 200
            assert await asyncio.to_thread(_get, front, "GET", "/stats.json") == 401
            assert await asyncio.to_thread(_get, front, "POST", "/healthz?token=t") == 405
            spoof = {"X-Forwarded-For": "203.0.113.9"}  # a client's own header: nginx appends the real address
            a = [await _viewer(front, "127.0.0.2", {**spoof, "Authorization": "Bearer t"}) for _ in range(2)]
            assert set(s.server.per_address) == {"127.0.0.2"}
            with pytest.raises(Exception, match="429"):  # the third from the same viewer address
                await _viewer(front, "127.0.0.2", {"Authorization": "Bearer t"})
            b = await _viewer(front, "127.0.0.3", {"Authorization": "Bearer t"})  # another viewer still gets in
            assert dict(s.server.per_address) == {"127.0.0.2": 2, "127.0.0.3": 1}
            # straight to the server (not through the trusted proxy) the header is ignored
            c = await _viewer(back, "127.0.0.4", {"X-Forwarded-For": "127.0.0.3", "Authorization": "Bearer t"})
            assert s.server.per_address["127.0.0.4"] == 1 and s.server.per_address["127.0.0.3"] == 1
            for ws in (*a, b, c):
                await ws.close()
    asyncio.run(main())
