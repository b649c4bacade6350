"""Schema evolution guard: every field number ever used, kept in ``proto/fields.lock.json``.

A field number, once used in a message, keeps its name and type forever (or becomes ``reserved``).
``scripts/gen_proto.sh`` adds new fields to the lock; ``tests/server/test_schema.py`` fails when the
current schema reuses a locked number for another name or type, or drops one without reserving it.

    python -m server.schema --update   # merge the current schema into the lock (never removes entries)
    python -m server.schema --check    # exit 1 on a violation
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from google.protobuf.descriptor import Descriptor, EnumDescriptor, FileDescriptor

from proto import courtside_pb2 as pb

__all__ = ["LOCK_PATH", "field_table", "violations", "update_lock", "load_lock"]

LOCK_PATH = Path(__file__).resolve().parent.parent / "proto" / "fields.lock.json"


def _messages(desc: Descriptor, prefix: str = ""):
    name = prefix + desc.name
    yield name, desc
    for nested in desc.nested_types:
        yield from _messages(nested, name + ".")


def _type_name(f) -> str:
    if f.message_type is not None:
        return f.message_type.full_name
    if f.enum_type is not None:
        return f.enum_type.full_name
    return str(f.type)


def field_table(file: FileDescriptor = pb.DESCRIPTOR) -> dict[str, dict[str, str]]:
    """``{"Message": {"number": "name:type:label"}, "enum Name": {"value": "NAME"}}`` of a schema."""
    out: dict[str, dict[str, str]] = {}
    for top in file.message_types_by_name.values():
        for name, desc in _messages(top):
            fields = {}
            for f in desc.fields:
                repeated = getattr(f, "is_repeated", None)
                label = "repeated" if (repeated if repeated is not None else f.label == 3) else "single"
                fields[str(f.number)] = f"{f.name}:{_type_name(f)}:{label}"
            out[name] = fields
    enums: list[EnumDescriptor] = list(file.enum_types_by_name.values())
    for e in enums:
        out[f"enum {e.name}"] = {str(v.number): v.name for v in e.values}
    return out


def _reserved(file: FileDescriptor, message: str) -> set[int]:
    parts = message.split(".")
    desc = file.message_types_by_name.get(parts[0])
    for p in parts[1:]:
        desc = desc.nested_types_by_name.get(p) if desc is not None else None
    if desc is None:
        return set()
    ranges = getattr(desc, "reserved_ranges", None)
    if ranges is None:  # the upb descriptor does not expose them; read the proto form
        from google.protobuf import descriptor_pb2
        dp = descriptor_pb2.DescriptorProto()
        desc.CopyToProto(dp)
        ranges = [(r.start, r.end) for r in dp.reserved_range]
    return {n for start, end in ranges for n in range(start, end)}


def load_lock(path: Path = LOCK_PATH) -> dict[str, dict[str, str]]:
    """The lock file's table (empty when there is none yet)."""
    if not path.exists():
        return {}
    return json.loads(path.read_text())


def violations(lock: dict[str, dict[str, str]], file: FileDescriptor = pb.DESCRIPTOR) -> list[str]:
    """Every locked field or enum value the current schema changed or dropped without reserving."""
    now = field_table(file)
    problems = []
    for message, fields in lock.items():
        current = now.get(message)
        if current is None:
            problems.append(f"{message}: removed (keep the message, or reserve its name)")
            continue
        reserved = set() if message.startswith("enum ") else _reserved(file, message)
        for number, entry in fields.items():
            got = current.get(number)
            if got is None and int(number) not in reserved:
                problems.append(f"{message} field {number} ({entry}) removed without `reserved {number}`")
            elif got is not None and got != entry:
                problems.append(f"{message} field {number}: was {entry}, now {got} (never reuse a number)")
    return problems


def update_lock(path: Path = LOCK_PATH) -> int:
    """Merge the current schema into the lock file; return the number of new entries."""
    lock = load_lock(path)
    added = 0
    for message, fields in field_table().items():
        entry = lock.setdefault(message, {})
        for number, value in fields.items():
            if number not in entry:
                entry[number] = value
                added += 1
    path.write_text(json.dumps(lock, indent=1, sort_keys=True) + "\n")
    return added


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m server.schema", description=__doc__.splitlines()[0])
    parser.add_argument("--update", action="store_true", help="merge the current schema into the lock")
    parser.add_argument("--check", action="store_true", help="exit 1 when a locked number was reused")
    args = parser.parse_args(argv)
    problems = violations(load_lock())
    for p in problems:
        print(f"schema: {p}", file=sys.stderr)
    if problems:
        return 1
    if args.update:
        print(f"schema: {update_lock()} new entries in {LOCK_PATH.name}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
