"""The newest item of a publisher, followed by any number of reader threads (the virtual cameras' frames):
a reader that falls behind skips to the newest item, and ``close`` wakes every reader."""

from __future__ import annotations

import threading
from collections.abc import Iterator

__all__ = ["LatestSlot"]


class LatestSlot:
    """One item slot (state: the item and its sequence number)."""

    def __init__(self):
        self._cond = threading.Condition()
        self._item: tuple[int, object] | None = None  # (sequence, item)
        self._seq = 0
        self.closed = False

    def put(self, item) -> None:
        """Publish ``item`` (replacing any unread one)."""
        with self._cond:
            self._seq += 1
            self._item = (self._seq, item)
            self._cond.notify_all()

    def follow(self) -> Iterator:
        """Yield each item published after the call, newest first when behind, until the slot closes."""
        last = self._seq
        while not self.closed:
            with self._cond:
                self._cond.wait_for(lambda last=last: self._seq != last or self.closed, timeout=1.0)
                if self.closed or self._item is None or self._item[0] == last:
                    continue
                last, item = self._item
            yield item

    def close(self) -> None:
        self.closed = True
        with self._cond:
            self._cond.notify_all()
