"""`bench pipeline --overlap auto|on|off`: which loop runs."""
from __future__ import annotations

import argparse

import pytest

from perception import bench_pipeline as bp


def _parse(*argv: str) -> argparse.Namespace:
    p = argparse.ArgumentParser()
    bp.add_arguments(p)
    return p.parse_args(list(argv))


def test_default_is_auto_and_bare_flag_means_on():
    assert _parse().overlap == "auto"
    assert _parse("--overlap").overlap == "on"
    assert _parse("--overlap", "off").overlap == "off"


def test_auto_follows_the_usable_cores(monkeypatch):
    monkeypatch.setattr(bp, "usable_cores", lambda: 2)
    assert bp.resolve_overlap("auto", "fast", False) is True
    assert bp.resolve_overlap("auto", None, False) is False  # no pose stage: nothing to overlap
    assert bp.resolve_overlap("auto", "fast", True) is False  # pose already in a child process
    monkeypatch.setattr(bp, "usable_cores", lambda: 1)
    assert bp.resolve_overlap("auto", "fast", False) is False
    assert bp.resolve_overlap("on", "fast", False) is True
    assert bp.resolve_overlap("off", "fast", False) is False


def test_a_bad_mode_is_one_argparse_line(capsys):
    with pytest.raises(SystemExit) as e:
        _parse("--overlap", "sometimes")
    assert e.value.code == 2
    assert "--overlap" in capsys.readouterr().err
