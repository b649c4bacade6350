"""The fan-out's kernel pass as one io_uring submission: the same bytes to many sockets, one system call.

``UringSender.send_all(fds, raw)`` writes one ``IORING_OP_SEND`` entry per descriptor (``MSG_DONTWAIT |
MSG_NOSIGNAL``, so a full socket answers ``-EAGAIN`` at once instead of being polled) into the ring from a
numba-compiled loop, submits them all with one ``io_uring_enter`` that also waits for their completions,
and reads each completion's result into the caller's array: the bytes the kernel took, or -1 (the caller
hands those viewers to their transports, as with ``server.sendloop``). Per viewer this saves the system
call's entry and exit, which on this VM's mitigated kernel is a large part of a small send (see
docs/bench/history/stream-workers.md, "Session 24 (stream)").

The ring is the kernel's own interface (``io_uring_setup(2)``, ``io_uring_enter(2)``, the ring layout of
``<linux/io_uring.h>``), set up once per process on first use. Where the kernel refuses it (too old,
``kernel.io_uring_disabled``, a container's seccomp filter) ``available()`` is False and the caller keeps
the per-socket ``send`` loop. Its buffer and descriptors are used only inside one call: every entry
submitted has completed before ``send_all`` returns, so the caller's guarantee that no descriptor closes
during the call (``server.sendloop``) covers it too.
"""

from __future__ import annotations

import ctypes
import errno
import logging
import mmap
import os
import socket
import threading

import numpy as np

__all__ = ["PENDING", "UringSender", "available", "sender"]

log = logging.getLogger(__name__)

_SYS_SETUP, _SYS_ENTER = 425, 426  # x86-64 and arm64 alike (the io_uring numbers are shared)
_OP_SEND = 26  # IORING_OP_SEND
_ENTER_GETEVENTS = 1
_FEAT_SINGLE_MMAP = 1
_OFF_SQES = 0x10000000
_FLAGS = socket.MSG_DONTWAIT | socket.MSG_NOSIGNAL
_RETRY = (errno.EINTR, errno.EAGAIN, errno.EBUSY)
PENDING = -2  # in ``out``: not sent (the ring was refused before it)
_RING_ENTRIES = 256  # sends per submission; more go in several, with a preemption point between

try:  # pragma: no cover - exercised by whichever path is installed
    if os.environ.get("COURTSIDE_NO_NUMBA"):
        raise ImportError("COURTSIDE_NO_NUMBA is set")
    import numba

    @numba.njit(cache=True, nogil=True)
    def _fill(sq32, sq64, sq_tail, mask, fds, start, count, ptr, size):  # pragma: no cover - compiled
        """Write ``count`` send entries (descriptors ``fds[start:start + count]``) at the ring's tail."""
        tail = sq_tail[0]
        for k in range(count):
            slot = (tail + k) & mask
            w = slot * 16  # 64-byte entries as uint32 words
            sq32[w] = _OP_SEND  # opcode; flags, ioprio 0
            sq32[w + 1] = fds[start + k]
            sq64[slot * 8 + 2] = ptr  # addr
            sq32[w + 6] = size  # len
            sq32[w + 7] = _FLAGS  # msg_flags
            sq64[slot * 8 + 4] = start + k  # user_data: the descriptor's index
        sq_tail[0] = (tail + count) & 0xFFFFFFFF  # the ring's indices are u32 and wrap

    @numba.njit(cache=True, nogil=True)
    def _reap(cq64, cq32, cq_head, cq_tail, mask, out):  # pragma: no cover - compiled
        """Results of the completions posted so far into ``out`` (by user_data); how many."""
        head = np.int64(cq_head[0])
        tail = np.int64(cq_tail[0])
        n = 0
        while head != tail:
            slot = head & mask
            res = np.int32(cq32[slot * 4 + 2])
            out[cq64[slot * 2]] = res if res >= 0 else -1
            head = (head + 1) & 0xFFFFFFFF  # u32, wraps with the kernel's tail
            n += 1
        cq_head[0] = head
        return n

    _COMPILED = True
except ImportError:  # pragma: no cover
    _COMPILED = False

_libc = ctypes.CDLL(None, use_errno=True)
_libc.syscall.restype = ctypes.c_long
_ENTER, _GETEVENTS, _ZERO = ctypes.c_long(_SYS_ENTER), ctypes.c_long(_ENTER_GETEVENTS), ctypes.c_long(0)


class UringSender:
    """One submission and completion ring of this process, for the fan-out's sends."""

    def __init__(self, entries: int = _RING_ENTRIES) -> None:
        params = (ctypes.c_uint32 * 30)()
        fd = _libc.syscall(ctypes.c_long(_SYS_SETUP), ctypes.c_long(entries), params)
        if fd < 0:
            e = ctypes.get_errno()
            raise OSError(e, f"io_uring_setup: {os.strerror(e)}")
        self.fd = fd
        p = np.frombuffer(params, dtype=np.uint32).copy()
        if not p[5] & _FEAT_SINGLE_MMAP:
            os.close(fd)
            raise OSError(errno.ENOSYS, "io_uring without IORING_FEAT_SINGLE_MMAP (kernel older than 5.4)")
        self.sq_entries, self.cq_entries = int(p[0]), int(p[1])
        sq_off, cq_off = p[10:20], p[20:30]
        size = max(int(sq_off[6]) + self.sq_entries * 4, int(cq_off[5]) + self.cq_entries * 16)
        self._ring = mmap.mmap(
            fd,
            size,
            mmap.MAP_SHARED | getattr(mmap, "MAP_POPULATE", 0),
            mmap.PROT_READ | mmap.PROT_WRITE,
            offset=0,
        )
        self._sqes = mmap.mmap(
            fd,
            self.sq_entries * 64,
            mmap.MAP_SHARED | getattr(mmap, "MAP_POPULATE", 0),
            mmap.PROT_READ | mmap.PROT_WRITE,
            offset=_OFF_SQES,
        )
        ring = np.frombuffer(self._ring, dtype=np.uint32)
        self.sq_tail = ring[sq_off[1] // 4 :][:1]
        self.sq_mask = int(ring[sq_off[2] // 4])
        ring[sq_off[6] // 4 :][: self.sq_entries] = np.arange(
            self.sq_entries, dtype=np.uint32
        )  # slot i -> entry i
        self.cq_head, self.cq_tail = ring[cq_off[0] // 4 :][:1], ring[cq_off[1] // 4 :][:1]
        self.cq_mask = int(ring[cq_off[2] // 4])
        cqes = np.frombuffer(self._ring, dtype=np.uint8)[int(cq_off[5]) :][: self.cq_entries * 16]
        self.cq64, self.cq32 = cqes.view(np.uint64), cqes.view(np.uint32)
        sq = np.frombuffer(self._sqes, dtype=np.uint8)
        sq[:] = 0
        self.sq32, self.sq64 = sq.view(np.uint32), sq.view(np.uint64)
        self.pid = os.getpid()
        self.lock = threading.Lock()
        self.broken = False

    def send_all(self, fds: np.ndarray, raw: bytes, out: np.ndarray) -> bool:
        """Send ``raw`` to each socket in ``fds`` (int32) without blocking; each call's result into ``out``
        (intp): the bytes taken, or -1 (would block, or an error). False when the kernel refused a submission
        (the ring is then closed for good): the descriptors not sent to have ``PENDING`` in ``out``."""
        buf = np.frombuffer(raw, dtype=np.uint8)
        ptr, n = buf.ctypes.data, len(fds)
        step = min(self.sq_entries, self.cq_entries)
        out[:n] = PENDING
        with self.lock:
            if self.broken:
                return False
            for start in range(0, n, step):
                count = min(step, n - start)
                _fill(self.sq32, self.sq64, self.sq_tail, self.sq_mask, fds, start, count, ptr, len(buf))
                if not self._submit_and_reap(count, out):
                    return False
        return True

    def _enter(self, to_submit: int, wait: int) -> int:
        """``io_uring_enter``: submit ``to_submit`` entries, then wait for ``wait`` completions; the number
        submitted, or -errno."""
        flags = _GETEVENTS if wait else _ZERO
        ret = _libc.syscall(
            _ENTER, ctypes.c_long(self.fd), ctypes.c_long(to_submit), ctypes.c_long(wait), flags, None, _ZERO
        )
        return ret if ret >= 0 else -ctypes.get_errno()

    def _submit_and_reap(self, count: int, out: np.ndarray) -> bool:
        """Submit the ``count`` entries just written, then wait until each submitted one has completed (sends
        that do not wait complete inside the submitting call, so the wait is rarely needed). False, with the
        ring closed, when the kernel refused to take entries: those were not sent."""
        submitted = done = 0
        while submitted < count:  # the kernel stops a submission at an entry it fails (a bad descriptor)
            ret = self._enter(count - submitted, 0)
            if ret < 0 and -ret not in _RETRY:
                self.broken = True  # the entries left in the ring are never submitted
                log.warning(
                    "io_uring_enter refused a submission (%s); sending with send(2) from now on",
                    os.strerror(-ret),
                )
                break
            submitted += max(ret, 0)
            done += _reap(self.cq64, self.cq32, self.cq_head, self.cq_tail, self.cq_mask, out)
        while done < submitted:
            ret = self._enter(0, submitted - done)
            if ret < 0 and -ret not in _RETRY:
                raise RuntimeError(
                    f"io_uring_enter: waiting for sends already submitted: {os.strerror(-ret)}"
                )
            done += _reap(self.cq64, self.cq32, self.cq_head, self.cq_tail, self.cq_mask, out)
        return not self.broken

    def close(self) -> None:
        """Unmap the ring and close it (the ring is not usable after)."""
        with self.lock:
            self.broken = True
            self.sq_tail = self.cq_head = self.cq_tail = self.cq64 = self.cq32 = self.sq32 = self.sq64 = None
            self._ring.close()  # no numpy view of it is left
            self._sqes.close()
            os.close(self.fd)


_sender: UringSender | None = None
_failed_pid = -1


def sender() -> UringSender | None:
    """This process's ring (made on first use), or None where io_uring or numba is not available."""
    global _sender, _failed_pid
    pid = os.getpid()
    if _sender is not None and _sender.pid == pid and not _sender.broken:
        return _sender
    if not _COMPILED or _failed_pid == pid:
        return None
    if _sender is not None and _sender.pid == pid:  # refused a submission
        _failed_pid = pid
        return None
    try:
        _sender = UringSender()
    except (OSError, ValueError):
        _failed_pid, _sender = pid, None
    return _sender


def available() -> bool:
    """Whether this process can send through io_uring."""
    return sender() is not None
