"""The stream reader against real in-process servers: totals from /stats.json, the game-ended state, the
totals kept across a server restart on the same port, the token passed on."""

from __future__ import annotations

import time

import pytest

from dashboard.stream_client import StreamReader, stats_url


def _until(cond, timeout: float = 20.0, what: str = "") -> None:
    deadline = time.monotonic() + timeout
    while not cond():
        if time.monotonic() > deadline:
            raise TimeoutError(what)
        time.sleep(0.1)


def _final(stream) -> dict[int, float]:
    """Each player's distance in the server's last Stats (the finite game has ended)."""
    from server import codec

    return {pid: s.distance_m for pid, s in codec.decode_stats(stream.local.hub.latest_stats).items()}


def test_totals_game_ended_and_a_server_restart_carried(stream_factory):
    first = stream_factory(seconds=3.0)
    port = first.local.server.port
    reader = StreamReader(first.url, end_after_s=1.5, poll_s=0.2).start()
    try:
        _until(lambda: reader.status().state == "ended", what="the finite game never ended")
        _until(lambda: reader.totals.doc is not None
               and reader.totals.doc["frame_id"] == first.local.hub.latest_stats.frame_id)
        before = _final(first)
        got = {p["player_id"]: p["distance_m"] for p in reader.totals.players()}
        assert got == pytest.approx(before, rel=1e-6) and min(before.values()) > 0
        hub = first.local.hub
        assert reader.status().clock_s == pytest.approx((hub.latest_stats_us - hub.first_capture_us) / 1e6)
        first.close()
        second = stream_factory(seconds=3.0, port=port)  # the server restarts on the same address
        try:
            _until(lambda: reader.status().state == "live", what="not live again after the restart")
            _until(lambda: reader.status().state == "ended", what="the second run never ended")
            _until(lambda: reader.totals.doc["frame_id"] == second.local.hub.latest_stats.frame_id)
            after = _final(second)
            got = {p["player_id"]: p["distance_m"] for p in reader.totals.players()}
            assert reader.totals.restarts == 1
            assert got == pytest.approx({k: before[k] + after.get(k, 0.0) for k in before}, rel=1e-5)
            assert reader.status().clock_s > 4.0  # the game clock runs from the first run's first frame
        finally:
            second.close()
    finally:
        reader.stop()


def test_stats_url_carries_the_token():
    assert stats_url("ws://127.0.0.1:8765/") == "http://127.0.0.1:8765/stats.json"
    assert stats_url("wss://h:1/ws", "a b&c") == "https://h:1/stats.json?token=a%20b%26c"
