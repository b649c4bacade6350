"""Shared wiring of the server commands: source -> runner -> hub -> WebSocket server (+ recorder, bus)."""

from __future__ import annotations

import argparse
import asyncio
import json
import logging
import os
import signal
import sys
import time
from dataclasses import dataclass, field

from server.app import StreamServer
from server.hub import Hub
from server.metrics import Metrics
from server.runner import SourceRunner
from server.source import LiveSource

__all__ = ["add_server_arguments", "run_server", "ServeResult", "print_result"]

log = logging.getLogger(__name__)


def add_server_arguments(parser: argparse.ArgumentParser, *, port: int = 8765) -> None:
    """The options every serving command shares."""
    g = parser.add_argument_group("server")
    g.add_argument("--host", default="127.0.0.1", help="address to listen on (default 127.0.0.1)")
    g.add_argument("--port", type=int, default=port, help=f"TCP port (default {port}; 0 = any free port)")
    g.add_argument("--token", default=os.environ.get("COURTSIDE_TOKEN"),
                   help="viewers must present this token (env COURTSIDE_TOKEN); default: public stream")
    g.add_argument("--control-token", default=os.environ.get("COURTSIDE_CONTROL_TOKEN"),
                   help="token for control messages such as Seek (env COURTSIDE_CONTROL_TOKEN; "
                        "default: --token)")
    g.add_argument("--origin", action="append", default=None,
                   help="allowed browser Origin (repeatable); default: any")
    g.add_argument("--max-per-address", type=int, default=64, help="connections per client address (default 64)")
    g.add_argument("--max-buffer", type=int, default=64 * 1024,
                   help="write-buffer bytes above which a viewer skips frames (default 65536)")
    g.add_argument("--seconds", type=float, default=0.0, help="stop after this many seconds (0 = run until ^C)")
    g.add_argument("--json", action="store_true", help="print a JSON summary on exit")


@dataclass
class ServeResult:
    """The one-line summary of a serving run."""

    url: str
    game_id: str
    seconds: float
    frames: int
    clients_peak: int
    messages_sent: int
    frames_dropped: int
    bad_inputs: int
    bad_client_messages: int
    source: str
    extra: dict = field(default_factory=dict)


def _bad_client_total(metrics: Metrics) -> int:
    return int(sum(v for k, v in metrics.counters.items() if k.startswith("bad_client_messages_total")))


async def run_server(source: LiveSource | None, args: argparse.Namespace, *, speed: float = 1.0, recorder=None,
                     publish=None, hub: Hub | None = None, on_ready=None, run_source: bool = True,
                     exit_at_end: bool = False) -> ServeResult:
    """Serve ``source`` until ``args.seconds`` pass, the (finite) source ends, or SIGINT / SIGTERM.

    Args:
        source: what to stream.
        args: the parsed server options (``add_server_arguments``).
        speed: playback speed.
        recorder: optional Recorder fed by the runner.
        publish: replaces local publishing (the NATS edge feeds the hub itself).
        hub: an existing hub (the edge command makes its own).
        on_ready: ``callable(server)`` once listening (the demo prints URLs and starts the dashboard).
        run_source: False when something else feeds the hub (edge).
        exit_at_end: a replay stops at its last frame instead of holding it.
    Returns:
        The run's summary.
    """
    if not log.isEnabledFor(logging.DEBUG):
        logging.getLogger("websockets").setLevel(logging.WARNING)
    loop = asyncio.get_running_loop()
    metrics = hub.metrics if hub is not None else Metrics()
    hub = hub or Hub(source.info, metrics, max_buffer=args.max_buffer)
    info = source.info if source is not None else hub.info
    done = asyncio.Event()
    runner = None
    if run_source:
        runner = SourceRunner(source, hub, loop, speed=speed, recorder=recorder, publish=publish,
                              on_end=lambda: loop.call_soon_threadsafe(done.set), exit_at_end=exit_at_end)
    health = (lambda: runner.alive or runner.error is None) if runner else None
    server = StreamServer(hub, args.host, args.port, token=args.token, control_token=args.control_token,
                          origins=args.origin, max_per_address=args.max_per_address, control=runner, health=health)
    await server.start()
    print(f"courtside: streaming {info.description or info.game_id} on {server.url} "
          f"(http://{server.host}:{server.port}/healthz, /metrics)", file=sys.stderr)
    for sig in (signal.SIGINT, signal.SIGTERM):
        try:
            loop.add_signal_handler(sig, done.set)
        except (NotImplementedError, RuntimeError):
            pass
    if runner is not None:
        runner.start()
    if on_ready is not None:
        on_ready(server)
    t0 = time.monotonic()
    peak, next_report = 0, t0 + 10
    try:
        while not done.is_set():
            try:
                await asyncio.wait_for(done.wait(), 0.5)
            except asyncio.TimeoutError:
                pass
            peak = max(peak, len(hub.clients))
            now = time.monotonic()
            if args.seconds and now - t0 >= args.seconds:
                break
            if now >= next_report:
                next_report = now + 10
                print(f"courtside: {hub.frames_published} frames, {len(hub.clients)} viewers, "
                      f"{int(metrics.counter('frames_dropped_total'))} skipped sends", file=sys.stderr)
    finally:
        if runner is not None:
            await asyncio.to_thread(runner.stop)
        if recorder is not None:
            recorder.close()
        await server.stop()
        for sig in (signal.SIGINT, signal.SIGTERM):
            try:
                loop.remove_signal_handler(sig)
            except (NotImplementedError, RuntimeError):
                pass
    if runner is not None and runner.error is not None:
        log.error("the source stopped with an error: %s", runner.error)
    return ServeResult(url=server.url, game_id=hub.info.game_id, seconds=round(time.monotonic() - t0, 3),
                       frames=hub.frames_published, clients_peak=peak,
                       messages_sent=int(metrics.counter("messages_sent_total")),
                       frames_dropped=int(metrics.counter("frames_dropped_total")),
                       bad_inputs=int(metrics.counter("bad_inputs_total")),
                       bad_client_messages=_bad_client_total(metrics), source=info.description)


def print_result(result: ServeResult, as_json: bool) -> None:
    """The one-line summary on stderr, and the JSON on stdout with ``--json``."""
    print(f"courtside: served {result.frames} frames of game '{result.game_id}' in {result.seconds:.1f} s to "
          f"up to {result.clients_peak} viewers ({result.frames_dropped} skipped sends, "
          f"{result.bad_inputs} bad inputs, {result.bad_client_messages} bad client messages)", file=sys.stderr)
    if as_json:
        print(json.dumps(result.__dict__))
