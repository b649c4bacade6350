"""``courtside warmup``: compile every numba kernel now, so no live game compiles one.

A fresh install compiles each kernel on its first call (minutes of CPU on a 2-core machine, some of it on
a live game's first frames); ``scripts/bootstrap.sh`` runs this once after installing. It simulates a few
frames of the demo's game through the perception loop, the Livox decoder, the live assembler and the
server's send loop (``perception.tools.warmup``); later processes load the kernels from numba's cache
(``__pycache__`` beside each module). ``--json``: kernels found, ready, seconds.
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import asdict

from perception.argtypes import int_in
from perception.jsonout import dumps

__all__ = ["add_arguments", "run"]


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--frames",
        type=int_in(1, 50),
        default=3,
        help="frames of the simulated game run through the loop, 1..50 (default 3)",
    )
    parser.add_argument("--json", action="store_true", help="print the report as one JSON object")


def run(args: argparse.Namespace) -> int:
    from perception.jit import HAVE_NUMBA
    from perception.tools.warmup import WarmupReport, warm_up
    from server.sendloop import warm as warm_send

    if not HAVE_NUMBA:
        print(
            "courtside warmup: numba is not in use (not installed, or COURTSIDE_NO_NUMBA set): nothing to "
            "compile",
            file=sys.stderr,
        )
        if args.json:
            print(dumps(asdict(WarmupReport(kernels=0, ready=0, seconds=0.0, frames=0))))
        return 0
    say = lambda text: print(f"courtside warmup: {text} ...", file=sys.stderr, flush=True)  # noqa: E731
    say("the server's send loop")
    warm_send()
    report = warm_up(args.frames, say=say, extra_modules=("server.sendloop",))
    print(
        f"courtside warmup: {report.ready} of {report.kernels} kernels ready in {report.seconds:.1f} s"
        + (f" (none yet: {', '.join(report.not_ready)})" if report.not_ready else ""),
        file=sys.stderr,
    )
    if args.json:
        print(dumps(asdict(report)))
    return 0
