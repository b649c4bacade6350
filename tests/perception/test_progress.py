"""perception.progress: a bar on a terminal, plain rate-limited lines in logs, on stderr only; off when asked."""

from __future__ import annotations

import io
import sys

import pytest

from perception import progress as progress_mod
from perception.progress import LineProgress, progress, progress_enabled, progress_interval


class _Tty(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_bar_on_a_terminal_goes_to_stderr_and_never_stdout(monkeypatch, capsys):
    err = _Tty()
    monkeypatch.setattr(sys, "stderr", err)
    monkeypatch.delenv("COURTSIDE_PROGRESS", raising=False)
    assert list(progress(range(5), desc="work", unit="frame")) == [0, 1, 2, 3, 4]
    assert "work" in err.getvalue() and "5/5" in err.getvalue()
    assert capsys.readouterr().out == ""


def test_off_when_quiet_or_switched_off(monkeypatch):
    err = io.StringIO()  # not a terminal
    monkeypatch.setattr(sys, "stderr", err)
    with progress(total=3, desc="work", quiet=True) as bar:
        bar.update(3)
    monkeypatch.setenv("COURTSIDE_PROGRESS", "0")
    for _ in progress(range(3), desc="work"):
        pass
    assert err.getvalue() == "" and not progress_enabled()
    monkeypatch.setattr(sys, "stderr", _Tty())
    assert not progress_enabled()
    monkeypatch.delenv("COURTSIDE_PROGRESS")
    assert progress_enabled() and not progress_enabled(quiet=True)


class _Clock:
    def __init__(self) -> None:
        self.t = 1000.0

    def __call__(self) -> float:
        return self.t


def test_not_a_terminal_gives_a_plain_line_per_interval_and_one_at_the_end(monkeypatch, capsys):
    clock = _Clock()
    monkeypatch.setattr(progress_mod.time, "monotonic", clock)
    monkeypatch.delenv("COURTSIDE_PROGRESS", raising=False)
    monkeypatch.delenv("COURTSIDE_PROGRESS_INTERVAL", raising=False)
    bar = progress(total=400, desc="train pose", unit="step")
    assert isinstance(bar, LineProgress) and bar.interval == 30.0
    for _ in range(400):  # 0.25 s a step: 100 s in all
        clock.t += 0.25
        bar.update(1)
        bar.set_postfix_str("loss 0.42")  # every step: still no extra line
    bar.close()
    bar.close()
    captured = capsys.readouterr()
    lines = captured.err.splitlines()
    assert captured.out == "" and len(lines) == 4  # at 30, 60, 90 s and the end
    assert lines[0] == "train pose: 120/400 step (30 %), elapsed 00:30, eta 01:10, 4 step/s, loss 0.42"
    assert lines[-1] == "train pose: 400/400 step (100 %), elapsed 01:40, 4 step/s, loss 0.42 (done)"
    assert "\r" not in captured.err


def test_iterating_without_a_total_and_messages_in_between(monkeypatch, capsys):
    monkeypatch.delenv("COURTSIDE_PROGRESS", raising=False)
    monkeypatch.setenv("COURTSIDE_PROGRESS_INTERVAL", "0")
    bar = progress(iter(range(3)), desc="record-raw", unit="frame")
    assert [x for x in bar] == [0, 1, 2]
    bar.write("a message", file=sys.stderr)
    lines = capsys.readouterr().err.splitlines()
    assert len(lines) == 4 and lines[-1] == "a message"
    for k, line in enumerate(lines[:3], 1):
        assert line.startswith(f"record-raw: {k} frame, elapsed 00:00, ") and "eta" not in line
    assert "(done)" not in lines[2]  # the last update's line already showed 3 frames


@pytest.mark.parametrize("value", ["soon", "-5", "nan"])
def test_a_bad_interval_says_so_and_uses_30_s(monkeypatch, capsys, value):
    monkeypatch.setenv("COURTSIDE_PROGRESS_INTERVAL", value)
    assert progress_interval() == 30.0
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1 and "COURTSIDE_PROGRESS_INTERVAL" in err[0] and repr(value) in err[0]
