"""A Python stream client: connect, read Hello + Snapshot, then Frames / Stats / Events.

    async with StreamClient("ws://127.0.0.1:8765/") as c:
        await c.subscribe(players=[3, 7], max_rate_hz=5)
        env = await c.next_frame()                # pb.Envelope with .frame
        arrays = codec.decode_frame(env.frame)    # numpy, metres

Used by the tests, the benches and (through ``latest``) anything that wants the live state.
"""

from __future__ import annotations

import asyncio
from dataclasses import dataclass, field

from websockets.asyncio.client import ClientConnection, connect

from perception.errors import ProtocolError
from proto import courtside_pb2 as pb
from server import codec
from server.access import install_redaction

__all__ = ["StreamClient", "ClientState"]


@dataclass
class ClientState:
    """What a client has seen so far."""

    hello: pb.Hello | None = None
    snapshot: pb.Snapshot | None = None
    frame: pb.Envelope | None = None  # the latest Frame envelope
    stats: pb.Stats | None = None
    events: list[pb.Event] = field(default_factory=list)
    errors: list[pb.Error] = field(default_factory=list)
    counts: dict[str, int] = field(default_factory=dict)
    last_sequence: int = 0
    roster: dict[int, pb.PlayerProfile] = field(default_factory=dict)  # Hello's, then Snapshot / Roster updates


class StreamClient:
    """One viewer connection.

    Args:
        url: ``ws://host:port/`` (add ``?token=...`` for a private stream).
        token: sent as ``Authorization: Bearer`` when given.
        open_timeout: handshake timeout, seconds.
    """

    def __init__(self, url: str, *, token: str | None = None, open_timeout: float = 5.0, origin: str | None = None,
                 ssl=None):
        self.url, self.token, self.open_timeout, self.origin = url, token, open_timeout, origin
        self.ssl = ssl  # an ssl.SSLContext for wss:// (server.tls.client_context), None: the default
        self.ws: ClientConnection | None = None
        self.state = ClientState()
        self._seq = 0

    async def connect(self) -> StreamClient:
        """Open the connection and read Hello and Snapshot.

        Raises:
            ProtocolError: the server did not start with Hello then Snapshot.
        """
        install_redaction()
        headers = {"Authorization": f"Bearer {self.token}"} if self.token else None
        self.ws = await connect(self.url, compression=None, open_timeout=self.open_timeout, max_size=2**22,
                                additional_headers=headers, origin=self.origin,
                                **({"ssl": self.ssl} if self.ssl is not None else {}))
        env = await self.recv()
        if env.WhichOneof("payload") != "hello":
            raise ProtocolError("envelope.payload", f"expected hello first, got {env.WhichOneof('payload')}")
        env = await self.recv()
        if env.WhichOneof("payload") != "snapshot":
            raise ProtocolError("envelope.payload", f"expected snapshot second, got {env.WhichOneof('payload')}")
        return self

    async def __aenter__(self) -> StreamClient:
        return await self.connect()

    async def __aexit__(self, *exc) -> None:
        await self.close()

    async def close(self) -> None:
        if self.ws is not None:
            await self.ws.close()

    async def recv(self, timeout: float | None = None) -> pb.Envelope:
        """The next message (any payload), also folded into ``state``."""
        data = await asyncio.wait_for(self.ws.recv(), timeout)
        env = codec.unpack(data)
        kind = env.WhichOneof("payload")
        st = self.state
        st.counts[kind] = st.counts.get(kind, 0) + 1
        st.last_sequence = env.sequence
        if kind == "hello":
            st.hello = env.hello
            st.roster = {int(p.player_id): p for p in env.hello.roster}
        elif kind == "snapshot":
            st.snapshot = env.snapshot
            st.roster.update({int(p.player_id): p for p in env.snapshot.roster})
            if env.snapshot.HasField("stats"):
                st.stats = env.snapshot.stats
        elif kind == "frame":
            st.frame = env
        elif kind == "stats":
            st.stats = env.stats
        elif kind == "event":
            st.events.append(env.event)
        elif kind == "error":
            st.errors.append(env.error)
        elif kind == "roster":
            st.roster.update({int(p.player_id): p for p in env.roster.players})
        return env

    async def next_frame(self, timeout: float | None = 5.0) -> pb.Envelope:
        """Skip to the next Frame message."""
        while True:
            env = await self.recv(timeout)
            if env.WhichOneof("payload") == "frame":
                return env

    async def send(self, payload) -> None:
        """Send one client payload (pb.Subscribe, pb.Ping, pb.Seek) in an Envelope."""
        self._seq += 1
        await self.ws.send(codec.pack(payload, sequence=self._seq))

    async def subscribe(self, *, channels=(), players=(), max_rate_hz: float = 0.0, joints: bool = True,
                        token: str = "") -> None:
        await self.send(pb.Subscribe(channels=list(channels), player_ids=list(players), max_rate_hz=max_rate_hz,
                                     joints_off=not joints, token=token))

    async def ping(self, nonce: int = 1, timeout: float = 5.0) -> tuple[float, float]:
        """Round trip and clock offset (server - client), both in seconds, from one Ping/Pong."""
        t0 = codec.now_us()
        await self.send(pb.Ping(client_time_us=t0, nonce=nonce))
        while True:
            env = await self.recv(timeout)
            if env.WhichOneof("payload") == "pong" and env.pong.nonce == nonce:
                t1 = codec.now_us()
                offset = ((env.pong.server_receive_time_us - t0) + (env.send_time_us - t1)) / 2
                return (t1 - t0) * 1e-6, offset * 1e-6
