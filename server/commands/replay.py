"""``courtside replay FILE``: serve a recording at ``--speed`` with Seek for viewers."""

from __future__ import annotations

import argparse
import asyncio
import sys

from server.commands.common import add_server_arguments, print_result, run_server
from server.replay import RecordingSource

__all__ = ["add_arguments", "run"]


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("file", help="a recording written by `courtside serve --record`")
    parser.add_argument("--speed", type=float, default=1.0, help="playback speed (default 1.0)")
    parser.add_argument("--loop", action="store_true", help="start again after the end")
    add_server_arguments(parser)


def run(args: argparse.Namespace) -> int:
    source = RecordingSource(args.file, loop=args.loop)
    print(f"courtside: {args.file}: {len(source.reader)} frames, "
          f"{(source.reader.end_time_us - source.reader.start_time_us) / 1e6:.1f} s"
          + (f" ({source.reader.ignored_bytes} bytes of an incomplete last record ignored)"
             if source.reader.ignored_bytes else ""), file=sys.stderr)
    result = asyncio.run(run_server(source, args, speed=args.speed))
    print_result(result, args.json)
    return 0
