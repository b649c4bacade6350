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


def _fields(descriptor, seen=None) -> set[tuple[str, str]]:
    """(message, field) of every field reachable from ``descriptor`` (map entries count as their field)."""
    seen = set() if seen is None else seen
    out: set[tuple[str, str]] = set()
    if descriptor.full_name in seen or descriptor.GetOptions().map_entry:
        return out
    seen.add(descriptor.full_name)
    for f in descriptor.fields:
        out.add((descriptor.name, f.name))
        if f.message_type is not None:
            out |= _fields(f.message_type, seen)
    return out


def _set_fields(msg, into: set[tuple[str, str]]) -> None:
    for f, value in msg.ListFields():
        into.add((msg.DESCRIPTOR.name, f.name))
        if f.message_type is None or f.message_type.GetOptions().map_entry:
            continue
        for m in (value if f.is_repeated else [value]):
            _set_fields(m, into)


def test_goldens_fill_every_field_of_the_proto():
    """Together the golden files set every field of every message (Rig, Error.fatal, Seek.resume, pose_state ...),
    so the C# proto walk (ProtoWalkTests) sees each one decoded."""
    from proto import courtside_pb2 as pb

    mod = _load()
    seen: set[tuple[str, str]] = set()
    for name, data in mod.build().items():
        if name.endswith(".bin"):
            env = pb.Envelope()
            env.ParseFromString(data)
            _set_fields(env, seen)
    missing = sorted(_fields(pb.Envelope.DESCRIPTOR) - seen)
    assert not missing, f"fields no golden file sets (fill them in make_golden.py): {missing}"
