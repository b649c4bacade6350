"""The dashboard's stream reader: one background thread per server process reading a `courtside serve`
stream into a `PositionHistory` (never calling Streamlit from the thread).

    reader = StreamReader("ws://127.0.0.1:8765/")
    reader.start()
    reader.status()        # ReaderStatus: state "waiting" | "live" | "lost", frames, last error
    reader.history         # PositionHistory of confirmed players

States: ``waiting`` = never connected yet (no server); ``live`` = connected and frames arrive;
``lost`` = was connected, the connection dropped (or no frame for ``stale_s``), reconnecting with backoff.
"""

from __future__ import annotations

import asyncio
import logging
import threading
import time
from dataclasses import dataclass

import numpy as np

from dashboard.history import ON_COURT_STATUSES, PositionHistory
from perception.errors import CourtsideError
from proto import courtside_pb2 as pb
from server import codec
from server.client import StreamClient

__all__ = ["StreamReader", "ReaderStatus", "roster_of", "court_of"]

log = logging.getLogger(__name__)


@dataclass
class ReaderStatus:
    """A snapshot of the reader's state for the views."""

    state: str  # "waiting" | "live" | "lost"
    url: str
    frames: int  # frames received since start
    connects: int  # successful connections
    last_error: str
    seconds_since_frame: float | None  # None: no frame yet
    game_id: str


def roster_of(hello: pb.Hello | None) -> dict[int, dict]:
    """player_id -> {"team", "number", "name"} from a Hello."""
    if hello is None:
        return {}
    return {int(p.player_id): {"team": int(p.team), "number": int(p.number), "name": p.name} for p in hello.roster}


def court_of(hello: pb.Hello | None) -> dict:
    """{"name", "length", "width", "lines": [(K, 2) arrays in metres]} from a Hello (a default court without)."""
    if hello is None or not hello.court.length_m:
        return {"name": "basketball", "length": 28.0, "width": 15.0, "lines": []}
    c = hello.court
    lines = [np.asarray(pl.xy_mm, np.float64).reshape(-1, 2) / 1000.0 for pl in c.lines]
    return {"name": c.name, "length": float(c.length_m), "width": float(c.width_m), "lines": lines}


class StreamReader:
    """Read one stream in a daemon thread, reconnecting forever.

    ``StreamReader.registry`` maps each started reader's URL to it (the latest one per URL), so a test or a
    benchmark in the same process can reach the reader a Streamlit app created.

    Args:
        url: ``ws://host:port/``.
        token: for a private stream.
        stale_s: no frame for this long while connected counts as lost.
        max_backoff_s: longest wait between reconnect attempts.
    """

    def __init__(self, url: str, *, token: str | None = None, stale_s: float = 3.0, max_backoff_s: float = 2.0):
        self.url, self.token = url, token
        self.stale_s, self.max_backoff_s = float(stale_s), float(max_backoff_s)
        self.history = PositionHistory()
        self.hello: pb.Hello | None = None
        self.stats: pb.Stats | None = None  # the latest Stats message from the server
        self.frames = 0
        self.connects = 0
        self.errors = 0
        self.last_error = ""
        self._connected = False
        self._last_frame = None  # monotonic time of the last frame
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._lock = threading.Lock()

    registry: dict[str, StreamReader] = {}

    def start(self) -> StreamReader:
        """Start the thread (idempotent)."""
        StreamReader.registry[self.url] = self
        if self._thread is None or not self._thread.is_alive():
            self._stop.clear()
            self._thread = threading.Thread(target=self._main, name=f"courtside-dashboard-reader {self.url}",
                                            daemon=True)
            self._thread.start()
        return self

    def stop(self, timeout: float = 5.0) -> None:
        """Ask the thread to end and wait for it."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout)

    @property
    def rate_hz(self) -> float:
        return float(self.hello.rate_hz) if self.hello is not None and self.hello.rate_hz else 10.0

    def status(self) -> ReaderStatus:
        """The current state (see the module docstring)."""
        with self._lock:
            since = None if self._last_frame is None else time.monotonic() - self._last_frame
            if self.connects == 0:
                state = "waiting"
            elif self._connected and (since is None or since <= self.stale_s):
                state = "live"
            else:
                state = "lost"
            return ReaderStatus(state, self.url, self.frames, self.connects, self.last_error, since,
                                self.hello.game_id if self.hello is not None else "")

    # -- the thread ----------------------------------------------------------------------------
    def _main(self) -> None:
        asyncio.run(self._loop())

    async def _loop(self) -> None:
        backoff = 0.2
        while not self._stop.is_set():
            try:
                async with StreamClient(self.url, token=self.token, open_timeout=3.0) as client:
                    self._on_connect(client)
                    backoff = 0.2
                    await self._read(client)
            except Exception as exc:  # noqa: BLE001 - any failure: count it, back off, reconnect
                with self._lock:
                    self.errors += 1
                    self.last_error = f"{type(exc).__name__}: {exc}"
                log.info("stream %s: %s; reconnecting in %.1f s", self.url, self.last_error, backoff)
            with self._lock:
                self._connected = False
            if self._stop.wait(backoff):
                break
            backoff = min(self.max_backoff_s, backoff * 2)

    def _on_connect(self, client: StreamClient) -> None:
        hello = client.state.hello
        court = court_of(hello)
        same = (self.hello is not None and hello.game_id == self.hello.game_id
                and hello.start_time_us == self.hello.start_time_us)
        if not same:
            self.history.reset((court["length"], court["width"]))
        with self._lock:
            self.hello = hello
            self.connects += 1
            self._connected = True
            if client.state.stats is not None:
                self.stats = client.state.stats

    async def _read(self, client: StreamClient) -> None:
        while not self._stop.is_set():
            try:
                env = await client.recv(timeout=0.5)
            except asyncio.TimeoutError:
                continue
            kind = env.WhichOneof("payload")
            if kind == "frame":
                self._on_frame(env.frame, env.capture_time_us)
            elif kind == "stats":
                with self._lock:
                    self.stats = env.stats
            elif kind == "hello":
                raise CourtsideError("a second Hello on one connection")

    def _on_frame(self, frame: pb.Frame, t_us: int) -> None:
        try:
            arr = codec.decode_frame(frame)
            keep = np.isin(arr.status, ON_COURT_STATUSES)
            self.history.append(t_us, arr.frame_id, arr.ids[keep], arr.position[keep, :2])
        except CourtsideError as exc:
            with self._lock:
                self.errors += 1
                self.last_error = str(exc)
            return
        with self._lock:
            self.frames += 1
            self._last_frame = time.monotonic()
