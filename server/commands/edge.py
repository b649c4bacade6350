"""``courtside edge --bus nats://HOST:4222 --game ID --port P``: fan a game out from NATS to local viewers."""

from __future__ import annotations

import argparse
import asyncio

from server.commands.common import add_server_arguments, print_result, run_server

__all__ = ["add_arguments", "run"]


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--bus", default="nats://127.0.0.1:4222", help="NATS URL (default nats://127.0.0.1:4222)")
    parser.add_argument("--game", default="sim", help="game id published by `courtside serve --bus` (default sim)")
    parser.add_argument("--wait", type=float, default=30.0,
                        help="seconds to wait for the origin's snapshot (default 30)")
    add_server_arguments(parser, port=8766)


def run(args: argparse.Namespace) -> int:
    return asyncio.run(_edge(args))


async def _edge(args) -> int:
    from server.bus import BusEdge

    edge = BusEdge(args.bus, args.game, timeout=args.wait, max_buffer=args.max_buffer)
    hub = await edge.start()
    try:
        result = await run_server(None, args, hub=hub, run_source=False)
    finally:
        await edge.close()
    result.extra["bus_frames"] = edge.received
    print_result(result, args.json)
    return 0
