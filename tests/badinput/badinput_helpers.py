"""Run the CLI in-process and check that bad input ends in one line naming what was wrong, never a traceback."""

from __future__ import annotations

import contextlib
import io
import json
import time

from perception.cli import main

__all__ = ["run_cli", "assert_one_line", "assert_json"]


def run_cli(argv: list[str], limit_s: float = 20.0) -> tuple[int, str, str]:
    """(exit status, stdout, stderr) of ``courtside ARGV`` run in this process, within ``limit_s`` seconds."""
    out, err = io.StringIO(), io.StringIO()
    t0 = time.monotonic()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            rc = main(list(argv))
        except SystemExit as exc:  # argparse: --help (0) or a usage error (2)
            rc = exc.code if isinstance(exc.code, int) else 1
    took = time.monotonic() - t0
    assert took < limit_s, f"courtside {' '.join(argv)} took {took:.1f} s"
    return rc, out.getvalue(), err.getvalue()


def assert_one_line(rc: int, err: str, *names: str, codes=(1, 2)) -> str:
    """The error of a failed command: exit status in ``codes``, one ``courtside`` line naming each of ``names``."""
    assert rc in codes, (rc, err)
    assert "Traceback" not in err, err
    lines = [line for line in err.splitlines() if line.strip() and "error" in line]
    assert len(lines) == 1, err
    line = lines[0]
    assert line.startswith("courtside"), line
    for name in names:
        assert name in line, (name, line)
    return line


def assert_json(text: str) -> object:
    """``text``'s last line parsed as strict JSON (NaN / Infinity refused)."""
    def refuse(c):
        raise AssertionError(f"{c} in JSON output")
    return json.loads(text.strip().splitlines()[-1], parse_constant=refuse)


