"""An in-process stream (source -> runner -> hub -> server) as an async context manager.

    async with LocalStream(SimulatedSource(backend="walkers", rate_hz=50)) as s:
        async with StreamClient(s.url) as c: ...
        s.published   # every Published item the hub sent, by frame id (when keep=True)

Used by the tests, ``courtside bench stream`` and the demo.
"""

from __future__ import annotations

import asyncio

from server.app import StreamServer
from server.hub import Hub, Published
from server.metrics import Metrics
from server.runner import SourceRunner
from server.source import LiveSource

__all__ = ["LocalStream"]


class LocalStream:
    """Run ``source`` behind a StreamServer on ``host``:``port`` (0 = a free port).

    Args:
        source: the LiveSource (None: no runner; something else feeds ``hub``).
        hub: an existing hub (e.g. a NATS edge's) instead of a new one for ``source``.
        keep: remember every published item in ``published`` (tests compare clients against it).
        hub_options: passed to Hub (max_buffer, naive, ...).
        server_options: passed to StreamServer (token, origins, max_per_address, ...).
        recorder: passed to the runner.
        speed: passed to the runner.
        clock: a game clock (``perception.analytics.clock.GameClock``) for the runner, with ``/clock`` mounted
            (its control token: ``server_options``' control_token, else token).
    """

    def __init__(self, source: LiveSource | None, *, host: str = "127.0.0.1", port: int = 0, keep: bool = False,
                 hub_options: dict | None = None, server_options: dict | None = None, recorder=None,
                 speed: float = 1.0, hub: Hub | None = None, clock=None):
        self.source = source
        self.hub = hub or Hub(source.info, Metrics(), **(hub_options or {}))
        self.metrics = self.hub.metrics
        self.published: dict[int, Published] = {}
        if keep:
            inner = self.hub.publish

            def publish(item: Published) -> None:
                self.published[item.frame_id] = item
                inner(item)

            self.hub.publish = publish  # type: ignore[method-assign]
        self.host, self.port = host, port
        self.server_options = server_options or {}
        self.recorder, self.speed, self.clock = recorder, speed, clock
        self.runner: SourceRunner | None = None
        self.server: StreamServer | None = None

    @property
    def url(self) -> str:
        return self.server.url

    @property
    def http(self) -> str:
        return f"http://{self.server.host}:{self.server.port}"

    async def __aenter__(self) -> LocalStream:
        loop = asyncio.get_running_loop()
        if self.source is not None:
            self.runner = SourceRunner(self.source, self.hub, loop, recorder=self.recorder, speed=self.speed,
                                       clock=self.clock)
        self.server = StreamServer(self.hub, self.host, self.port, control=self.runner, **self._options())
        await self.server.start()
        if self.runner is not None:
            self.runner.start()
        return self

    def _options(self) -> dict:
        """The server options, with ``/clock`` added to the routes when there is a clock."""
        opts = dict(self.server_options)
        if self.clock is None:
            return opts
        from server.clockroute import clock_routes

        extra = opts.pop("routes", None)
        token = opts.get("control_token") or opts.get("token")

        def routes(hub: Hub) -> dict:
            base = (extra(hub) if callable(extra) else extra) or {}
            return {**base, **clock_routes(self.clock, token, replay=bool(hub.info.is_replay))}

        opts["routes"] = routes
        return opts

    async def __aexit__(self, *exc) -> None:
        if self.runner is not None:
            await asyncio.to_thread(self.runner.stop)
        await self.server.stop()

    async def wait_frames(self, n: int, timeout: float = 10.0) -> None:
        """Wait until the hub has published ``n`` frames."""
        deadline = loop_time() + timeout
        while self.hub.frames_published < n:
            if loop_time() > deadline:
                raise TimeoutError(f"only {self.hub.frames_published} of {n} frames in {timeout} s")
            await asyncio.sleep(0.01)


def loop_time() -> float:
    return asyncio.get_running_loop().time()
