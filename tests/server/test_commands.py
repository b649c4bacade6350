"""The command line: every stream command has --help; demo runs on defaults; serve --bus + edge."""

from __future__ import annotations

import asyncio
import json
import shutil
import socket
import subprocess
import sys
import time

import pytest

from server.client import StreamClient

CLI = [sys.executable, "-m", "perception.cli"]


@pytest.mark.parametrize("cmd", [["serve"], ["replay"], ["edge"], ["demo"], ["bench", "stream"], ["bench", "fanout"],
                                 ["recording", "check"], ["warmup"]])
def test_help(cmd):
    res = subprocess.run(CLI + cmd + ["--help"], capture_output=True, text=True, timeout=60)
    assert res.returncode == 0 and "usage:" in res.stdout and "--json" in res.stdout


def _demo(tmp_path, seconds: str, *extra: str) -> tuple[dict, str]:
    rec = tmp_path / "demo.csrec"
    res = subprocess.run(CLI + ["demo", "--seconds", seconds, "--no-dashboard", "--port", "0", "--json",
                                "--record", str(rec), *extra], capture_output=True, text=True, timeout=180)
    assert res.returncode == 0, res.stderr
    out = json.loads(res.stdout.strip().splitlines()[-1])
    assert "stream     ws://127.0.0.1:" in res.stderr
    return out, str(rec)


def test_demo_runs_on_defaults(tmp_path):
    # the defaults run the simulated sensors through the perception loop
    out, _rec = _demo(tmp_path, "8")
    assert out["frames"] >= 3 and out["game_id"] == "demo" and "perception" in out["source"]


def test_demo_ground_truth(tmp_path):
    out, _rec = _demo(tmp_path, "1.5", "--ground-truth")
    assert out["frames"] >= 5 and out["game_id"] == "demo" and "simulated" in out["source"]


@pytest.mark.slow
def test_demo_recording_replays(tmp_path):
    out, rec = _demo(tmp_path, "3", "--ground-truth")
    res = subprocess.run(CLI + ["replay", rec, "--port", "0", "--speed", "4", "--exit-at-end", "--json"], capture_output=True,
                         text=True, timeout=180)
    assert res.returncode == 0, res.stderr
    assert json.loads(res.stdout.strip().splitlines()[-1])["frames"] == out["frames"]


def _port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _wait_port(port: int, proc, timeout: float = 60) -> None:
    deadline = time.monotonic() + timeout
    while True:
        try:
            socket.create_connection(("127.0.0.1", port), 0.2).close()
            return
        except OSError:
            if proc.poll() is not None or time.monotonic() > deadline:
                raise AssertionError(f"port {port} never opened (rc={proc.poll()})") from None
            time.sleep(0.1)


@pytest.mark.slow
@pytest.mark.skipif(shutil.which("nats-server") is None, reason="nats-server is not installed "
                    "(scripts/system-deps.sh installs it)")
def test_serve_bus_and_edge_commands():
    nport, sport, eport = _port(), _port(), _port()
    procs = [subprocess.Popen(["nats-server", "-a", "127.0.0.1", "-p", str(nport)], stdout=subprocess.DEVNULL,
                              stderr=subprocess.DEVNULL)]
    try:
        _wait_port(nport, procs[0])
        bus = f"nats://127.0.0.1:{nport}"
        procs.append(subprocess.Popen(CLI + ["serve", "--port", str(sport), "--bus", bus, "--game", "cli-g",
                                             "--sim-backend", "walkers"], stderr=subprocess.DEVNULL))
        _wait_port(sport, procs[1])
        procs.append(subprocess.Popen(CLI + ["edge", "--bus", bus, "--game", "cli-g", "--port", str(eport)],
                                      stderr=subprocess.DEVNULL))
        _wait_port(eport, procs[2])

        async def main():
            async with StreamClient(f"ws://127.0.0.1:{eport}/") as c:
                assert c.state.hello.game_id == "cli-g"
                frames = [await c.next_frame(10) for _ in range(12)]
            ids = [e.frame.frame_id for e in frames]
            assert ids == list(range(ids[0], ids[0] + 12))

        asyncio.run(main())
    finally:
        for p in reversed(procs):
            p.terminate()
            try:
                p.wait(10)
            except subprocess.TimeoutExpired:
                p.kill()
