"""Log hygiene: a repeated warning is logged once per kind per period, then once with the count dropped."""

from __future__ import annotations

import logging

from server.lograte import RateLimit


def test_once_per_kind_per_period_with_a_count():
    now = [0.0]
    rl = RateLimit(60.0, clock=lambda: now[0])
    lg = logging.getLogger("courtside.test.lograte")
    lg.propagate = False
    lg.setLevel(logging.INFO)
    got: list[str] = []

    class Keep(logging.Handler):
        def emit(self, record):
            got.append(record.getMessage())

    lg.addHandler(Keep())
    lg.addFilter(rl)
    try:
        for i in range(2743):  # the flood: 10 ping-flooding clients that reset
            lg.warning("client %s sent too many messages", i)
            lg.error("connection reset by %s", i)
        lg.info("an info line always passes")
        assert got == ["client 0 sent too many messages", "connection reset by 0", "an info line always passes"]
        now[0] = 61.0
        lg.warning("client %s sent too many messages", "x")
        assert got[-1] == "client x sent too many messages (2742 more like this in the last 60 s)"
    finally:
        lg.removeFilter(rl)
        lg.handlers.clear()
