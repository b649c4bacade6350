"""``courtside edge --bus nats://HOST:4222 --game ID --port P``: fan a game out from NATS to local viewers.

The edge re-broadcasts only bus messages that pass ``server.busguard.BusGuard`` (size, schema, player
count, increasing frame ids), and serves with the origin's access rules: when the origin's stream is
private the edge refuses to start without its own ``--token``. ``/healthz`` reports the bus state and
the age of the last frame (503 when NATS is down or the last frame is older than ``--stale``).
"""

from __future__ import annotations

import argparse
import asyncio

from perception.argtypes import nonnegative_float, positive_float, positive_int
from perception.errors import ConfigError
from server.busconn import BusOptions, add_bus_arguments
from server.busguard import BusGuard
from server.commands.common import add_server_arguments, print_result, run_server

__all__ = ["add_arguments", "run", "check_privacy"]


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--bus", default="nats://127.0.0.1:4222", help="NATS URL (default nats://127.0.0.1:4222)")
    parser.add_argument("--game", default="sim", help="game id published by `courtside serve --bus` (default sim)")
    parser.add_argument("--wait", type=nonnegative_float, default=30.0,
                        help="seconds to wait for NATS and the origin's snapshot (default 30)")
    parser.add_argument("--max-players", type=positive_int, default=64,
                        help="bus frames with more players are refused (default 64)")
    parser.add_argument("--max-bus-bytes", type=positive_int, default=1 << 20,
                        help="bus messages larger than this are refused (default 1 MiB)")
    parser.add_argument("--stale", type=positive_float, default=3.0,
                        help="/healthz is unhealthy when the last frame is older than this, seconds (default 3)")
    add_server_arguments(parser, port=8766)
    add_bus_arguments(parser)


def check_privacy(origin_policy: dict, token: str | None, game: str) -> None:
    """An edge serves with its origin's rules. Raises: ConfigError when the origin is private and ``token`` unset."""
    if origin_policy.get("private") and not token:
        raise ConfigError("--token", f"the origin of game '{game}' is private; an edge of it needs its own "
                          "--token (env COURTSIDE_TOKEN) and will not serve it publicly")


def run(args: argparse.Namespace) -> int:
    return asyncio.run(_edge(args))


async def _edge(args) -> int:
    from server import lograte
    from server.bus import BusEdge

    lograte.install()  # one line per kind of NATS failure per minute while it waits
    edge = BusEdge(args.bus, args.game, timeout=args.wait, max_buffer=args.max_buffer, options=BusOptions.from_args(args),
                   guard=BusGuard(args.max_bus_bytes, args.max_players), stale_s=args.stale)
    try:
        hub = await edge.start()
        check_privacy(edge.origin_policy, args.token, args.game)
        result = await run_server(None, args, hub=hub, run_source=False, health_info=edge.link.health)
    finally:
        await edge.close()
    result.extra["bus_frames"] = edge.received
    result.extra["bus_rejected"] = edge.rejected
    print_result(result, args.json)
    return 0
