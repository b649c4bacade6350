"""The console client built from the Unity client's Core plays a live `courtside serve --source sim`.

Runs when mono is installed and the `serve` command exists; it starts the server on a free port, plays
100 frames through the jitter buffer (unity_client/Tests/Live/LiveClient.cs) and requires its checks to
pass (joints within 5 cm of the server's frames; see the C# file).
"""

from __future__ import annotations

import json
import shutil
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]


def _serve_available() -> str | None:
    if shutil.which("mcs") is None or shutil.which("mono") is None:
        return "mono is not installed (apt-get install mono-mcs mono-runtime; scripts/system-deps.sh does it in CI)"
    try:
        from perception.cli import COMMANDS
    except Exception as exc:  # pragma: no cover - import problems are other tests' business
        return f"perception.cli does not import: {exc}"
    if "serve" not in COMMANDS:
        return "the `courtside serve` command does not exist yet"
    return None


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.mark.skipif(_serve_available() is not None, reason=str(_serve_available()))
def test_live_client_plays_100_frames_within_5cm(unity_build, tmp_path):
    port = _free_port()
    log = open(tmp_path / "serve.log", "w+")
    server = subprocess.Popen([sys.executable, "-m", "perception.cli", "serve", "--source", "sim", "--port", str(port),
                               "--seconds", "240"], stdout=log, stderr=subprocess.STDOUT, cwd=REPO)
    try:
        deadline = time.monotonic() + 150  # the simulator's start-up takes 15-25 s on a busy 2-core machine
        while time.monotonic() < deadline:
            if server.poll() is not None:
                log.seek(0)
                pytest.fail(f"courtside serve exited with {server.returncode}:\n{log.read()[-3000:]}")
            try:
                with socket.create_connection(("127.0.0.1", port), timeout=0.5):
                    break
            except OSError:
                time.sleep(0.5)
        else:
            pytest.fail("courtside serve did not listen within 150 s")
        proc = subprocess.run(["mono", str(unity_build / "LiveClient.exe"), f"ws://127.0.0.1:{port}/", "100",
                               "200", "100"], capture_output=True, text=True, timeout=130)
    finally:
        server.terminate()
        try:
            server.wait(timeout=20)
        except subprocess.TimeoutExpired:
            server.kill()
        log.close()
    lines = [ln for ln in proc.stdout.splitlines() if ln.startswith("{")]
    assert lines, f"no JSON summary from the live client:\n{proc.stdout[-2000:]}\n{proc.stderr[-2000:]}"
    result = json.loads(lines[-1])
    assert proc.returncode == 0, result["failures"]
    assert result["frames_played"] >= 100
    assert result["max_error_vs_server_motion_m"] <= 0.05
    assert result["max_error_at_frames_m"] <= 0.05
    assert result["interpolated_fraction"] >= 0.9
    assert result["malformed"] == 0
