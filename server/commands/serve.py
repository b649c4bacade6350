"""``courtside serve``: stream a game (simulated, a sequence directory or a recording) over WebSocket."""

from __future__ import annotations

import argparse
import asyncio

from perception.argtypes import int_in
from perception.device import add_device_arguments
from server.busconn import BusOptions, add_bus_arguments
from server.commands.common import add_server_arguments, print_result, run_server
from server.pool import workers_arg
from server.source import SIM_BACKENDS, make_source

__all__ = ["add_arguments", "run"]


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--source", default="sim",
                        help="'sim' (a simulated game), a sequence directory, a ROS 2 bag (FILE.mcap or "
                             "mcap:FILE), a recording file, or live:RIG.yaml (live Livox units and camera streams "
                             "named in the rig file's live section; always through perception) (default sim)")
    parser.add_argument("--game", default=None, help="game id announced to viewers (default: from the source)")
    parser.add_argument("--players", type=int_in(1, 64), default=10, help="simulated players, 1..64 (default 10)")
    parser.add_argument("--seed", type=int, default=1, help="simulation seed (default 1)")
    parser.add_argument("--sim-backend", choices=SIM_BACKENDS, default="auto",
                        help="simulated game: perception.sim Simulator, its motion+bodies, or the built-in "
                             "walkers (default auto = first available)")
    parser.add_argument("--perception", action="store_true",
                        help="run the sensor frames (--source sim or a dataset directory) through the perception loop "
                             "(detection, tracking, pose, stats) instead of streaming ground truth (slow on a CPU); "
                             "a dataset without ground truth (the paper's layout) always goes through perception")
    parser.add_argument("--config", default=None, metavar="FILE",
                        help="YAML config of the perception loop (sections detection, tracking, pose, analytics), "
                             "or a preset name; default: the built-in defaults")
    parser.add_argument("--team-sheet", default=None, metavar="FILE",
                        help="a team-sheet YAML (docs/FORMAT.md section 5): names, numbers, teams and kit colours of "
                             "the ids it binds go into the roster; its officials are left out of the stats; its head "
                             "count caps the tracker's and the identity layer's roster")
    parser.add_argument("--no-loop", action="store_true", help="stop when the source ends instead of looping")
    parser.add_argument("--record", default=None, metavar="FILE", help="also record the stream to FILE")
    parser.add_argument("--mcap-out", default=None, metavar="FILE",
                        help="also write the tracks, skeletons and (through perception) the points to FILE.mcap with "
                             "Foxglove schemas (open it in Foxglove)")
    parser.add_argument("--bus", default=None, metavar="URL",
                        help="publish to NATS (nats://HOST:4222) for `courtside edge` servers as well; local viewers "
                             "are served while NATS is down (it is retried with back-off)")
    parser.add_argument("--stream-workers", type=workers_arg, default=0, metavar="N",
                        help="fan the stream out from N worker processes sharing the port (SO_REUSEPORT), fed by "
                             "this process, which reads and encodes each frame once; 'auto' = cores - 1 on a machine "
                             "with 4 or more cores, else 0; default 0: one process serves every viewer "
                             "(docs/bench/stream.md)")
    add_device_arguments(parser)
    add_server_arguments(parser)
    add_bus_arguments(parser)


def run(args: argparse.Namespace) -> int:
    from perception.config import load_config
    from server.teamsheet import load_sheet, with_roster_size, with_team_sheet

    config = load_config(args.config) if args.config else None
    sheet = load_sheet(args.team_sheet)
    config = with_roster_size(config, sheet)
    if args.mcap_out:
        from perception.io.mcap_out import check_output_path

        check_output_path(args.mcap_out)
    device = "cpu"
    if args.perception or args.device != "cpu" or args.threads:
        from perception.device import apply

        device = str(apply(args, config.pose.threads if config is not None else None))
    source = make_source(args.source, players=args.players, seed=args.seed, backend=args.sim_backend,
                         game_id=args.game, loop=not args.no_loop, perception=args.perception, config=config,
                         device=device)
    source = with_team_sheet(source, sheet)
    if config is not None and args.config:  # its analytics section drives the stream's own stats engine too
        source.info.analytics = config.analytics
    if args.game:
        source.info.game_id = args.game
    mcap = None
    if args.mcap_out:
        from perception.io.mcap_out import tee_source

        mcap = tee_source(source, args.mcap_out)
    try:
        return asyncio.run(_serve(source, args))
    finally:
        if mcap is not None:
            mcap.close()


async def _serve(source, args) -> int:
    from server import lograte
    from server.hub import Hub
    from server.metrics import Metrics

    lograte.install()

    if args.stream_workers:
        from server.pool import PoolHub

        hub = PoolHub(source.info, Metrics(), max_buffer=args.max_buffer)
    else:
        hub = Hub(source.info, Metrics(), max_buffer=args.max_buffer)
    if hasattr(source, "attach_metrics"):  # live sensors: their health in /metrics
        source.attach_metrics(hub.metrics)
    recorder = None
    if args.record:
        from server.recorder import Recorder

        recorder = Recorder(args.record, hub.hello, {"source": source.info.description})
    publish = None
    bus = None
    if args.bus:
        from server.bus import BusPublisher

        bus = BusPublisher(args.bus, hub, BusOptions.from_args(args), private=args.token is not None)
        bus.connect_in_background()
        publish = bus.publish_threadsafe
    try:
        result = await run_server(source, args, recorder=recorder, hub=hub, publish=publish,
                                  health_info=bus.link.health if bus is not None else None)
    finally:
        if bus is not None:
            await bus.close()
    if recorder is not None:
        result.extra["recorded_frames"] = recorder.frames
    print_result(result, args.json)
    return 0
