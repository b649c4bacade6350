"""`scripts/perf_split.py`'s wake-up count reads perf's sched:sched_waking lines by waker, window and target."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "scripts"))

import perf_split  # noqa: E402

LINES = """\
100/100 10.000100: comm=python pid=200 prio=120 target_cpu=001
100/101 10.000200: comm=python pid=100 prio=120 target_cpu=000
100/101 10.000300: comm=kworker/0:1 pid=7 prio=120 target_cpu=000
300/300 10.000400: comm=python pid=200 prio=120 target_cpu=001
100/100 9.000000: comm=python pid=200 prio=120 target_cpu=001
100/100 11.500000: comm=python pid=201 prio=120 target_cpu=001
100/100 a bad line
"""


def test_wakeups_count_by_target_inside_the_window(monkeypatch):
    def fake_run(cmd, **kw):
        assert cmd[:2] == ["perf", "script"]
        return subprocess.CompletedProcess(cmd, 0, stdout=LINES, stderr="")

    monkeypatch.setattr(perf_split.subprocess, "run", fake_run)
    got = perf_split.wakeups("perf.data", pids={100}, own={100, 101}, viewers={200, 201}, since=9.5, until=11.0)
    # the waker 300 is not the server; 9.0 and 11.5 are outside the window
    assert got == {"viewer": 1, "own": 1, "other": 1}
    everything = perf_split.wakeups("perf.data", pids={100}, own={100, 101}, viewers={200, 201})
    assert everything == {"viewer": 3, "own": 1, "other": 1}
