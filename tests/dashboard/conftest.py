"""Fixtures: a real in-process stream server (simulated walkers) on a free port, in its own thread."""

from __future__ import annotations

import asyncio
import threading

import pytest

from server.commands.common import page_routes
from server.local import LocalStream
from server.source import SimulatedSource


class ThreadStream:
    """`server.local.LocalStream` running on an event loop in a daemon thread."""

    def __init__(self, players: int = 6, seconds: float = 3.0, rate_hz: float = 10.0, speed: float = 1.0,
                 recorder=None, port: int = 0, clock=None, server_options: dict | None = None):
        self.source = SimulatedSource(players=players, seconds=seconds, backend="walkers", rate_hz=rate_hz)
        self.ready = threading.Event()
        self.recorder = recorder(self.source.info) if recorder is not None else None
        self.local: LocalStream | None = None
        self._stop: asyncio.Event | None = None
        self._loop: asyncio.AbstractEventLoop | None = None
        self.port, self.clock = port, clock
        self.server_options = {"routes": page_routes, **(server_options or {})}
        self._thread = threading.Thread(target=lambda: asyncio.run(self._main(speed)), daemon=True)
        self._thread.start()
        if not self.ready.wait(10):
            raise RuntimeError("the in-process stream server did not start")

    async def _main(self, speed: float) -> None:
        self._loop = asyncio.get_running_loop()
        self._stop = asyncio.Event()
        async with LocalStream(self.source, keep=True, speed=speed, recorder=self.recorder, port=self.port,
                               server_options=self.server_options, clock=self.clock) as s:
            self.local = s
            self.ready.set()
            await self._stop.wait()

    @property
    def url(self) -> str:
        return self.local.url

    @property
    def http(self) -> str:
        return self.local.http

    def close(self) -> None:
        if self._loop is not None and self._stop is not None and not self._loop.is_closed():
            try:
                self._loop.call_soon_threadsafe(self._stop.set)
            except RuntimeError:  # the loop closed in between
                pass
        self._thread.join(10)


@pytest.fixture
def stream():
    s = ThreadStream()
    yield s
    s.close()


@pytest.fixture(scope="session")
def stream_factory():
    """The `ThreadStream` class (for fixtures that need their own stream, e.g. with a recorder)."""
    return ThreadStream
