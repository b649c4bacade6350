"""`courtside bench detection` on a few simulator frames."""

from __future__ import annotations

import json

import pytest

from perception.cli import main


@pytest.mark.slow  # simulates frames first (~6 s CPU)
def test_bench_detection_reports_times(capsys):
    assert main(["bench", "detection", "--detector", "geometric", "--frames", "2", "--repeat", "1",
                 "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    geo = out["detectors"]["geometric"]
    assert out["nodes"] == 4 and out["points_per_frame"] > 50_000
    assert geo["timed_steps"] == 2 and geo["median_ms"] > 0 and geo["boxes_per_frame"] > 0
