"""One compiled loop that sends the same bytes to many sockets: the fan-out's kernel pass.

``send_all(fds, raw)`` calls libc's ``send(fd, raw, len, MSG_DONTWAIT | MSG_NOSIGNAL)`` once per file
descriptor from a numba-compiled loop (no Python object, no argument parsing and no GIL hand-off per viewer)
and returns what each call returned: the bytes the kernel took, or -1 (would block, or an error: the caller
hands those viewers to their transports, which retry and report errors their own way). Without numba (or with
``COURTSIDE_NO_NUMBA`` set) ``HAVE_COMPILED`` is false and the caller sends per socket from Python.

By default the same sends go through io_uring instead (``server.uringsend``: the same results, one system
call per 256 descriptors instead of one each); ``COURTSIDE_IO_URING=0`` keeps the loop above, which is also
used where the kernel refuses io_uring.

The caller must own every descriptor for the whole call (the hub runs it on the event loop's thread, after
checking in the same step that each connection is open and its transport not closing, so none can be closed
or reused meanwhile).
"""

from __future__ import annotations

import os
import socket

import numpy as np

__all__ = ["HAVE_COMPILED", "send_all", "send_path", "warm"]

_FLAGS = socket.MSG_DONTWAIT | socket.MSG_NOSIGNAL
URING_ENV = "COURTSIDE_IO_URING"
URING_DEFAULT = "1"  # measured lower in every side-by-side round (docs/bench/history/stream-workers.md)

try:  # pragma: no cover - exercised by whichever path is installed
    if os.environ.get("COURTSIDE_NO_NUMBA"):
        raise ImportError("COURTSIDE_NO_NUMBA is set")
    import numba
    from numba import types

    # ssize_t send(int fd, const void *buf, size_t len, int flags); the pointer passed as an integer
    _c_send = types.ExternalFunction("send", types.intp(types.int32, types.uintp, types.uintp, types.int32))

    @numba.njit(cache=True, nogil=True)
    def _send_loop(fds, buf, out):  # pragma: no cover - compiled
        ptr = buf.ctypes.data
        size = buf.shape[0]
        for i in range(fds.shape[0]):
            out[i] = _c_send(fds[i], ptr, size, _FLAGS)

    HAVE_COMPILED = True
except ImportError:  # pragma: no cover
    HAVE_COMPILED = False
    _send_loop = None


_warm = False


def uring_enabled() -> bool:
    """Whether ``send_all`` is asked to use io_uring (``COURTSIDE_IO_URING``: 1 on, the default; 0 off)."""
    return os.environ.get(URING_ENV, URING_DEFAULT).strip() not in ("", "0")


def _ring():
    """This process's io_uring sender when it is asked for and the kernel allows it, else None."""
    if _send_loop is None or not uring_enabled():
        return None
    from server.uringsend import sender

    return sender()


def send_path() -> str:
    """``io_uring``, ``send`` (the compiled per-socket loop) or ``python`` (no numba: per socket from Python)."""
    if _send_loop is None:
        return "python"
    return "io_uring" if _ring() is not None else "send"


def warm() -> None:
    """Load (or compile) the loop now, once per process: its first call otherwise takes ~1 s, which would
    stall the first frame a server or fan-out worker sends (with io_uring on: the ring and its loops too)."""
    global _warm
    if _send_loop is not None and not _warm:
        empty, one = np.empty(0, np.int32), np.frombuffer(b"\0", dtype=np.uint8)
        _send_loop(empty, one, np.empty(0, np.intp))  # as send_all calls it
        ring = _ring()
        if ring is not None:
            ring.send_all(np.array([-1], np.int32), b"\0", np.empty(1, np.intp))  # compiles its loops (EBADF)
        _warm = True


def send_all(fds: np.ndarray, raw: bytes) -> np.ndarray:
    """Send ``raw`` to each socket in ``fds`` (int32) without blocking: the per-descriptor return values."""
    out = np.empty(len(fds), dtype=np.intp)
    if not len(fds):
        return out
    if _send_loop is None:
        raise RuntimeError("server.sendloop: numba is not available (the caller sends per socket instead)")
    buf = np.frombuffer(raw, dtype=np.uint8)
    ring = _ring()
    if ring is None:
        _send_loop(fds, buf, out)
    elif not ring.send_all(fds, raw, out):  # refused by the kernel: the rest with send(2)
        from server.uringsend import PENDING

        left = np.flatnonzero(out == PENDING)
        if len(left):
            res = np.empty(len(left), dtype=np.intp)
            _send_loop(np.ascontiguousarray(fds[left]), buf, res)
            out[left] = res
    return out
