"""Random and mutated client messages: the server stays up and a well-behaved viewer stays served."""

from __future__ import annotations

import asyncio
import random

import pytest

from perception.errors import ProtocolError
from server import codec
from server.fuzz import fuzz_server, mutate, seeds
from server.hub import Subscription


def _run_fuzz(n: int, connections: int) -> None:
    r = asyncio.run(fuzz_server(n, connections=connections))
    assert r["sent"] == n
    assert r["server_received"] >= 0.5 * n, r  # most messages reached the server's parser
    assert r["server_bad"] >= r["reconnects"] * 0.5 and r["reconnects"] > 0
    assert r["viewer_frames"] > 10 and r["viewer_max_gap_s"] < 2.0, r  # the good viewer was served all along
    assert r["viewer_rtt_s"] < 1.0 and r["source_alive"]


def test_fuzz_small():
    _run_fuzz(500, connections=4)


@pytest.mark.slow
def test_fuzz_100k():
    _run_fuzz(100_000, connections=8)


def test_parser_never_raises_anything_but_protocol_errors():
    rng = random.Random(3)
    pool = seeds()
    outcomes = {"ok": 0, "protocol": 0, "value": 0}
    for _ in range(20_000):
        msg = mutate(rng, pool)
        try:
            env = codec.unpack(msg, max_size=4096)
        except ProtocolError:
            outcomes["protocol"] += 1
            continue
        outcomes["ok"] += 1
        if env.WhichOneof("payload") == "subscribe":
            try:
                Subscription.from_message(env.subscribe)
            except ValueError:
                outcomes["value"] += 1
    assert outcomes["ok"] > 1000 and outcomes["protocol"] > 1000
