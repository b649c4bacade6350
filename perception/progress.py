"""Progress for every long command, on stderr only.

stdout stays for results (``--json`` output is never mixed with progress). On a terminal it is one tqdm
bar. When stderr is not a terminal (a log file, a pipe, a test) it is plain lines instead, at most one
every ``COURTSIDE_PROGRESS_INTERVAL`` seconds (30 unless set) and one at the end:

    train pose: 120/400 step (30 %), elapsed 00:30, eta 01:10, 4.0 step/s, epoch 0.30 loss 0.42

Nothing is shown when the caller passes ``quiet=True`` or ``COURTSIDE_PROGRESS=0`` is set.

    for frame in progress(frames, desc="simulate", unit="frame"):
        ...
    with progress(total=n, desc="train pose", unit="step") as bar:
        bar.update(1)
        bar.set_postfix_str("loss 0.42")
"""

from __future__ import annotations

import os
import sys
import time
from collections.abc import Iterable, Iterator

from tqdm import tqdm

__all__ = ["LineProgress", "progress", "progress_enabled", "progress_interval"]

DEFAULT_INTERVAL_S = 30.0


def progress_enabled(quiet: bool = False) -> bool:
    """Whether a bar would be drawn: stderr is a terminal, and neither ``quiet`` nor COURTSIDE_PROGRESS=0."""
    if quiet or os.environ.get("COURTSIDE_PROGRESS", "1") == "0":
        return False
    return bool(getattr(sys.stderr, "isatty", lambda: False)())


def progress_interval() -> float:
    """Seconds between plain progress lines: COURTSIDE_PROGRESS_INTERVAL, or 30 (a bad value says so and
    falls back to 30)."""
    raw = os.environ.get("COURTSIDE_PROGRESS_INTERVAL")
    if raw is None:
        return DEFAULT_INTERVAL_S
    try:
        value = float(raw)
    except ValueError:
        value = -1.0
    if not 0.0 <= value < 1e9:
        print(f"COURTSIDE_PROGRESS_INTERVAL: {raw!r} is not a number of seconds >= 0; using "
              f"{DEFAULT_INTERVAL_S:g}", file=sys.stderr)
        return DEFAULT_INTERVAL_S
    return value


class LineProgress:
    """tqdm's interface (iterate, ``update``, ``set_postfix_str``, ``write``, ``close``, ``with``) as plain
    stderr lines for logs: at most one every ``interval`` seconds, and a last one when closed."""

    def __init__(self, iterable: Iterable | None = None, total: int | None = None, desc: str = "",
                 unit: str = "it", initial: int = 0, interval: float = DEFAULT_INTERVAL_S) -> None:
        if total is None and iterable is not None and hasattr(iterable, "__len__"):
            total = len(iterable)
        self.iterable, self.total, self.desc, self.unit = iterable, total, desc, unit
        self.n = self._n0 = initial
        self.interval = interval
        self.postfix = ""
        self.start_t = self._last_t = time.monotonic()
        self._last_n = initial
        self._closed = False

    def __iter__(self) -> Iterator:
        try:
            for item in self.iterable or ():
                yield item
                self.update(1)
        finally:
            self.close()

    def __enter__(self) -> LineProgress:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def update(self, n: int = 1) -> None:
        self.n += n
        now = time.monotonic()
        if now - self._last_t >= self.interval:
            self._emit(now)

    def set_postfix_str(self, s: str = "", refresh: bool = True) -> None:
        """Shown on the next line (never a line of its own, so a frequent caller cannot flood the log)."""
        self.postfix = str(s)

    def set_description(self, desc: str | None = None, refresh: bool = True) -> None:
        self.desc = desc or ""

    @staticmethod
    def write(s: str, file=None, end: str = "\n", nolock: bool = False) -> None:
        print(s, file=file or sys.stderr, end=end, flush=True)

    def close(self) -> None:
        if not self._closed:
            self._closed = True
            if self.n > self._n0 and self.n != self._last_n:
                self._emit(time.monotonic(), done=True)

    def line(self, now: float, done: bool = False) -> str:
        """``desc: k/n unit (p %), elapsed, eta, rate, postfix``."""
        elapsed = now - self.start_t
        rate = (self.n - self._n0) / elapsed if elapsed > 0 else 0.0
        count = f"{self.n} {self.unit}" if self.total is None else f"{self.n}/{self.total} {self.unit}"
        if self.total:
            count += f" ({100.0 * self.n / self.total:.0f} %)"
        parts = [count, f"elapsed {tqdm.format_interval(elapsed)}"]
        if self.total and rate > 0 and not done:
            parts.append(f"eta {tqdm.format_interval(max(self.total - self.n, 0) / rate)}")
        parts.append(f"{rate:.3g} {self.unit}/s")
        if self.postfix:
            parts.append(self.postfix)
        return (f"{self.desc}: " if self.desc else "") + ", ".join(parts) + (" (done)" if done else "")

    def _emit(self, now: float, done: bool = False) -> None:
        self._last_t, self._last_n = now, self.n
        print(self.line(now, done), file=sys.stderr, flush=True)


def progress(iterable: Iterable | None = None, *, total: int | None = None, desc: str = "", unit: str = "it",
             initial: int = 0, quiet: bool = False) -> tqdm | LineProgress:
    """A tqdm bar when stderr is a terminal, plain `LineProgress` lines otherwise, and a no-op bar when
    ``quiet`` or COURTSIDE_PROGRESS=0; iterate it or ``update`` it. Print messages while it runs with
    ``bar.write(text, file=sys.stderr)``."""
    off = quiet or os.environ.get("COURTSIDE_PROGRESS", "1") == "0"
    if not off and not progress_enabled():
        return LineProgress(iterable, total=total, desc=desc, unit=unit, initial=initial,
                            interval=progress_interval())
    return tqdm(iterable, total=total, desc=desc, unit=unit, initial=initial, file=sys.stderr,
                disable=off, dynamic_ncols=True, leave=True, mininterval=0.25)
