"""perception.progress: a bar on stderr only, off when stderr is not a terminal or when asked to be quiet."""

from __future__ import annotations

import io
import sys

from perception.progress import progress, progress_enabled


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


def test_bar_is_off_in_a_pipe_when_quiet_or_switched_off(monkeypatch):
    err = io.StringIO()  # not a terminal
    monkeypatch.setattr(sys, "stderr", err)
    with progress(total=3, desc="work") as bar:
        bar.update(3)
    assert err.getvalue() == "" and not progress_enabled()
    monkeypatch.setattr(sys, "stderr", _Tty())
    assert progress_enabled() and not progress_enabled(quiet=True)
    monkeypatch.setenv("COURTSIDE_PROGRESS", "0")
    assert not progress_enabled()
