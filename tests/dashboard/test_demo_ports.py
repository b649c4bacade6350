"""`courtside demo` reports a port already in use with one line naming the option (no traceback)."""

from __future__ import annotations

import socket
import subprocess
import sys

import pytest

from server.commands.demo import port_clash


@pytest.fixture
def busy_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen(1)
        yield s.getsockname()[1]


def test_port_clash_names_the_reason(busy_port):
    assert "in use" in port_clash("127.0.0.1", busy_port)
    assert port_clash("127.0.0.1", 0) is None
    assert "resolve" in port_clash("no-such-host.invalid", 80)


@pytest.mark.parametrize("option", ["--port", "--dashboard-port"])
def test_demo_reports_a_port_clash_in_one_line(busy_port, option):
    other = "--dashboard-port" if option == "--port" else "--port"
    proc = subprocess.run([sys.executable, "-m", "perception.cli", "demo", "--ground-truth", option, str(busy_port),
                           other, "0"], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in proc.stderr, proc.stderr
    assert f"127.0.0.1:{busy_port} ({option})" in lines[0] and "in use" in lines[0]
