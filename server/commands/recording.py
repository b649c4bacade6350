"""``courtside recording check FILE [--repair OUT] [--json]``: report a recording's damage and rewrite it clean.

Reports the records, frames, time span, every damaged byte range skipped (file and offset), whether the
index had to be rebuilt and the bytes of an incomplete last record. ``--repair OUT`` writes the valid
records to OUT with a fresh index (the input is never modified). Exit status: 0 clean or repaired,
1 damaged (and not repaired) or unreadable.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from perception.errors import ConfigError
from perception.jsonout import dumps
from server.recorder import RecordingReader

__all__ = ["add_arguments", "run"]


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("file", help="a recording written by `courtside serve --record`")
    parser.add_argument("--repair", default=None, metavar="OUT",
                        help="write the valid records to OUT with a rebuilt index (OUT must differ from FILE)")
    parser.add_argument("--json", action="store_true", help="print the report as one JSON object")


def run(args: argparse.Namespace) -> int:
    if args.repair and Path(args.repair).resolve() == Path(args.file).resolve():
        raise ConfigError("--repair", "must name a new file, not the recording being read")
    r = RecordingReader(args.file)
    try:
        problems = r.problems()
        report = {"file": str(args.file), "records": len(r.records), "frames": len(r),
                  "seconds": round((r.end_time_us - r.start_time_us) / 1e6, 3), "game_id": r.hello.game_id,
                  "damaged": [{"offset": s.offset, "length": s.length, "reason": s.reason} for s in r.skipped],
                  "index_rebuilt": r.index_rebuilt, "ignored_tail_bytes": r.ignored_bytes, "ok": not problems}
        for line in problems:
            print(f"courtside: {line}", file=sys.stderr)
        if args.repair:
            report["repaired"] = {"file": args.repair, "frames": r.repair(args.repair)}
            print(f"courtside: wrote {args.repair}: {report['repaired']['frames']} frames", file=sys.stderr)
    finally:
        r.close()
    print(f"courtside: {args.file}: {report['frames']} frames, {report['seconds']:.1f} s, "
          f"{'clean' if report['ok'] else f'{len(problems)} problem(s)'}", file=sys.stderr)
    if args.json:
        print(dumps(report))
    return 0 if report["ok"] or args.repair else 1
