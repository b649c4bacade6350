"""The viewers a frame can go to without a look at them: connections that report their own changes.

A quiet frame reaches most viewers unchanged since the last one: open, default subscription, nothing queued
in their transport. ``WatchedConnection`` reports every event that could change that (data received, which
may carry a Close or a Subscribe; anything the library writes through the transport, Close frames included;
end of stream; flow control; connection lost, which comes before asyncio closes the socket), and the hub
reports a subscription change or a write of its own that left bytes queued. ``ReadyViewers`` keeps those
viewers' descriptors in one array, so the fan-out sends to them in one compiled call (``server.sendloop``)
and touches no viewer object; a viewer that reports a change leaves the array before the next send and is
checked in Python (``server.fanwrite.fan_out``) until a frame finds it clean again.

Why no descriptor in the array can be closed or reused when it is sent to: asyncio calls the protocol's
``connection_lost`` before it closes the socket, that call reports, and the hub takes every reported viewer
out (``settle``) at the start of each publish, on the loop's thread, before the send. Why no frame follows a
Close: the library writes a Close frame (its own or the reply to the viewer's) only through ``send_data``,
which reports first, and a Close from the viewer arrives through ``data_received``. A transport aborted
without either (a read error) is already reset: what the send loop writes to it fails in the kernel.
"""

from __future__ import annotations

import os

import numpy as np
from websockets.asyncio.server import ServerConnection
from websockets.protocol import State

from server.sendloop import send_all

__all__ = ["WatchedConnection", "ReadyViewers", "PROMPT_CLOSE"]

# COURTSIDE_PROMPT_CLOSE=1: close the TCP connection as soon as the closing handshake is complete, and return
# from close() at once on a closed connection (see WatchedConnection). Off by default: ~7-11 % of a close's CPU,
# ~1 % of `bench stream`'s figure, within its spread (docs/bench/history/stream-workers.md, "Session 25
# (stream)"); off keeps websockets' own way: a half-close, the socket closed at the viewer's end of stream.
PROMPT_CLOSE = os.environ.get("COURTSIDE_PROMPT_CLOSE", "0") == "1"


class WatchedConnection(ServerConnection):
    """A websockets server connection that calls ``watcher(self)`` once before its state can change.

    ``watcher`` is set by ``ReadyViewers.admit`` and cleared when it fires (the viewer is checked again
    before it is admitted again).
    """

    watcher = None

    def changed(self) -> None:
        """Report a change (the hub calls it after writing something that stayed queued)."""
        w = self.watcher
        if w is not None:
            self.watcher = None
            w(self)

    def data_received(self, data: bytes) -> None:
        self.changed()
        super().data_received(data)
        if PROMPT_CLOSE and self.protocol.state is State.CLOSING and self.handshake_done():
            self.transport.close()  # sends what is queued (the Close reply) first

    def handshake_done(self) -> bool:
        """Whether both Close frames have been exchanged and this end's stream is finished (RFC 6455 §7.1.1:
        after both sending and receiving a Close, "the server MUST close the underlying TCP connection
        immediately"). websockets half-closes there and waits for the viewer's end of stream before it
        closes the socket: one more read event, ``recv`` and end-of-stream pass per viewer, for nothing the
        server still needs."""
        p = self.protocol
        return p.close_rcvd is not None and p.close_sent is not None and p.eof_sent

    async def close(self, code: int = 1000, reason: str = "") -> None:
        """websockets' ``close``; with ``PROMPT_CLOSE`` it returns at once on a connection already closed
        (the handler ends with it; the library's own path enters a send context, a timeout and a shield to
        find that out and raises and catches a ``ConnectionClosed``)."""
        if PROMPT_CLOSE and self.protocol.state is State.CLOSED and self.connection_lost_waiter.done():
            return
        await super().close(code, reason)

    def eof_received(self) -> None:
        self.changed()
        return super().eof_received()

    def send_data(self) -> None:
        self.changed()
        super().send_data()

    def connection_lost(self, exc: Exception | None) -> None:
        self.changed()
        super().connection_lost(exc)

    def pause_writing(self) -> None:
        self.changed()
        super().pause_writing()

    def resume_writing(self) -> None:
        self.changed()
        super().resume_writing()


class ReadyViewers:
    """Viewers known to be open, plain (default subscription, no extensions, a plain socket) and with nothing
    queued, with their descriptors in one int32 array in step with ``clients``.

    Frames sent from here are counted in bulk; a viewer's ``sent`` and ``last_frame_us`` are brought up to
    date when it leaves (``settle`` / ``drop``).
    """

    def __init__(self) -> None:
        self.clients: list = []
        self.members: set = set()  # the same clients, as a set
        self.fds = np.empty(64, dtype=np.int32)
        self.pos: dict[object, int] = {}  # conn -> index in clients / fds
        self.pending: list = []  # connections that reported a change since the last settle
        self.frames = 0  # frames sent to the whole array so far
        self.last_us = 0  # capture time of the last of them
        self._base: dict[object, int] = {}  # conn -> self.frames when it was admitted

    def __len__(self) -> int:
        return len(self.clients)

    def __contains__(self, client) -> bool:
        return client.conn in self.pos

    def admit(self, client, fd: int) -> None:
        """Add ``client`` (checked clean by the caller in this step) with socket descriptor ``fd``."""
        conn = client.conn
        if conn in self.pos:
            return
        n = len(self.clients)
        if n == len(self.fds):
            self.fds = np.concatenate([self.fds, np.empty(n, dtype=np.int32)])
        self.fds[n] = fd
        self.clients.append(client)
        self.members.add(client)
        self.pos[conn] = n
        self._base[conn] = self.frames
        conn.watcher = self.pending.append

    def drop(self, client) -> bool:
        """Remove ``client`` if it is here (its counters brought up to date): whether it was."""
        conn = client.conn
        i = self.pos.pop(conn, None)
        if i is None:
            return False
        conn.watcher = None
        n = self.frames - self._base.pop(conn)
        if n:
            client.sent += n
            client.last_frame_us = self.last_us
        last = len(self.clients) - 1
        if i != last:
            moved = self.clients[last]
            self.clients[i] = moved
            self.fds[i] = self.fds[last]
            self.pos[moved.conn] = i
        self.clients.pop()
        self.members.discard(client)
        return True

    def settle(self) -> None:
        """Remove every viewer that reported a change (it is checked in Python again)."""
        if not self.pending:
            return
        for conn in self.pending:
            i = self.pos.get(conn)
            if i is not None:
                self.drop(self.clients[i])
        self.pending.clear()

    def send(self, raw: bytes, t_us: int) -> int:
        """``raw`` (a whole WebSocket frame) to every viewer here: how many. A viewer whose socket did not
        take all of it has the rest written to its transport (which buffers it, or reports the error as
        ``connection_lost``) and leaves."""
        n = len(self.clients)
        if not n:
            return 0
        res = send_all(self.fds[:n], raw)
        self.frames += 1
        self.last_us = t_us
        short = np.flatnonzero(res != len(raw)).tolist()
        if short:
            out = [self.clients[i] for i in short]
            for i, client in zip(short, out, strict=True):
                k = int(res[i])
                client.link[1].write(raw[k:] if k > 0 else raw)
            for client in out:
                self.drop(client)
        return n
