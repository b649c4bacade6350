"""One access policy for every route of the server (HTTP pages and the WebSocket upgrade).

Pure functions over a request's method, path, headers and peer address (no I/O), so the same rules
hold for the routes added later (static viewer pages, overlays):

- Methods: GET and HEAD only, and POST on the control routes ``POST_PATHS`` (``/clock``: the route checks the
  control token itself, in place of the stream token); anything else is 405 (``Allow: GET, HEAD``).
- Host: the ``Host`` header (port stripped) must be in ``hosts`` when that list is set; a loopback
  server allows only loopback names by default (a DNS-rebinding page cannot reach it) -> 421.
- Tokens: every route carries game data and needs the stream token (``Authorization: Bearer T`` or
  ``?token=T``) on a private server, except ``OPEN_PATHS`` (``/healthz``) and the files under
  ``OPEN_PREFIXES`` (``/static/``: the viewer's code and the vendored three.js, the same for every
  game; module imports cannot carry a token); ``/metrics`` needs the metrics token when one is set
  (else the stream token) -> 401.
- Client address: the peer address, or the right-most ``X-Forwarded-For`` entry not itself a trusted
  proxy when the peer is in ``trusted_proxies`` (so per-address limits still mean something behind a
  reverse proxy); a peer outside that list cannot choose its address with the header.
- Logging: ``redact`` removes tokens from log lines (``RedactTokens`` is installed on the websockets
  loggers by the server).
"""

from __future__ import annotations

import hmac
import ipaddress
import logging
import re
from dataclasses import dataclass, field
from urllib.parse import parse_qs, urlsplit

__all__ = ["AccessPolicy", "Decision", "OPEN_PATHS", "POST_PATHS", "OPEN_PREFIXES", "METRICS_PATHS", "LOOPBACK_HOSTS", "default_hosts",
           "client_address", "redact", "RedactTokens", "has_token", "install_redaction"]

OPEN_PATHS = frozenset({"/healthz"})
OPEN_PREFIXES = ("/static/",)
METRICS_PATHS = frozenset({"/metrics"})
LOOPBACK_HOSTS = ("127.0.0.1", "localhost", "::1")
METHODS = ("GET", "HEAD")
POST_PATHS = frozenset({"/clock"})  # control routes that take POST; the route checks the control token


@dataclass(frozen=True)
class Decision:
    """A refusal: HTTP status, body text and the ``rejected_connections_total`` reason."""

    status: int
    text: str
    reason: str
    headers: tuple[tuple[str, str], ...] = ()


@dataclass
class AccessPolicy:
    """Who may reach which route.

    Attributes:
        token: the stream token (None: a public stream).
        metrics_token: the token of ``/metrics`` (None: the stream token guards it).
        hosts: allowed ``Host`` names (None: any).
        trusted_proxies: addresses / networks whose ``X-Forwarded-For`` is believed.
    """

    token: str | None = None
    metrics_token: str | None = None
    hosts: list[str] | None = None
    trusted_proxies: list[str] = field(default_factory=list)

    def __post_init__(self) -> None:
        self._hosts = None if self.hosts is None else {_strip_brackets(h.lower()) for h in self.hosts}
        self._proxies = [ipaddress.ip_network(p, strict=False) for p in self.trusted_proxies]

    def check(self, method: str, path: str, headers) -> Decision | None:
        """The refusal for this request, or None when it may go on to its route."""
        if method not in METHODS and not (method == "POST" and urlsplit(path).path in POST_PATHS):
            return Decision(405, f"method {method} not allowed (GET, HEAD)", "method",
                            (("Allow", "GET, HEAD"),))
        if self._hosts is not None:
            host = _host_name(headers.get("Host", ""))
            if host not in self._hosts:
                return Decision(421, "this server does not answer for that Host", "host")
        route = urlsplit(path).path
        if route in OPEN_PATHS or route.startswith(OPEN_PREFIXES) or (method == "POST" and route in POST_PATHS):
            return None  # a control POST: its route asks for the control token (which defaults to the stream token)
        need = self.metrics_token if route in METRICS_PATHS and self.metrics_token else self.token
        if need is not None and not has_token(path, headers, need):
            return Decision(401, "missing or wrong token", "token")
        return None

    def is_trusted(self, addr: str) -> bool:
        try:
            ip = ipaddress.ip_address(addr)
        except ValueError:
            return False
        return any(ip in net for net in self._proxies)

    def client_address(self, peer: str, headers) -> str:
        """The viewer's address (see the module docstring)."""
        return client_address(peer, headers.get_all("X-Forwarded-For") if headers is not None else [],
                              self.is_trusted)


def default_hosts(bind_host: str) -> list[str] | None:
    """The Host allow-list of a server bound to ``bind_host``: loopback names on loopback, else any."""
    try:
        loopback = ipaddress.ip_address(bind_host).is_loopback
    except ValueError:
        loopback = bind_host == "localhost"
    return [*LOOPBACK_HOSTS, bind_host] if loopback else None


def has_token(path: str, headers, token: str) -> bool:
    """Whether the request carries ``token`` (``Authorization: Bearer`` or ``?token=``), compared in constant time."""
    auth = headers.get("Authorization", "") if headers is not None else ""
    got = auth[7:] if auth.startswith("Bearer ") else parse_qs(urlsplit(path).query).get("token", [""])[0]
    return bool(got) and hmac.compare_digest(got.encode(), token.encode())


def client_address(peer: str, forwarded: list[str], trusted) -> str:
    """The right-most X-Forwarded-For hop that is not a trusted proxy, when ``peer`` is one; else ``peer``."""
    if not trusted(peer):
        return peer
    hops = [h.strip() for line in forwarded for h in line.split(",") if h.strip()]
    for hop in reversed(hops):
        hop = _strip_brackets(hop)
        if not trusted(hop):
            try:
                return str(ipaddress.ip_address(hop))
            except ValueError:
                return peer  # a garbled header: the proxy itself is the address
    return hops[0] if hops else peer


def _host_name(host: str) -> str:
    host = host.strip().lower()
    if host.startswith("["):
        return host[1:host.find("]")] if "]" in host else host
    return host.rsplit(":", 1)[0] if host.count(":") == 1 else host


def _strip_brackets(h: str) -> str:
    return h[1:-1] if h.startswith("[") and h.endswith("]") else h


_TOKEN_RE = re.compile(r"((?:[?&]|\b)(?:token|control_token)=)[^&\s\"']+|(Bearer\s+)\S+", re.IGNORECASE)


def redact(text: str) -> str:
    """``text`` with token values replaced by ``***``."""
    return _TOKEN_RE.sub(lambda m: (m.group(1) or m.group(2)) + "***", text)


class RedactTokens(logging.Filter):
    """A logging filter that removes tokens from a record's message."""

    def filter(self, record: logging.LogRecord) -> bool:
        try:
            msg = record.getMessage()
        except Exception:  # noqa: BLE001 - a record that cannot format is passed on unchanged
            return True
        clean = redact(msg)
        if clean != msg:
            record.msg, record.args = clean, ()
        return True


def install_redaction(names=("websockets.server", "websockets.client", "websockets.protocol", "server.app")) -> None:
    """Put ``RedactTokens`` on the loggers that may see request lines or headers (once each)."""
    for name in names:
        lg = logging.getLogger(name)
        if not any(isinstance(f, RedactTokens) for f in lg.filters):
            lg.addFilter(RedactTokens())
