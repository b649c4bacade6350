"""NATS connections for the bus: auth and TLS options, connecting with back-off, and the link's health.

``BusOptions`` holds what ``serve --bus`` and ``edge`` take on the command line (user / password, token,
NKey seed file, TLS CA / client certificate) and turns it into ``nats.connect`` arguments. ``connect``
retries with back-off (0.5 s, 1 s, then every 1.5 s, so it is back within 2 s of NATS) while the server is unreachable, logging one
line per kind of failure (``server.lograte``), and gives up at once on an authorization error.
``BusLink`` follows the connection's state (nats-py reconnects on its own, every 0.5 s) and the age of
the last frame, for ``/healthz``.
"""

from __future__ import annotations

import argparse
import asyncio
import logging
import os
import time
from dataclasses import dataclass

from perception.errors import ConfigError, DataSourceError

__all__ = ["BusOptions", "BusLink", "connect", "add_bus_arguments"]

log = logging.getLogger("server.bus")


@dataclass
class BusOptions:
    """How to reach and authenticate to NATS (all optional)."""

    user: str | None = None
    password: str | None = None
    token: str | None = None
    nkey_seed: str | None = None  # path of an NKey seed file (SU...)
    tls_ca: str | None = None
    tls_cert: str | None = None
    tls_key: str | None = None

    @classmethod
    def from_args(cls, args: argparse.Namespace) -> BusOptions:
        return cls(args.bus_user, args.bus_password, args.bus_token, args.bus_nkey_seed, args.bus_tls_ca,
                   args.bus_tls_cert, args.bus_tls_key)

    def connect_kwargs(self) -> dict:
        """``nats.connect`` keyword arguments. Raises: ConfigError naming the option of a missing file."""
        kw: dict = {}
        if self.user or self.password:
            if not (self.user and self.password):
                raise ConfigError("--bus-user/--bus-password", "give both, or neither")
            kw.update(user=self.user, password=self.password)
        if self.token:
            kw["token"] = self.token
        if self.nkey_seed:
            if not os.path.isfile(self.nkey_seed):
                raise ConfigError("--bus-nkey-seed", f"{self.nkey_seed}: no such file")
            try:
                import nkeys  # noqa: F401 - nats-py signs the NKey challenge with it
            except ImportError:
                raise ConfigError("--bus-nkey-seed", "NKey auth needs the nkeys package (pip install nkeys)") from None
            kw["nkeys_seed"] = self.nkey_seed
        if self.tls_ca or self.tls_cert:
            import ssl

            for opt, path in (("--bus-tls-ca", self.tls_ca), ("--bus-tls-cert", self.tls_cert),
                              ("--bus-tls-key", self.tls_key)):
                if path and not os.path.isfile(path):
                    raise ConfigError(opt, f"{path}: no such file")
            ctx = ssl.create_default_context(cafile=self.tls_ca)
            if self.tls_cert:
                ctx.load_cert_chain(self.tls_cert, self.tls_key)
            kw["tls"] = ctx
        return kw


def add_bus_arguments(parser: argparse.ArgumentParser) -> None:
    """The NATS auth / TLS options of ``serve --bus`` and ``edge`` (secrets also from the environment)."""
    g = parser.add_argument_group("NATS bus")
    g.add_argument("--bus-user", default=os.environ.get("COURTSIDE_BUS_USER"), help="NATS user (env COURTSIDE_BUS_USER)")
    g.add_argument("--bus-password", default=os.environ.get("COURTSIDE_BUS_PASSWORD"),
                   help="NATS password (env COURTSIDE_BUS_PASSWORD)")
    g.add_argument("--bus-token", default=os.environ.get("COURTSIDE_BUS_TOKEN"),
                   help="NATS auth token (env COURTSIDE_BUS_TOKEN)")
    g.add_argument("--bus-nkey-seed", default=None, metavar="FILE", help="NATS NKey seed file")
    g.add_argument("--bus-tls-ca", default=None, metavar="PEM", help="CA that signed the NATS server's certificate")
    g.add_argument("--bus-tls-cert", default=None, metavar="PEM", help="client certificate for NATS (mutual TLS)")
    g.add_argument("--bus-tls-key", default=None, metavar="PEM", help="its private key")


class BusLink:
    """The state of one NATS connection and the age of its last frame (for /healthz).

    Args:
        stale_s: a frame older than this makes the link unhealthy (None: frames are not expected).
    """

    def __init__(self, url: str, stale_s: float | None = None):
        self.url, self.stale_s = url, stale_s
        self.state = "connecting"  # connecting | connected | disconnected | closed
        self.last_frame = None  # time.monotonic() of the last frame
        self.errors = 0
        self.last_error: Exception | None = None

    def frame(self) -> None:
        self.last_frame = time.monotonic()

    def health(self) -> dict:
        age = None if self.last_frame is None else round(time.monotonic() - self.last_frame, 3)
        healthy = self.state == "connected" and (self.stale_s is None or (age is not None and age <= self.stale_s))
        return {"bus": self.state, "bus_url": _without_secret(self.url), "last_frame_age_s": age,
                "healthy": healthy}

    async def on_error(self, exc: Exception) -> None:
        self.errors += 1
        self.last_error = exc
        log.warning("NATS %s: %s", _without_secret(self.url), type(exc).__name__ + (f": {exc}" if str(exc) else ""))

    async def on_disconnected(self) -> None:
        if self.state != "closed":
            self.state = "disconnected"
            log.warning("NATS %s: disconnected; reconnecting", _without_secret(self.url))

    async def on_reconnected(self) -> None:
        self.state = "connected"
        log.warning("NATS %s: reconnected", _without_secret(self.url))

    async def on_closed(self) -> None:
        self.state = "closed"


def _without_secret(url: str) -> str:
    """``url`` with any ``user:password@`` replaced by ``***@``."""
    if "@" in url and "://" in url:
        scheme, rest = url.split("://", 1)
        return f"{scheme}://***@{rest.rsplit('@', 1)[1]}"
    return url


async def connect(url: str, options: BusOptions | None, link: BusLink, *, deadline_s: float | None = None):
    """A nats-py connection, retrying with back-off while the server is unreachable.

    Args:
        deadline_s: give up after this many seconds (None: retry forever).
    Raises:
        DataSourceError: an authorization / TLS failure, or still unreachable at the deadline.
    """
    import nats

    kw = (options or BusOptions()).connect_kwargs()
    loop = asyncio.get_running_loop()
    end = None if deadline_s is None else loop.time() + deadline_s
    delay = 0.5
    while True:
        try:
            link.last_error = None
            # two attempts here (nats-py would retry a first connect forever); reconnects forever once connected
            nc = await nats.connect(url, connect_timeout=2, allow_reconnect=True, max_reconnect_attempts=1,
                                    reconnect_time_wait=0.5, error_cb=link.on_error,
                                    disconnected_cb=link.on_disconnected, reconnected_cb=link.on_reconnected,
                                    closed_cb=link.on_closed, **kw)
            nc.options["max_reconnect_attempts"] = -1
            link.state = "connected"
            return nc
        except Exception as exc:  # noqa: BLE001 - nats-py raises several unrelated types
            cause = link.last_error or exc
            text = f"{type(cause).__name__}: {cause}" if str(cause) else type(cause).__name__
            if any(w in text.lower() for w in ("authorization", "authentication", "permissions", "certificate")):
                raise DataSourceError(_without_secret(url), f"NATS refused the connection: {text}") from None
            if end is not None and loop.time() + delay > end:
                raise DataSourceError(_without_secret(url), f"cannot connect to NATS: {text}") from None
            link.state = "connecting"
            log.warning("NATS %s is not reachable (%s); retrying with back-off", _without_secret(url), text)
            await asyncio.sleep(delay)
            delay = min(delay * 2, 1.5)
