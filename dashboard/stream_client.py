"""The dashboard's stream reader: one background thread per server process reading a `courtside serve`
stream into a `PositionHistory` (never calling Streamlit from the thread).

    reader = StreamReader("ws://127.0.0.1:8765/")
    reader.start()
    reader.status()        # ReaderStatus: state "waiting" | "live" | "lost" | "ended", frames, data age, clock
    reader.history         # PositionHistory of confirmed players (what this reader received)
    reader.totals          # ServerTotals: the server's running totals (/stats.json, polled), whole game

States: ``waiting`` = never connected yet (no server); ``live`` = connected and frames arrive;
``lost`` = was connected, the connection dropped (or no frame for ``stale_s``), reconnecting with backoff;
``ended`` = a replay reached its last frame, or no frame for ``end_after_s`` (the numbers are final; the
reader still retries, and a new game makes it live again).

Besides the WebSocket, the reader polls the server's ``/stats.json`` (same host and port, the token passed
as ``?token=``) every ``poll_s``: those are the server's running totals since the game began, so a reader
started late shows the whole game.
"""

from __future__ import annotations

import asyncio
import json
import logging
import threading
import time
import urllib.request
from dataclasses import dataclass
from urllib.parse import quote, urlsplit, urlunsplit

import numpy as np

from dashboard.history import ON_COURT_STATUSES, PositionHistory
from dashboard.totals import ServerTotals, team_entries
from perception.errors import CourtsideError
from proto import courtside_pb2 as pb
from server import codec
from server.client import StreamClient

__all__ = ["StreamReader", "ReaderStatus", "roster_of", "court_of", "stats_url"]

log = logging.getLogger(__name__)


@dataclass
class ReaderStatus:
    """A snapshot of the reader's state for the views."""

    state: str  # "waiting" | "live" | "lost"
    url: str
    frames: int  # frames received since start
    connects: int  # successful connections
    last_error: str
    seconds_since_frame: float | None  # None: no frame yet (the age of the newest data)
    game_id: str
    clock_s: float | None = None  # game clock: seconds from the game's first frame to the latest Stats
    totals_error: str = ""  # the last failure polling /stats.json ("" when the last poll worked)


def roster_of(hello: pb.Hello | None) -> dict[int, dict]:
    """player_id -> {"team", "number", "name", "kit_rgb"} from a Hello."""
    if hello is None:
        return {}
    return {int(p.player_id): {"team": int(p.team), "number": int(p.number), "name": p.name,
                               "kit_rgb": int(p.kit_rgb)} for p in hello.roster}


def stats_url(ws_url: str, token: str | None = None) -> str:
    """``http(s)://host:port/stats.json[?token=...]`` of a ``ws(s)://host:port/...`` stream URL."""
    parts = urlsplit(ws_url)
    scheme = "https" if parts.scheme == "wss" else "http"
    query = f"token={quote(token, safe='')}" if token else ""
    return urlunsplit((scheme, parts.netloc, "/stats.json", query, ""))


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
        end_after_s: no frame for this long counts as the game ended.
        poll_s: period of the ``/stats.json`` poll (0: no poll).
    """

    def __init__(self, url: str, *, token: str | None = None, stale_s: float = 3.0, max_backoff_s: float = 2.0,
                 end_after_s: float = 30.0, poll_s: float = 1.0):
        self.url, self.token = url, token
        self.stale_s, self.max_backoff_s = float(stale_s), float(max_backoff_s)
        self.end_after_s, self.poll_s = float(end_after_s), float(poll_s)
        self.totals = ServerTotals()
        self.totals_error = ""
        self.heatmaps: dict[int, np.ndarray] = {}  # the server's whole-game heatmaps (Stats carry them every 10 s)
        self._last_t_us: int | None = None  # capture time of the newest frame
        self.history = PositionHistory()
        self.hello: pb.Hello | None = None
        self.announced: dict[int, pb.PlayerProfile] = {}  # roster entries since Hello that name a team
        self.stats: pb.Stats | None = None  # the latest Stats message from the server
        self.game_clock = None  # the game clock of the latest Stats (a ClockState), None without one
        self._period = -1  # the clock period frames are stamped with (0: out of play, -1: no clock)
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
            end_us = int(self.hello.end_time_us) if self.hello is not None else 0
            at_end = bool(end_us) and self._last_t_us is not None and \
                self._last_t_us >= end_us - int(1e6 / self.rate_hz)
            if self.connects == 0:
                state = "waiting"
            elif at_end or (since is not None and since > self.end_after_s):
                state = "ended"
            elif self._connected and (since is None or since <= self.stale_s):
                state = "live"
            else:
                state = "lost"
            return ReaderStatus(state, self.url, self.frames, self.connects, self.last_error, since,
                                self.hello.game_id if self.hello is not None else "", self.totals.elapsed_s,
                                self.totals_error)

    def server_totals(self) -> tuple[list[dict], dict]:
        """The server's whole-game player rows and {"frame_id", "clock_s", "restarts", "game_id", "game_clock",
        "periods"} (a copy; ``game_clock`` and ``periods`` as in ``/stats.json``, None without)."""
        with self._lock:
            doc = self.totals.doc or {}
            return self.totals.players(), {"frame_id": doc.get("frame_id"), "clock_s": self.totals.elapsed_s,
                                           "restarts": self.totals.restarts, "game_id": self.totals.game_id,
                                           "game_clock": doc.get("game_clock"), "periods": doc.get("periods")}

    # -- the thread ----------------------------------------------------------------------------
    def _main(self) -> None:
        asyncio.run(self._both())

    async def _both(self) -> None:
        tasks = [self._loop()] + ([self._poll_totals()] if self.poll_s > 0 else [])
        await asyncio.gather(*tasks)

    async def _poll_totals(self) -> None:
        """Fetch ``/stats.json`` every ``poll_s`` into `totals` (a failure is kept in `totals_error`)."""
        url = stats_url(self.url, self.token)
        while not self._stop.is_set():
            try:
                doc = await asyncio.to_thread(_get_json, url, self.token)
                with self._lock:
                    self.totals.update(doc)
                    self.totals_error = ""
            except Exception as exc:  # noqa: BLE001 - any failure: keep the totals so far, try again
                with self._lock:
                    self.totals_error = f"{url}: {type(exc).__name__}: {exc}"
            await asyncio.to_thread(self._stop.wait, self.poll_s)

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
            if not same:
                self.heatmaps = {}
            self.hello = hello
            self.announced = {}
            self.connects += 1
            self._connected = True
        self._on_roster(client.state.roster.values())
        if client.state.stats is not None:
            self._on_stats(client.state.stats)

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
                self._on_stats(env.stats, env.capture_time_us)
            elif kind == "roster":
                self._on_roster(env.roster.players)
            elif kind == "hello":
                raise CourtsideError("a second Hello on one connection")

    def _on_roster(self, players) -> None:
        """Keep the entries that name a team (``team_entries``: e.g. the live kit-colour teams)."""
        with self._lock:
            self.announced.update(team_entries(players))

    def roster(self) -> dict[int, dict]:
        """``roster_of`` the Hello with the teams and kits announced since over it."""
        with self._lock:
            out, announced = roster_of(self.hello), dict(self.announced)
        for pid, p in announced.items():
            entry = out.setdefault(pid, {"team": 3, "number": 0, "name": "", "kit_rgb": 0})
            entry["team"], entry["kit_rgb"] = int(p.team), int(p.kit_rgb) or entry["kit_rgb"]
        return out

    def _on_stats(self, msg: pb.Stats, t_us: int = 0) -> None:
        """Keep the latest Stats, its game clock and each player's latest heatmap (only some Stats carry them)."""
        clock = None
        try:
            grids = {pid: s.heatmap for pid, s in codec.decode_stats(msg).items() if s.heatmap is not None}
            clock = codec.decode_clock(msg, t_us)
        except CourtsideError as exc:
            grids = {}
            with self._lock:
                self.errors += 1
                self.last_error = str(exc)
        with self._lock:
            self.stats = msg
            self.heatmaps.update(grids)
            if clock is not None:
                self.game_clock = clock
                self._period = clock.period if clock.in_play else 0

    def server_heatmaps(self) -> dict[int, np.ndarray]:
        """player_id -> the server's latest whole-game heatmap (seconds per bin, (nx, ny)); a copy."""
        with self._lock:
            return dict(self.heatmaps)

    def _on_frame(self, frame: pb.Frame, t_us: int) -> None:
        try:
            arr = codec.decode_frame(frame)
            keep = np.isin(arr.status, ON_COURT_STATUSES)
            self.history.append(t_us, arr.frame_id, arr.ids[keep], arr.position[keep, :2], self._period)
        except CourtsideError as exc:
            with self._lock:
                self.errors += 1
                self.last_error = str(exc)
            return
        with self._lock:
            self.frames += 1
            self._last_frame = time.monotonic()
            self._last_t_us = int(t_us)


def _get_json(url: str, token: str | None) -> dict:
    """GET ``url`` as JSON (2 s timeout; the token also as a Bearer header)."""
    req = urllib.request.Request(url, headers={"Authorization": f"Bearer {token}"} if token else {})
    with urllib.request.urlopen(req, timeout=2.0) as r:  # noqa: S310 - the stream's own host
        doc = json.loads(r.read())
    if not isinstance(doc, dict) or not isinstance(doc.get("players"), list):
        raise ValueError("not a /stats.json document")
    return doc
