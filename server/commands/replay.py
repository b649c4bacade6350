"""``courtside replay FILE``: serve a recording at ``--speed`` with Seek for viewers (see docs/streaming.md).

A replay holds its last frame (paused) at the end and goes on serving until ``--seconds`` or Ctrl-C, so
no viewer's Seek can end it; ``--exit-at-end`` stops after the last frame instead (Seek is then off).
"""

from __future__ import annotations

import argparse
import asyncio
import sys

from server.commands.common import add_server_arguments, print_result, run_server
from server.replay import RecordingSource
from server.runner import check_speed

__all__ = ["add_arguments", "run"]


def _speed(text: str) -> float:
    try:
        return check_speed(text, "--speed")
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc).split(": ", 1)[1]) from None


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("file", help="a recording written by `courtside serve --record`")
    parser.add_argument("--speed", type=_speed, default=1.0, help="playback speed in [1/16, 16] (default 1.0)")
    parser.add_argument("--loop", action="store_true", help="start again after the end")
    parser.add_argument("--exit-at-end", action="store_true",
                        help="stop after the last frame (for scripts; Seek is then refused) instead of holding it")
    add_server_arguments(parser)


def run(args: argparse.Namespace) -> int:
    source = RecordingSource(args.file, loop=args.loop)
    r = source.reader
    print(f"courtside: {args.file}: {len(r)} frames, {(r.end_time_us - r.start_time_us) / 1e6:.1f} s",
          file=sys.stderr)
    result = asyncio.run(run_server(source, args, speed=args.speed, exit_at_end=args.exit_at_end and not args.loop))
    result.extra["damaged_ranges"] = len(r.skipped)
    print_result(result, args.json)
    return 0
