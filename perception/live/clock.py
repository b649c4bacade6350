"""One rig clock: a sensor's own time mapped onto the host's receive clock, with clock-jump detection.

For every packet (or image) the host knows its device time ``d`` and its receive time ``r`` (both ns).
``r - d = offset + latency`` with ``latency >= 0``, so the smallest ``r - d`` over the recent past is the
offset (plus the least latency, a fraction of a millisecond on a LAN). A sensor with PTP or GPS time gives
``d`` in Unix time already and its offset is just that least latency.

A clock jump shows as a sample far from the estimate: below it by more than ``jump_ns`` (the device time
leapt forward: a negative latency cannot happen) at once, or above it by more than ``jump_ns`` for
``confirm`` samples in a row received over ``confirm_ns`` (the device time went back: it stays late; a
sender catching up after a stall sends one burst, and the host's own stalls do not count because receive
times come from the kernel's socket timestamps where it has them). Either way the estimator
restarts from the new samples, the jump is counted, and the samples in doubt are reported as such
(``map`` returns None for them) so the caller drops them instead of mixing two time bases.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import numpy as np

__all__ = ["ClockSync"]


@dataclass
class ClockSync:
    """Offset estimator of one sensor (state: recent minima, jump counter).

    Args:
        window: samples the running minimum looks back over (old minima age out, so drift is followed).
        jump_ns: a sample this far from the estimate is a jump candidate (default 500 ms).
        confirm, confirm_ns: a backward jump is confirmed by this many samples in a row above the estimate by
            more than ``jump_ns``, received over at least ``confirm_ns`` (a sender that stalled and catches
            up sends its late packets in one burst; a clock that went back stays late).
    """

    window: int = 256
    jump_ns: int = 500_000_000
    confirm: int = 8
    confirm_ns: int = 1_000_000_000
    jumps: int = 0  # clock jumps detected
    doubtful: int = 0  # samples dropped while a jump was being confirmed

    def __post_init__(self) -> None:
        # the minimum of the last ``window`` samples in O(1): (sample number, sample), increasing in both
        self._mins: deque[tuple[int, int]] = deque()
        self._pushed = 0
        self._offset: int | None = None
        self._high = 0
        self._count = 0

    @property
    def offset_ns(self) -> int | None:
        """The current offset (receive - device), or None before the first sample."""
        return self._offset

    def _push(self, sample: int) -> int:
        """Add a sample to the running window; the window's minimum."""
        m, i = self._mins, self._pushed
        self._pushed = i + 1
        while m and m[-1][1] >= sample:
            m.pop()
        m.append((i, sample))
        if m[0][0] <= i - self.window:
            m.popleft()
        return m[0][1]

    def reset(self) -> None:
        """Forget the estimate (a device that reconnected may have rebooted its clock)."""
        self._mins.clear()
        self._offset = None
        self._high = 0

    def map(self, device_ns: int, recv_ns: int) -> int | None:
        """Feed one sample; its device time on the rig clock, or None when it must be dropped."""
        sample = recv_ns - device_ns
        if self._offset is not None:
            if sample < self._offset - self.jump_ns:
                self.jumps += 1
                self.reset()
            elif sample > self._offset + self.jump_ns:
                self._high += 1
                if self._high == 1:
                    self._high_since = recv_ns
                if self._high < self.confirm or recv_ns - self._high_since < self.confirm_ns:
                    self.doubtful += 1
                    return None
                self.jumps += 1
                self.reset()
            else:
                self._high = 0
        low = self._push(sample)
        self._count += 1
        if self._offset is None or sample < self._offset:
            self._offset = sample
        elif self._count % (self.window // 4 or 1) == 0:
            self._offset = low  # old minima age out, so a drifting clock is followed
        return device_ns + self._offset

    def batch_offset(self, lo: int, hi: int) -> int | None:
        """The offset for a batch of samples (receive - device) spanning ``[lo, hi]`` when all of them are within
        ``jump_ns`` of the estimate (the batch's minimum joins the running window), else None (nothing
        changed: such a batch goes through ``map`` one by one)."""
        if self._offset is None or self._high or lo < self._offset - self.jump_ns or hi > self._offset + self.jump_ns:
            return None
        self._offset = self._push(lo)  # the window holds batch minima: old ones age out
        return self._offset

    def map_many(self, device_ns: np.ndarray, recv_ns: np.ndarray) -> np.ndarray:
        """``map`` for many samples in order: (N,) rig times, -1 where a sample must be dropped.

        When every sample is within ``jump_ns`` of the estimate (the usual case) this is one vectorised step
        (the batch's minimum joins the running window); otherwise it falls back to ``map`` one by one.
        """
        d = np.asarray(device_ns, np.int64)
        samples = np.asarray(recv_ns, np.int64) - d
        if len(samples):
            off = self.batch_offset(int(samples.min()), int(samples.max()))
            if off is not None:
                return d + off
        out = np.empty(len(d), np.int64)
        for i, (dv, rv) in enumerate(zip(d.tolist(), np.asarray(recv_ns, np.int64).tolist(), strict=True)):
            m = self.map(dv, rv)
            out[i] = -1 if m is None else m
        return out
