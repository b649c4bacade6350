"""The WebSocket + HTTP server: one port for the stream, ``/healthz``, ``/metrics`` and extra pages.

Per connection: Hello, then Snapshot, then the hub's broadcasts. Client messages: Subscribe, Ping, Seek.

Close codes for a bad client (only that connection is affected, and each is counted in
``courtside_bad_client_messages_total{reason=...}``):

- 1003 (unsupported data): a text message; the stream is binary protobuf.
- 1007 (invalid payload): bytes that are not an Envelope with a payload.
- 1008 (policy violation): a server-only payload, a Seek without the control token, too many messages.
- 1009 (message too big): over ``max_message`` bytes (websockets enforces ``max_size``).

A plain GET of ``/`` (or ``/3d``) returns the 3D web viewer (``server/static/viewer3d.html``, docs/viewer.md);
``/top`` (or ``/viewer``) the flat top view (``server/static/viewer.html``); ``/static/...`` the viewer's modules.

Every route (the WebSocket upgrade, the pages, routes added later) goes through one access policy
(``server.access``): 405 for a method other than GET / HEAD, 421 for a Host outside the allow-list, 401
without the stream token (``?token=`` or ``Authorization: Bearer``) on a private server (``/healthz``
is open; ``/metrics`` takes its own token when one is set). Then the upgrade may get 403 (origin not
allowed; clients that send no Origin are allowed) or 429 (too many connections from one address),
and a page 404 (unknown path).

Extra HTTP routes: pass ``routes={path: handler}`` (``handler(request) -> (status, content_type, body)``) or
``routes=factory`` (``factory(hub) -> dict``). The server imports nothing from ``dashboard``: the command that
wires it (``server.commands.common.page_routes``) hands it the broadcaster overlay's routes.
"""

from __future__ import annotations

import collections
import hmac
import json
import logging
import ssl
import time
from collections.abc import Callable
from http import HTTPStatus
from pathlib import Path
from urllib.parse import urlsplit

from websockets.asyncio.server import ServerConnection, serve
from websockets.datastructures import Headers
from websockets.exceptions import ConnectionClosed
from websockets.http11 import Request, Response

from perception.errors import ProtocolError
from proto import courtside_pb2 as pb
from server import codec
from server.access import AccessPolicy, default_hosts, has_token, install_redaction
from server.hub import Client, Hub, Subscription
from server.ready import WatchedConnection
from server.runner import check_speed

__all__ = ["StreamServer", "WS_PATHS", "CLOSE_UNSUPPORTED", "CLOSE_INVALID", "CLOSE_POLICY", "CLOSE_TOO_BIG"]

log = logging.getLogger(__name__)
WS_PATHS = ("/", "/ws", "/stream")
_STATIC = Path(__file__).parent / "static"
_VIEWER_PATH = _STATIC / "viewer.html"
_STATIC_TYPES = {".js": "text/javascript; charset=utf-8", ".html": "text/html; charset=utf-8", ".png": "image/png",
                 ".LICENSE": "text/plain; charset=utf-8"}
CLOSE_UNSUPPORTED, CLOSE_INVALID, CLOSE_POLICY, CLOSE_TOO_BIG = 1003, 1007, 1008, 1009
Route = Callable[[Request], tuple[int, str, bytes]]


class _RateLimit:
    """Token bucket: ``rate`` messages per second with bursts of ``burst``."""

    def __init__(self, rate: float, burst: float):
        self.rate, self.burst, self.tokens, self.t = rate, burst, burst, time.monotonic()

    def allow(self) -> bool:
        now = time.monotonic()
        self.tokens = min(self.burst, self.tokens + (now - self.t) * self.rate)
        self.t = now
        if self.tokens < 1:
            return False
        self.tokens -= 1
        return True


class StreamServer:
    """Serve one Hub on ``host:port``.

    Args:
        hub: the fan-out hub of the game.
        host, port: where to listen (port 0 picks a free one; see ``port`` after ``start``).
        token: viewers must present it (private stream); None = public.
        control_token: Seek needs it (None: Seek needs ``token`` when set, else anyone may seek).
        origins: browser Origin allow-list (None = any).
        max_per_address: concurrent connections per client IP address.
        max_message: largest accepted client message, bytes.
        ping_interval, ping_timeout: keepalive (seconds).
        routes: extra HTTP routes, or a callable ``routes(hub) -> dict`` giving them.
        control: the SourceRunner (for Seek on a replay), or None.
        health: extra liveness check for /healthz (False -> 503).
        health_info: extra fields for /healthz (e.g. the bus state), called per request; ``healthy: False``
            in them makes /healthz answer 503.
        metrics_token: token of /metrics (None: the stream token guards it).
        allowed_hosts: Host header allow-list (None: loopback names on a loopback server, else any).
        trusted_proxies: addresses / networks whose X-Forwarded-For gives the client address.
        ssl_context: serve wss:// and https:// (``server.tls.server_context``).
        reuse_port: listen with SO_REUSEPORT (the workers of ``server.pool`` share one port).
    """

    def __init__(self, hub: Hub, host: str = "127.0.0.1", port: int = 8765, *, token: str | None = None,
                 control_token: str | None = None, origins: list[str] | None = None, max_per_address: int = 64,
                 max_message: int = 4096, ping_interval: float | None = 20.0, ping_timeout: float | None = 20.0,
                 message_rate: float = 20.0, message_burst: float = 50.0, routes: dict[str, Route] | Callable[[Hub], dict[str, Route]] | None = None,
                 control=None, health: Callable[[], bool] | None = None, backlog: int = 1024,
                 health_info: Callable[[], dict] | None = None, metrics_token: str | None = None,
                 allowed_hosts: list[str] | None = None, trusted_proxies: list[str] | None = None,
                 ssl_context: ssl.SSLContext | None = None, reuse_port: bool = False):
        self.hub, self.host, self.port = hub, host, port
        self.reuse_port = reuse_port  # a fan-out worker shares the port with the others (server.pool)
        self.access = AccessPolicy(token, metrics_token, allowed_hosts if allowed_hosts else default_hosts(host),
                                   list(trusted_proxies or ()))
        self.health_info = health_info
        self.ssl_context = ssl_context
        self.token, self.control_token = token, control_token if control_token is not None else token
        self.origins = origins
        self.max_per_address, self.max_message = max_per_address, max_message
        self.ping_interval, self.ping_timeout = ping_interval, ping_timeout
        self.message_rate, self.message_burst = message_rate, message_burst
        self.control = control
        self.health = health
        self.backlog = backlog  # listen backlog: a burst of viewers joining at once must not overflow it
        self.per_address: collections.Counter[str] = collections.Counter()
        self.routes: dict[str, Route] = {"/healthz": self._healthz, "/metrics": self._metrics, "/": self._viewer3d,
                                         "/3d": self._viewer3d, "/top": self._viewer, "/viewer": self._viewer}
        self.routes.update(_static_routes())
        self.routes.update((routes(hub) if callable(routes) else routes) or {})
        self._server = None

    @property
    def metrics(self):
        return self.hub.metrics

    @property
    def url(self) -> str:
        scheme = "wss" if self.ssl_context is not None else "ws"
        host = f"[{self.host}]" if ":" in self.host else self.host
        return f"{scheme}://{host}:{self.port}/"

    async def start(self) -> None:
        install_redaction()
        origins = None if self.origins is None else [*self.origins, None]
        self._server = await serve(self._handler, self.host, self.port, compression=None,
                                   max_size=self.max_message, max_queue=4, ping_interval=self.ping_interval,
                                   ping_timeout=self.ping_timeout, origins=origins,
                                   process_request=self._process_request, server_header=codec.SERVER_VERSION,
                                   create_connection=WatchedConnection,
                                   backlog=self.backlog, ssl=self.ssl_context,
                                   **({"reuse_port": True} if self.reuse_port else {}))
        self.port = self._server.sockets[0].getsockname()[1]
        log.info("serving %s (game %s)", self.url, self.hub.info.game_id)

    async def stop(self) -> None:
        if self._server is not None:
            self._server.close()
            await self._server.wait_closed()
            self._server = None

    async def __aenter__(self) -> StreamServer:
        await self.start()
        return self

    async def __aexit__(self, *exc) -> None:
        await self.stop()

    # -- HTTP ----------------------------------------------------------------------------------
    def _process_request(self, conn: ServerConnection, request: Request) -> Response | None:
        refusal = self.access.check(request.method, request.path, request.headers)
        if refusal is not None:
            self.metrics.inc("rejected_connections_total", reason=refusal.reason)
            return _response(refusal.status, "text/plain", f"{refusal.text}\n".encode(), refusal.headers)
        path = urlsplit(request.path).path
        upgrade = request.headers.get("Upgrade", "").lower() == "websocket"
        if not upgrade or path not in WS_PATHS:
            response = self._page(path, request)
            if request.method == "HEAD":
                response.body = b""  # HEAD: the headers of the GET answer (Content-Length included)
            return response
        addr = self._address(conn)
        if self.per_address[addr] >= self.max_per_address:
            self.metrics.inc("rejected_connections_total", reason="per_address")
            return _response(429, "text/plain", b"too many connections from this address\n")
        return None

    def _page(self, path: str, request: Request) -> Response:
        route = self.routes.get(path)
        if route is None:
            return _response(404, "text/plain", b"not found\n")
        try:
            status, ctype, body = route(request)
        except Exception as exc:  # noqa: BLE001 - a broken page must not take the server down
            log.exception("route %s failed", path)
            return _response(500, "text/plain", f"internal error: {type(exc).__name__}\n".encode())
        return _response(status, ctype, body)

    def _address(self, conn: ServerConnection) -> str:
        addr = conn.remote_address
        peer = str(addr[0]) if addr else "?"
        request = getattr(conn, "request", None)
        return self.access.client_address(peer, request.headers if request is not None else None)

    def _healthz(self, request: Request) -> tuple[int, str, bytes]:
        ok = self.health() if self.health is not None else True
        body = {"status": "ok" if ok else "unhealthy", "game_id": self.hub.info.game_id,
                "clients": len(self.hub.clients), "frames": self.hub.frames_published,
                "latest_frame_id": self.hub.latest.frame_id if self.hub.latest else None}
        if self.health_info is not None:
            extra = self.health_info()
            if extra.get("healthy") is False:
                ok, body["status"] = False, "unhealthy"
            body.update(extra)
        return (200 if ok else 503), "application/json", json.dumps(body).encode()

    def _viewer(self, request: Request) -> tuple[int, str, bytes]:
        """A small dependency-free web viewer (top view of the court) of this stream."""
        return 200, "text/html; charset=utf-8", _VIEWER_PATH.read_bytes()

    def _viewer3d(self, request: Request) -> tuple[int, str, bytes]:
        """The three.js viewer (3D, WebXR) of this stream."""
        return 200, "text/html; charset=utf-8", (_STATIC / "viewer3d.html").read_bytes()

    def _metrics(self, request: Request) -> tuple[int, str, bytes]:
        return 200, "text/plain; version=0.0.4", self.metrics.render().encode()

    # -- WebSocket -----------------------------------------------------------------------------
    async def _handler(self, conn: ServerConnection) -> None:
        addr = self._address(conn)
        self.per_address[addr] += 1
        control = self.control_token is not None and has_token(conn.request.path, conn.request.headers,
                                                                self.control_token)
        client = Client(conn, addr, control=control)
        limit = _RateLimit(self.message_rate, self.message_burst)
        try:
            await conn.send(self.hub.hello_message())
            await conn.send(self.hub.snapshot_message())
            self.hub.add(client)
            async for message in conn:
                self.metrics.inc("client_messages_total")
                if not limit.allow():
                    await self._bad(conn, "rate", CLOSE_POLICY, "too many messages")
                    return
                await self._on_message(client, message)
        except ConnectionClosed as exc:
            if exc.sent is not None and exc.sent.code == CLOSE_TOO_BIG:
                self.metrics.inc("bad_client_messages_total", reason="too_big")
        finally:
            self.hub.remove(client)
            self.per_address[addr] -= 1
            if self.per_address[addr] <= 0:
                del self.per_address[addr]

    async def _bad(self, conn: ServerConnection, reason: str, code: int, text: str) -> None:
        self.metrics.inc("bad_client_messages_total", reason=reason)
        await conn.close(code, text[:120])

    async def _on_message(self, client: Client, message: bytes | str) -> None:
        conn = client.conn
        if isinstance(message, str):
            await self._bad(conn, "text", CLOSE_UNSUPPORTED, "binary protobuf Envelopes only")
            return
        try:
            env = codec.unpack(message, max_size=self.max_message)
        except ProtocolError as exc:
            await self._bad(conn, "malformed", CLOSE_INVALID, str(exc))
            return
        kind = env.WhichOneof("payload")
        if kind not in codec.CLIENT_PAYLOADS:
            await self._bad(conn, "server_only", CLOSE_POLICY, f"'{kind}' is not a client message")
            return
        if kind == "ping":
            pong = pb.Pong(client_time_us=env.ping.client_time_us, nonce=env.ping.nonce,
                           server_receive_time_us=codec.now_us())
            await conn.send(codec.pack(pong, sequence=self.hub.sequence))
        elif kind == "subscribe":
            await self._subscribe(client, env.subscribe)
        elif kind == "seek":
            await self._seek(client, env.seek)

    async def _error(self, client: Client, code: int, text: str, field: str = "", fatal: bool = False) -> None:
        await client.conn.send(codec.pack(codec.make_error(code, text, field, fatal), sequence=self.hub.sequence))

    async def _subscribe(self, client: Client, msg: pb.Subscribe) -> None:
        try:
            sub = Subscription.from_message(msg)
        except ValueError as exc:
            self.metrics.inc("bad_client_messages_total", reason="bad_request")
            field = str(exc).split(":", 1)[0]
            await self._error(client, pb.ERROR_CODE_BAD_REQUEST, str(exc), field)
            return
        if msg.token and self.control_token and hmac.compare_digest(msg.token.encode(), self.control_token.encode()):
            client.control = True
        self.hub.set_subscription(client, sub)

    async def _seek(self, client: Client, msg: pb.Seek) -> None:
        """Replay control. Policy: Seek needs the control token; a server without one refuses every Seek."""
        if self.control is None or not self.hub.info.is_replay or getattr(self.control, "exit_at_end", False):
            await self._error(client, pb.ERROR_CODE_NOT_REPLAY, "Seek needs a replay that holds at its end "
                              "(this stream is live, or a replay run with --exit-at-end)", "seek")
            return
        if self.control_token is None:
            self.metrics.inc("bad_client_messages_total", reason="unauthorized")
            await self._error(client, pb.ERROR_CODE_UNAUTHORIZED, "Seek is off: this replay has no control token "
                              "(start it with --control-token)", "seek.token")
            return
        if not client.control:
            if not (msg.token and hmac.compare_digest(msg.token.encode(), self.control_token.encode())):
                await self._error(client, pb.ERROR_CODE_UNAUTHORIZED, "Seek needs the control token", "seek.token",
                                  fatal=True)
                await self._bad(client.conn, "unauthorized", CLOSE_POLICY, "Seek needs the control token")
                return
            client.control = True
        if msg.speed != 0:
            try:
                speed = check_speed(msg.speed, "seek.speed")
            except ValueError as exc:
                self.metrics.inc("bad_client_messages_total", reason="bad_request")
                await self._error(client, pb.ERROR_CODE_BAD_REQUEST, str(exc), "seek.speed")
                return
            self.control.command("speed", speed=speed)
        if msg.pause:
            self.control.command("pause")
        if msg.resume:
            self.control.command("resume")
        if msg.time_us or msg.relative_us:
            cur = self.hub.latest.t_capture_us if self.hub.latest else self.hub.info.start_time_us
            target = msg.time_us if msg.time_us else cur + msg.relative_us
            info = self.hub.info
            if info.end_time_us > info.start_time_us:  # clamp: past either end means the first / last frame
                target = min(max(target, info.start_time_us), info.end_time_us)
            self.control.command("seek", time_us=int(target))


def _response(status: int, ctype: str, body: bytes, extra: tuple[tuple[str, str], ...] = ()) -> Response:
    st = HTTPStatus(status)
    headers = Headers([("Content-Type", ctype), ("Content-Length", str(len(body))), ("Connection", "close"),
                       *extra])
    return Response(st.value, st.phrase, headers, body)


def _static_routes() -> dict[str, Route]:
    """``/static/<path>``: one exact route per file of the 3D viewer (its modules and the vendored three.js)."""
    routes: dict[str, Route] = {}
    for path in sorted(_STATIC.rglob("*")):
        ctype = _STATIC_TYPES.get(path.suffix)
        if path.is_file() and ctype is not None:
            routes["/static/" + path.relative_to(_STATIC).as_posix()] = (
                lambda request, path=path, ctype=ctype: (200, ctype, path.read_bytes()))
    return routes
