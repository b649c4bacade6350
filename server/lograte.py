"""Log hygiene: a repeated warning or error is logged once per kind per period, then with a count.

``RateLimit`` is a logging filter keyed by (logger, level, message template): the first record of a kind
passes; later ones within ``period_s`` are counted and dropped; the first one after the period passes
with `` (N more like this in the last 60 s)`` appended. Records below WARNING always pass. The server
installs it on its own and the websockets / nats loggers (``install``), so ten clients that ping-flood
and reset write a handful of lines, not thousands.
"""

from __future__ import annotations

import logging
import threading
import time

__all__ = ["RateLimit", "install"]


class RateLimit(logging.Filter):
    """Once per (logger, level, template) per ``period_s``, with the count of those dropped meanwhile."""

    def __init__(self, period_s: float = 60.0, clock=time.monotonic):
        super().__init__()
        self.period_s, self.clock = period_s, clock
        self._seen: dict[tuple, list] = {}  # kind -> [time of the last line logged, records dropped since]
        self._lock = threading.Lock()

    def filter(self, record: logging.LogRecord) -> bool:
        if record.levelno < logging.WARNING:
            return True
        kind = (record.name, record.levelno, str(record.msg))
        now = self.clock()
        with self._lock:
            state = self._seen.get(kind)
            if state is None or now - state[0] >= self.period_s:
                dropped = state[1] if state else 0
                self._seen[kind] = [now, 0]
                if len(self._seen) > 4096:  # bound the memory of many distinct templates
                    self._seen.pop(next(iter(self._seen)))
            else:
                state[1] += 1
                return False
        if dropped:
            record.msg = f"{record.msg} ({dropped} more like this in the last {self.period_s:.0f} s)"
        return True


_INSTALLED: dict[str, RateLimit] = {}


def install(names=("websockets.server", "websockets.client", "server.app", "server.bus", "server.runner",
                   "server.hub", "nats.aio.client"), period_s: float = 60.0) -> None:
    """Put one shared ``RateLimit`` on each named logger (once)."""
    shared = _INSTALLED.setdefault("shared", RateLimit(period_s))
    for name in names:
        lg = logging.getLogger(name)
        if shared not in lg.filters:
            lg.addFilter(shared)
