"""`bench pipeline`: which loop runs (`--overlap auto|on|off`), and what its JSON says of the run's clock."""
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


def test_machine_ref_is_the_median_of_fixed_work():
    from perception.timing import machine_ref_ms

    one, three = machine_ref_ms(repeats=1, n=50_000), machine_ref_ms(repeats=3, n=200_000)
    assert 0.0 < one < three  # four times the loop takes longer on any machine


def test_thread_wait_reads_this_threads_schedstat_or_none():
    import sys
    import threading

    from perception.timing import thread_wait_s

    s = thread_wait_s(threading.current_thread().native_id)
    if sys.platform.startswith("linux"):
        assert s is not None and s >= 0.0
    assert thread_wait_s(-1) is None  # no such thread: None, not an error


def test_interval_summary():
    assert bp._interval_summary([]) == {}
    out = bp._interval_summary([0.1, 0.1, 0.1, 0.4])
    assert out["p50"] == 100.0 and out["max"] == 400.0 and 100.0 < out["p90"] <= 400.0


def test_steal_reads_the_cpu_lines_steal_column_or_none(tmp_path):
    import os
    import sys

    from perception.timing import steal_s

    tick = os.sysconf("SC_CLK_TCK")
    stat = tmp_path / "stat"
    stat.write_text(f"cpu  10 0 5 100 0 0 0 {3 * tick} 0 0\ncpu0 5 0 2 50 0 0 0 0 0 0\n")
    assert steal_s(str(stat)) == 3.0
    stat.write_text("cpu  10 0 5 100\n")  # an old kernel without the column
    assert steal_s(str(stat)) is None
    assert steal_s(str(tmp_path / "missing")) is None
    if sys.platform.startswith("linux"):
        s = steal_s()
        assert s is not None and s >= 0.0


def test_per_frame_between_two_readings():
    assert bp._per_frame(1.0, 1.5, 10) == 50.0
    assert bp._per_frame(None, 1.5, 10) is None and bp._per_frame(2.0, 1.0, 10) == 0.0


@pytest.mark.parametrize("arg,value", [("--frames", "-3"), ("--frames", "0"), ("--players", "0"),
                                       ("--warmup", "-1"), ("--image-scale", "nan"), ("--frames", "x")])
def test_bad_numbers_are_refused_with_the_argument_named(arg, value, capsys):
    with pytest.raises(SystemExit) as e:
        _parse(arg, value)
    assert e.value.code == 2
    assert arg in capsys.readouterr().err
