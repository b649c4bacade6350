"""Writing one pre-built WebSocket frame to many viewers: the hub's per-viewer send path.

Server frames are unmasked (RFC 6455 section 5.1), so the bytes on the wire are the same for every
viewer: a frame is serialised and framed once and each open connection without extensions
(compression is off) gets it as a plain write. The websockets protocol object sees no difference: it
keeps no state about sent data frames besides continuation, which is checked. The library still does
the handshake, reading, Ping / Pong and Close; connections with extensions fall back to
``websockets.broadcast``.

``fan_out`` is the hot loop (see docs/bench/history/stream-workers.md): each viewer's protocol, transport
and socket are looked up once per connection (``Client.link``); one Python pass checks the viewers (open,
write buffer), then the frame goes straight to every socket whose transport has nothing queued in one
compiled loop (``server.sendloop``); otherwise (a partial send, a TLS or non-selector transport) it goes to
``transport.write``, so bytes stay in order and the transport's buffer and error handling work as before.
"""

from __future__ import annotations

import socket

import numpy as np
import websockets
from websockets.protocol import State

from server.sendloop import HAVE_COMPILED, send_all, warm

__all__ = ["binary_frame", "link_of", "fan_out", "write_now", "write_shared", "write_broadcast", "warm"]

_OPEN = State.OPEN


def binary_frame(data: bytes) -> bytes:
    """An unmasked, final, uncompressed binary WebSocket frame of ``data`` (RFC 6455 section 5.2): the bytes
    ``websockets.frames.Frame(Opcode.BINARY, data).serialize(mask=False, extensions=[])`` gives, without
    building the object."""
    n = len(data)
    if n < 126:
        return bytes((0x82, n)) + data
    if n < 65536:
        return b"\x82\x7e" + n.to_bytes(2, "big") + data
    return b"\x82\x7f" + n.to_bytes(8, "big") + data


def link_of(conn) -> tuple:
    """``(protocol, transport, socket or None, plain, fd)`` of a connection: what ``fan_out`` needs of it.

    ``socket`` is the transport's own socket when it is a plain selector-loop socket (else None: TLS or
    another loop, written through the transport) and ``fd`` its descriptor (-1 without one); ``plain`` is
    False when the connection negotiated extensions (the shared frame would be wrong for it).
    """
    p, t = conn.protocol, conn.transport
    sock = getattr(t, "_sock", None)
    if not isinstance(sock, socket.socket):
        sock = None
    return p, t, sock, not p.extensions, sock.fileno() if sock is not None else -1


def fan_out(clients, data: bytes, limit: int, t_us: int) -> tuple[int, int]:
    """Send the binary message ``data`` to every open viewer in ``clients`` whose transport holds at most
    ``limit`` unsent bytes; the others skip it (latest-frame-wins) and count it in ``Client.dropped``.

    Two passes: the viewers are checked in Python, then the frame goes to every socket with nothing queued in
    one compiled loop (``server.sendloop``); what the kernel did not take goes to that viewer's transport. No
    socket can close in between: both passes run in one step of the event loop's thread, and only viewers
    whose transport is not closing are sent to. Without numba, each socket is sent to in the first pass.

    Returns ``(sent, dropped)``. Sets ``last_frame_us = t_us`` and counts ``sent`` on each viewer written to.
    """
    raw = binary_frame(data)
    direct: list | None = [] if HAVE_COMPILED else None
    sent = dropped = 0
    rest = None
    for c in clients:
        link = c.link
        if link is None:
            link = c.link = link_of(c.conn)
        p, t, sock, plain, _ = link
        if p.state is not _OPEN or p.expect_continuation_frame or t.is_closing():
            continue
        queued = t.get_write_buffer_size()
        if queued > limit:
            c.dropped += 1
            dropped += 1
            continue
        c.sent += 1
        c.last_frame_us = t_us
        sent += 1
        if not plain:
            rest = rest or []
            rest.append(c.conn)
        elif sock is None or queued:
            t.write(raw)
        elif direct is not None:
            direct.append(link)
        else:
            _send_one(sock, t, raw)
    if direct:
        _send_direct(direct, raw)
    if rest:
        websockets.broadcast(rest, data)
    return sent, dropped


def _send_direct(links: list, raw: bytes) -> None:
    """``raw`` to each link's socket in one compiled loop; the rest of a short or failed send to its transport
    (which buffers it, or reports the error as ``connection_lost``)."""
    res = send_all(np.fromiter((link[4] for link in links), dtype=np.int32, count=len(links)), raw)
    for i in np.flatnonzero(res != len(raw)).tolist():
        n = int(res[i])
        links[i][1].write(raw[n:] if n > 0 else raw)


def _send_one(sock, t, raw: bytes) -> None:
    """``raw`` straight to ``sock``; what it did not take (or an error) through its transport ``t``."""
    try:
        n = sock.send(raw)
    except (BlockingIOError, InterruptedError):
        n = 0
    except OSError:
        t.write(raw)  # the transport reports the error its own way (connection_lost)
        return
    if n < len(raw):
        t.write(raw[n:])


def write_now(transport, raw: bytes) -> bool:
    """Write ``raw`` to ``transport``: straight to its socket when nothing is queued before it (else, and for
    transports without a plain socket, ``transport.write``). Whether any of it went to the transport."""
    sock = getattr(transport, "_sock", None)
    if sock is None or transport.get_write_buffer_size() or not isinstance(sock, socket.socket):
        transport.write(raw)
        return True
    try:
        n = sock.send(raw)
    except (BlockingIOError, InterruptedError):
        n = 0
    except OSError:
        transport.write(raw)
        return True
    if n < len(raw):
        transport.write(raw[n:])
        return True
    return False


def write_shared(conns: list, data: bytes) -> None:
    """Send ``data`` to ``conns`` (open ones) as one pre-built WebSocket frame written to every transport
    (connections with extensions: ``websockets.broadcast``)."""
    raw = None
    rest = []
    for conn in conns:
        p = conn.protocol
        if p.state is not _OPEN or p.expect_continuation_frame:
            continue
        transport = conn.transport
        if transport.is_closing():
            continue
        if p.extensions:
            rest.append(conn)
            continue
        if raw is None:
            raw = binary_frame(data)
        if write_now(transport, raw):
            changed = getattr(conn, "changed", None)  # a watched connection (server.ready) has bytes queued now
            if changed is not None:
                changed()
    if rest:
        websockets.broadcast(rest, data)


def write_broadcast(conns: list, data: bytes) -> None:
    """Send ``data`` to ``conns`` with ``websockets.broadcast`` (one frame serialisation per viewer)."""
    websockets.broadcast(conns, data)
