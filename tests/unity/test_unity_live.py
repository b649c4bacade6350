"""The console client built from the Unity client's Core plays a live `courtside serve --source sim`.

Runs when mono is installed and the `serve` command exists; it starts the server on a free port, plays
100 frames through the jitter buffer (unity_client/Tests/Live/LiveClient.cs) and requires its checks to
pass (joints within 5 cm of the server's frames; see the C# file). Then the same server is frozen with
SIGSTOP: the client's receive watchdog must report Stalled within 1 s and, once the server is let go
(SIGCONT), play frames again on a new connection (unity_client/Tests/Hang/HangWatch.cs).
"""

from __future__ import annotations

import json
import os
import shutil
import signal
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


@pytest.fixture(scope="module")
def live_server(tmp_path_factory):
    """One `courtside serve --source sim` on a free port for this module's tests: (process, url)."""
    reason = _serve_available()
    if reason is not None:
        pytest.skip(reason)
    port = _free_port()
    log = open(tmp_path_factory.mktemp("serve") / "serve.log", "w+")
    server = subprocess.Popen([sys.executable, "-m", "perception.cli", "serve", "--source", "sim", "--port", str(port),
                               "--seconds", "300"], stdout=log, stderr=subprocess.STDOUT, cwd=REPO)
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
        yield server, f"ws://127.0.0.1:{port}/"
    finally:
        os.kill(server.pid, signal.SIGCONT)
        server.terminate()
        try:
            server.wait(timeout=20)
        except subprocess.TimeoutExpired:
            server.kill()
        log.close()


def test_live_client_plays_100_frames_within_5cm(unity_build, live_server):
    _, url = live_server
    proc = subprocess.run(["mono", str(unity_build / "LiveClient.exe"), url, "100", "200", "100"],
                          capture_output=True, text=True, timeout=130)
    lines = [ln for ln in proc.stdout.splitlines() if ln.startswith("{")]
    assert lines, f"no JSON summary from the live client:\n{proc.stdout[-2000:]}\n{proc.stderr[-2000:]}"
    result = json.loads(lines[-1])
    assert proc.returncode == 0, result["failures"]
    assert result["frames_played"] >= 100
    assert result["max_error_vs_server_motion_m"] <= 0.05
    assert result["max_error_at_frames_m"] <= 0.05
    assert result["interpolated_fraction"] >= 0.9
    assert result["malformed"] == 0


def test_watchdog_sees_a_sigstopped_server_within_1s_and_reconnects(unity_build, live_server):
    server, url = live_server
    proc = subprocess.Popen(["mono", str(unity_build / "HangWatch.exe"), url, "60"], stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True, bufsize=1)
    lines: list[str] = []
    stopped_at = detected_after = None
    try:
        deadline = time.monotonic() + 70
        for line in proc.stdout:  # the client prints PLAYING, then STALLED lines, then JSON
            lines.append(line.strip())
            if line.startswith("PLAYING") and stopped_at is None:
                os.kill(server.pid, signal.SIGSTOP)  # a hung server: the socket stays open, nothing is sent
                stopped_at = time.monotonic()
            elif line.startswith("STALLED") and stopped_at is not None and detected_after is None:
                detected_after = time.monotonic() - stopped_at
                time.sleep(3.0)  # long enough for the watchdog's forced reconnect to hit the frozen server
                os.kill(server.pid, signal.SIGCONT)
            if line.startswith("{") or time.monotonic() > deadline:
                break
        proc.wait(timeout=30)
    finally:
        os.kill(server.pid, signal.SIGCONT)
        if proc.poll() is None:
            proc.kill()
    assert stopped_at is not None, "the client never played 20 frames:\n" + "\n".join(lines[-20:])
    assert detected_after is not None, "no Stalled after SIGSTOP:\n" + "\n".join(lines[-20:])
    print(f"SIGSTOPped server noticed after {detected_after:.3f} s; {lines[-1]}")
    assert detected_after <= 1.0, f"hung server noticed after {detected_after:.2f} s"
    result = json.loads(lines[-1])
    assert proc.returncode == 0, result
    assert result["stall_reconnects"] >= 1 and result["connections"] >= 2, result
    assert result["frames_after_reconnect"] >= 10, result
