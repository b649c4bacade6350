"""wss:// and https:// straight from the server with a self-signed certificate made here (openssl)."""

from __future__ import annotations

import asyncio
import http.client
import json
import os
import shutil
import subprocess
from pathlib import Path

import pytest

from perception.errors import ConfigError, SensorFileError
from server.client import StreamClient
from server.local import LocalStream
from server.source import SimulatedSource
from server.tls import client_context, server_context

OPENSSL = shutil.which("openssl")
NODE = shutil.which("node")
NODE_DIR = Path(__file__).resolve().parents[1] / "node"
pytestmark = [pytest.mark.timeout(60), pytest.mark.skipif(OPENSSL is None, reason="openssl is not installed")]


@pytest.fixture(scope="module")
def cert(tmp_path_factory) -> tuple[Path, Path]:
    d = tmp_path_factory.mktemp("tls")
    subprocess.run([OPENSSL, "req", "-x509", "-newkey", "ec", "-pkeyopt", "ec_paramgen_curve:prime256v1", "-nodes",
                    "-keyout", str(d / "key.pem"), "-out", str(d / "cert.pem"), "-days", "2", "-subj", "/CN=localhost",
                    "-addext", "subjectAltName=DNS:localhost,IP:127.0.0.1"], check=True, capture_output=True, timeout=30)
    return d / "cert.pem", d / "key.pem"


def _https_status(port: int, cafile: Path, path: str) -> int:
    conn = http.client.HTTPSConnection("127.0.0.1", port, timeout=5, context=client_context(cafile))
    try:
        conn.request("GET", path)
        return conn.getresponse().status
    finally:
        conn.close()


def test_wss_python_and_node_clients(cert):
    certfile, keyfile = cert

    async def main():
        src = SimulatedSource(players=4, seconds=60, backend="walkers", rate_hz=50.0, loop=True)
        opts = {"ssl_context": server_context(certfile, keyfile), "token": "t0k"}
        async with LocalStream(src, server_options=opts) as s:
            assert s.url.startswith("wss://")
            async with StreamClient(s.url, token="t0k", ssl=client_context(certfile)) as c:
                assert c.state.hello.game_id == "sim"
                await c.next_frame()
            assert await asyncio.to_thread(_https_status, s.server.port, certfile, "/healthz") == 200
            assert await asyncio.to_thread(_https_status, s.server.port, certfile, "/stats.json") == 401
            with pytest.raises(Exception):  # noqa: B017 - a client that does not trust the certificate
                async with StreamClient(s.url, token="t0k"):
                    pass
            with pytest.raises(Exception):  # noqa: B017 - plain ws:// to a TLS port
                async with StreamClient(s.url.replace("wss://", "ws://"), token="t0k", open_timeout=2):
                    pass
            if NODE is None or not (NODE_DIR / "node_modules" / "ws").exists():
                return None
            env = dict(os.environ, NODE_EXTRA_CA_CERTS=str(certfile))
            proc = await asyncio.create_subprocess_exec(NODE, str(NODE_DIR / "client.mjs"), s.url + "?token=t0k", "10",
                                                        stdout=asyncio.subprocess.PIPE,
                                                        stderr=asyncio.subprocess.PIPE, env=env)
            out, err = await asyncio.wait_for(proc.communicate(), 40)
            assert proc.returncode == 0, err.decode()
            return json.loads(out)

    got = asyncio.run(main())
    if got is None:
        pytest.skip("node or tests/node/node_modules missing: the Node half of the wss:// test did not run")
    assert got["order"][:2] == ["hello", "snapshot"] and len(got["frames"]) == 10


def test_bad_tls_options_name_the_option(tmp_path, cert):
    with pytest.raises(ConfigError, match="--tls-cert"):
        server_context(tmp_path / "missing.pem")
    (tmp_path / "junk.pem").write_text("not a certificate")
    with pytest.raises(SensorFileError, match="junk.pem"):
        server_context(tmp_path / "junk.pem", cert[1])
    with pytest.raises(SensorFileError):
        server_context(cert[0], cert[0])  # a certificate is not its own key
