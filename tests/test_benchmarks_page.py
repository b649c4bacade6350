"""BENCHMARKS.md is generated and fresh, and its headline rows are real commands run with the shipped defaults."""

from __future__ import annotations

import json
import shlex
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "scripts"))

import headline  # noqa: E402
import make_benchmarks  # noqa: E402

from perception.cli import build_parser  # noqa: E402

# flags that would change what is measured away from the shipped defaults
NOT_DEFAULT = ("--set", "--config", "--encoder", "--checkpoint", "--model", "--threads", "--device")


def test_benchmarks_md_is_what_the_generator_writes():
    assert (ROOT / "BENCHMARKS.md").read_text() == make_benchmarks.render(), \
        "BENCHMARKS.md is stale: run python scripts/make_benchmarks.py"


def test_benchmarks_md_opens_with_the_headline_table():
    text = (ROOT / "BENCHMARKS.md").read_text()
    first_section = text.split("\n## ", 2)[1]
    assert first_section.startswith("Headline figures")
    for row in headline.HEADLINES:
        assert row.figure in first_section


@pytest.mark.parametrize("row", headline.HEADLINES, ids=lambda r: r.key)
def test_every_headline_row_was_measured_with_its_current_command(row):
    results = json.loads(headline.RESULTS.read_text())
    rec = results.get(row.key)
    assert rec is not None, f"{row.key}: not measured (python scripts/headline.py --run --only {row.key})"
    assert rec["command"] == row.command and rec.get("setup", "") == row.setup, f"{row.key}: command changed"
    assert rec["value"] is not None, f"{row.key}: {rec.get('error')}"
    assert rec["date"] and rec["machine"] and rec["commit"]


@pytest.mark.parametrize("row", headline.HEADLINES, ids=lambda r: r.key)
def test_headline_commands_parse_and_use_the_shipped_defaults(row):
    for line in filter(None, (row.setup, row.command)):
        argv = shlex.split(line)
        assert argv[0] == "courtside"
        assert not [a for a in argv if a.split("=")[0] in NOT_DEFAULT], f"{row.key}: {line}"
        args = build_parser(argv[1:]).parse_args(argv[1:])
        assert hasattr(args, "_run"), f"{row.key}: {line} names no command"
    assert "--json" in row.command


def test_lookup_paths():
    data = {"rows": [{"row": "a", "v": 1}, {"row": "fast", "v": 2.5}], "recall": {"0.5": 0.9}, "r": [[7]]}
    assert headline.lookup(data, "rows[row=fast]/v") == 2.5
    assert headline.lookup(data, "recall/0.5") == 0.9
    assert headline.lookup(data, "rows[0]/v") == 1
    with pytest.raises(StopIteration):
        headline.lookup(data, "rows[row=full]/v")
