"""Shared wiring of the server commands: source -> runner -> hub -> WebSocket server (+ recorder, bus)."""

from __future__ import annotations

import argparse
import asyncio
import ipaddress
import logging
import os
import signal
import sys
import time
from dataclasses import dataclass, field

from perception.argtypes import nonnegative_float, port_number, positive_int
from perception.errors import ConfigError, DataSourceError
from perception.jsonout import dumps
from server import lograte
from server.app import StreamServer
from server.clockroute import add_clock_arguments, clock_routes, make_clock
from server.hub import Hub
from server.metrics import Metrics
from server.runner import SourceRunner
from server.source import LiveSource

__all__ = ["add_server_arguments", "run_server", "ServeResult", "print_result", "server_security", "page_routes"]

log = logging.getLogger(__name__)


def add_server_arguments(parser: argparse.ArgumentParser, *, port: int = 8765) -> None:
    """The options every serving command shares."""
    g = parser.add_argument_group("server")
    g.add_argument("--host", default="127.0.0.1", help="address to listen on (default 127.0.0.1)")
    g.add_argument("--port", type=port_number, default=port, help=f"TCP port (default {port}; 0 = any free port)")
    g.add_argument("--token", default=os.environ.get("COURTSIDE_TOKEN"),
                   help="viewers must present this token (env COURTSIDE_TOKEN); default: public stream")
    g.add_argument("--control-token", default=os.environ.get("COURTSIDE_CONTROL_TOKEN"),
                   help="token for control messages such as Seek (env COURTSIDE_CONTROL_TOKEN; "
                        "default: --token)")
    g.add_argument("--metrics-token", default=os.environ.get("COURTSIDE_METRICS_TOKEN"),
                   help="token of /metrics (env COURTSIDE_METRICS_TOKEN; default: --token)")
    g.add_argument("--origin", action="append", default=None,
                   help="allowed browser Origin (repeatable); default: any")
    g.add_argument("--allowed-host", action="append", default=None, metavar="NAME",
                   help="allowed Host header name (repeatable); default: loopback names when --host is loopback, "
                        "else any")
    g.add_argument("--trusted-proxy", action="append", default=None, metavar="ADDR",
                   help="reverse proxy address or network whose X-Forwarded-For is believed (repeatable)")
    g.add_argument("--tls-cert", default=None, metavar="PEM", help="serve wss:// / https:// with this certificate")
    g.add_argument("--tls-key", default=None, metavar="PEM", help="the certificate's private key")
    g.add_argument("--max-per-address", type=positive_int, default=64,
                   help="connections per client address (default 64)")
    g.add_argument("--max-buffer", type=positive_int, default=64 * 1024,
                   help="write-buffer bytes above which a viewer skips frames (default 65536)")
    g.add_argument("--seconds", type=nonnegative_float, default=0.0, help="stop after this many seconds (0 = run until ^C)")
    g.add_argument("--json", action="store_true", help="print a JSON summary on exit")
    g.add_argument("--units", choices=("kmh", "mps"), default=_units_default(),
                   help="speed unit of every view (overlay, dashboard; /stats.json 'units'): km/h or m/s (env "
                        "COURTSIDE_UNITS; default kmh)")
    add_clock_arguments(parser)


def _units_default() -> str:
    units = os.environ.get("COURTSIDE_UNITS", "kmh").strip().lower().replace("/", "")
    return {"kmh": "kmh", "ms": "mps", "mps": "mps"}.get(units, "kmh")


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


def server_security(args: argparse.Namespace) -> dict:
    """StreamServer options from the security arguments. Raises: ConfigError for a bad TLS / proxy option."""
    ssl_context = None
    if args.tls_cert or args.tls_key:
        if not args.tls_cert:
            raise ConfigError("--tls-key", "needs --tls-cert")
        from server.tls import server_context

        ssl_context = server_context(args.tls_cert, args.tls_key)
    proxies = list(args.trusted_proxy or ())
    for p in proxies:
        try:
            ipaddress.ip_network(p, strict=False)
        except ValueError:
            raise ConfigError("--trusted-proxy", f"{p!r} is not an address or network") from None
    return {"metrics_token": args.metrics_token, "allowed_hosts": args.allowed_host, "trusted_proxies": proxies,
            "ssl_context": ssl_context}


def page_routes(hub: Hub) -> dict:
    """The pages the commands mount beside the stream: the broadcaster overlay (``dashboard.overlay``).

    This wiring layer is the one place in ``server`` that imports ``dashboard``; a broken overlay leaves
    the stream up with its pages off.
    """
    try:
        from dashboard import overlay
    except ImportError as exc:
        log.warning("dashboard.overlay not importable (%s); /overlay pages are off", exc)
        return {}
    try:
        return dict(overlay.routes(hub))
    except Exception:  # noqa: BLE001 - a broken optional module must not stop the stream
        log.exception("dashboard.overlay.routes failed; /overlay pages are off")
        return {}


async def _listen(server: StreamServer) -> None:
    """Start listening. Raises: DataSourceError naming --host / --port when the address cannot be used."""
    try:
        await server.start()
    except OSError as exc:
        raise DataSourceError(f"--host {server.host} --port {server.port}",
                              f"cannot listen: {exc.strerror or exc}") from None
    except RuntimeError as exc:  # a stream worker that did not start
        raise DataSourceError("--stream-workers", str(exc)) from None


def _bad_client_total(hub: Hub) -> int:
    pool = getattr(hub, "pool", None)
    if pool is not None:
        return int(pool.report_total("bad_client_messages_total"))
    return int(sum(v for k, v in hub.metrics.counters.items() if k.startswith("bad_client_messages_total")))


def _make_server(hub: Hub, args: argparse.Namespace, runner, health, health_info, clock=None):
    """The StreamServer, or with ``args.stream_workers`` > 0 (a PoolHub) the WorkerPool that stands for it."""
    from server.pool import PoolHub, WorkerPool

    if isinstance(hub, PoolHub):
        security = server_security(args)
        security.pop("ssl_context")  # each worker builds its own from the files
        options = {"token": args.token, "control_token": args.control_token, "origins": args.origin,
                   "max_per_address": args.max_per_address, "max_buffer": args.max_buffer,
                   "tls_cert": args.tls_cert, "tls_key": args.tls_key, "routes": page_routes, **security}
        return WorkerPool(hub, args.stream_workers, args.host, args.port, options, control=runner, health=health,
                          health_info=health_info)
    control = args.control_token if args.control_token is not None else args.token
    replay = bool(hub.info.is_replay)

    def routes(h: Hub) -> dict:
        return {**page_routes(h), **clock_routes(clock, control, replay=replay)}

    return StreamServer(hub, args.host, args.port, token=args.token, control_token=args.control_token,
                        origins=args.origin, max_per_address=args.max_per_address, control=runner, health=health,
                        health_info=health_info, routes=routes, **server_security(args))


def _signals(loop: asyncio.AbstractEventLoop, handler=None) -> None:
    """Route SIGINT / SIGTERM to ``handler`` (None: remove the handlers)."""
    for sig in (signal.SIGINT, signal.SIGTERM):
        try:
            if handler is None:
                loop.remove_signal_handler(sig)
            else:
                loop.add_signal_handler(sig, handler)
        except (NotImplementedError, RuntimeError):
            pass


async def _wait(done: asyncio.Event, hub: Hub, args: argparse.Namespace) -> int:
    """Wait for the end (``done``, or ``args.seconds``), reporting every 10 s; returns the peak viewer count."""
    t0 = time.monotonic()
    peak, next_report = 0, t0 + 10
    while not done.is_set():
        try:
            await asyncio.wait_for(done.wait(), 0.5)
        except asyncio.TimeoutError:
            pass
        peak = max(peak, hub.viewer_count())
        now = time.monotonic()
        if args.seconds and now - t0 >= args.seconds:
            break
        if now >= next_report:
            next_report = now + 10
            print(f"courtside: {hub.frames_published} frames, {hub.viewer_count()} viewers, "
                  f"{int(hub.metrics.counter('frames_dropped_total'))} skipped sends", file=sys.stderr)
    return peak


async def run_server(source: LiveSource | None, args: argparse.Namespace, *, speed: float = 1.0, recorder=None,
                     publish=None, hub: Hub | None = None, on_ready=None, run_source: bool = True,
                     exit_at_end: bool = False, health_info=None) -> ServeResult:
    """Serve ``source`` until ``args.seconds`` pass, the (finite) source ends, or SIGINT / SIGTERM.

    Args:
        source: what to stream.
        args: the parsed server options (``add_server_arguments``).
        speed: playback speed.
        recorder: optional Recorder fed by the runner.
        publish: replaces local publishing (the NATS edge feeds the hub itself).
        hub: an existing hub (the edge command makes its own; ``serve --stream-workers`` a PoolHub, whose
            viewers are served by worker processes, see server.pool).
        on_ready: ``callable(server)`` once listening (the demo prints URLs and starts the dashboard).
        run_source: False when something else feeds the hub (edge).
        exit_at_end: a replay stops at its last frame instead of holding it.
        health_info: extra /healthz fields (the bus state), see StreamServer.
    Returns:
        The run's summary.
    """
    if not log.isEnabledFor(logging.DEBUG):
        logging.getLogger("websockets").setLevel(logging.WARNING)
    lograte.install()
    loop = asyncio.get_running_loop()
    metrics = hub.metrics if hub is not None else Metrics()
    hub = hub or Hub(source.info, metrics, max_buffer=args.max_buffer)
    hub.units = getattr(args, "units", "kmh")  # the speed unit the overlay and the dashboard show (/stats.json)
    info = source.info if source is not None else hub.info
    done = asyncio.Event()
    clock = make_clock(args, info) if run_source else None
    runner = SourceRunner(source, hub, loop, speed=speed, recorder=recorder, publish=publish, clock=clock,
                          on_end=lambda: loop.call_soon_threadsafe(done.set), exit_at_end=exit_at_end) \
        if run_source else None
    health = (lambda: runner.alive or runner.error is None) if runner else None
    server = _make_server(hub, args, runner, health, health_info, clock)
    await _listen(server)
    web = server.url.replace("ws", "http", 1).rstrip("/")
    print(f"courtside: streaming {info.description or info.game_id} on {server.url} "
          f"({web}/healthz, /metrics)", file=sys.stderr)
    _signals(loop, done.set)
    if runner is not None:
        runner.start()
    if on_ready is not None:
        on_ready(server)
    t0 = time.monotonic()
    try:
        peak = await _wait(done, hub, args)
    finally:
        if runner is not None:
            await asyncio.to_thread(runner.stop)
        if recorder is not None:
            recorder.close()
        await server.stop()
        _signals(loop)
    if runner is not None and runner.error is not None:
        log.error("the source stopped with an error: %s", runner.error)
    return ServeResult(url=server.url, game_id=hub.info.game_id, seconds=round(time.monotonic() - t0, 3),
                       frames=hub.frames_published, clients_peak=peak, messages_sent=int(_sent_total(hub)),
                       frames_dropped=int(_dropped_total(hub)), bad_inputs=int(metrics.counter("bad_inputs_total")),
                       bad_client_messages=_bad_client_total(hub), source=info.description)


def _sent_total(hub: Hub) -> float:
    pool = getattr(hub, "pool", None)
    return pool.report_total("messages_sent_total") if pool is not None else hub.metrics.counter("messages_sent_total")


def _dropped_total(hub: Hub) -> float:
    pool = getattr(hub, "pool", None)
    if pool is not None:
        return pool.report_total("frames_dropped_total")
    return hub.metrics.counter("frames_dropped_total")


def print_result(result: ServeResult, as_json: bool) -> None:
    """The one-line summary on stderr, and the JSON on stdout with ``--json``."""
    print(f"courtside: served {result.frames} frames of game '{result.game_id}' in {result.seconds:.1f} s to "
          f"up to {result.clients_peak} viewers ({result.frames_dropped} skipped sends, "
          f"{result.bad_inputs} bad inputs, {result.bad_client_messages} bad client messages)", file=sys.stderr)
    if as_json:
        print(dumps(result.__dict__))
