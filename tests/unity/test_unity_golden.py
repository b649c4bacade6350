"""The Unity client's golden wire files are what the Python encoder writes today."""

from __future__ import annotations

import importlib.util
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
SCRIPT = REPO / "unity_client" / "Tests" / "make_golden.py"


def _load():
    spec = importlib.util.spec_from_file_location("unity_make_golden", SCRIPT)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_golden_files_are_fresh():
    mod = _load()
    files = mod.build()
    stale = [name for name, data in files.items() if (mod.GOLDEN / name).read_bytes() != data]
    assert not stale, f"regenerate with `python {SCRIPT.relative_to(REPO)}`: stale {stale}"


def test_every_payload_has_a_golden_message():
    from server import codec

    mod = _load()
    names = set(mod.messages())
    assert set(codec.PAYLOADS) <= names, set(codec.PAYLOADS) - names


def test_description_lists_set_fields():
    from proto import courtside_pb2 as pb

    mod = _load()
    lines = mod.describe(pb.Ping(client_time_us=5, nonce=0))
    assert lines == ["ClientTimeUs=5"]
    lines = mod.describe(pb.Court(length_m=28.0, hoops_mm=[1, -2]))
    assert lines == ["HoopsMm=1,-2", "LengthM=41e00000"]
