"""The game clock on a real in-process server: /clock control (POST, control token), Stats carry the clock at
once, /stats.json has the game clock and the per-period splits."""

from __future__ import annotations

import json
import time
import urllib.error
import urllib.request

import pytest

from perception.analytics.clock import GameClock, preset_for
from server import codec


def _call(url: str, method: str = "GET", token: str | None = None) -> tuple[int, dict]:
    req = urllib.request.Request(url, method=method, headers={"Authorization": f"Bearer {token}"} if token else {})
    try:
        with urllib.request.urlopen(req, timeout=5) as r:
            return r.status, json.loads(r.read())
    except urllib.error.HTTPError as e:
        body = e.read()
        return e.code, json.loads(body) if body.startswith(b"{") else {"text": body.decode()}


def _wait(pred, timeout: float = 5.0):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        got = pred()
        if got:
            return got
        time.sleep(0.02)
    raise AssertionError("timed out")


def _hub_clock(hub):
    msg = hub.latest_stats
    return codec.decode_clock(msg, hub.latest_stats_us) if msg is not None else None


@pytest.fixture
def clocked(stream_factory):
    clock = GameClock(preset_for("basketball", periods=4, period_minutes=1.0), "manual")
    s = stream_factory(players=4, seconds=30.0, clock=clock, server_options={"control_token": "ctl"})
    yield s, clock
    s.close()


def test_clock_control_and_the_stream(clocked):
    s, clock = clocked
    hub, url = s.local.hub, s.http + "/clock"
    status, doc = _call(url)
    assert status == 200 and doc["clock"]["phase"] == "pre" and doc["mode"] == "manual"
    assert _call(url + "?cmd=start", "POST")[0] == 401
    assert _call(url + "?cmd=start", "POST", "wrong")[0] == 401
    assert _call(url + "?cmd=start", "PUT", "ctl")[0] == 405
    status, doc = _call(url + "?cmd=start", "POST", "ctl")
    assert status == 200 and doc["clock"]["running"] and doc["clock"]["period"] == 1
    running = _wait(lambda: (c := _hub_clock(hub)) is not None and c.running and c.elapsed_s > 0.5 and c)
    assert running.in_play and running.counts_down and running.period_length_s == 60.0
    t_stop = time.monotonic()
    assert _call(url + "?cmd=stop", "POST", "ctl")[0] == 200
    stopped = _wait(lambda: (c := _hub_clock(hub)) is not None and not c.running and c)
    assert time.monotonic() - t_stop < 1.0  # a Stats message went out at once, not at the next 1-s tick
    status, doc = _call(url + "?cmd=period&n=9x", "POST", "ctl")
    assert status == 400 and "n: " in doc["error"]
    assert _call(url + "?cmd=period&n=2", "POST", "ctl")[0] == 200
    assert _call(url + "?cmd=set&seconds=30", "POST", "ctl")[1]["clock"]["shown"] == "00:30"
    assert _call(url + "?cmd=start", "POST", "ctl")[0] == 200
    _wait(lambda: (c := _hub_clock(hub)) is not None and c.period == 2 and c.running and c.elapsed_s > 30.5)
    status, stats = _call(s.http + "/stats.json")
    game = stats["game_clock"]
    assert status == 200 and game["period"] == 2 and game["running"] and game["label"] == "Q2"
    periods = {p["period"]: p for p in stats["periods"]}
    assert set(periods) == {1, 2} and stopped.elapsed_s > 0.5
    for p in stats["players"]:  # each split is part of the whole: never more time or distance
        parts = [r for per in periods.values() for r in per["players"] if r["player_id"] == p["player_id"]]
        assert sum(r["playing_time_s"] for r in parts) <= p["playing_time_s"] + 1e-3
        assert sum(r["distance_m"] for r in parts) <= p["distance_m"] + 1e-3
    assert _call(url + "?cmd=end", "POST", "ctl")[1]["clock"]["ended"]
    assert _wait(lambda: (c := _hub_clock(hub)) is not None and c.ended)


def test_clock_control_is_off_without_a_control_token(stream_factory):
    s = stream_factory(players=2, seconds=10.0, clock=GameClock(preset_for("football"), "auto"))
    try:
        status, doc = _call(s.http + "/clock?cmd=stop", "POST")
        assert status == 403 and "--control-token" in doc["error"]
        status, doc = _call(s.http + "/clock")
        assert status == 200 and doc["clock"]["sport"] == "football" and not doc["clock"]["counts_down"]
    finally:
        s.close()


@pytest.fixture(scope="module")
def clocked_recording(tmp_path_factory, stream_factory):
    """A 4-s game with 1-s quarters (auto clock: it ends after 3) recorded by the server."""
    from server.hub import Hub
    from server.recorder import Recorder

    path = tmp_path_factory.mktemp("clockrec") / "game.csrec"
    holder = {}

    def make(info):
        holder["rec"] = Recorder(path, Hub(info).hello, {"source": "test"})
        return holder["rec"]

    clock = GameClock(preset_for("basketball", periods=3, period_minutes=1 / 60), "auto")
    s = stream_factory(players=4, seconds=4.0, recorder=make, clock=clock)
    _wait(lambda: not s.local.runner._thread.is_alive(), 20)
    s.close()
    holder["rec"].close()
    return path


def test_a_recording_keeps_the_clock_for_stats_dashboard_and_replay(clocked_recording, capsys):
    import argparse

    from dashboard.recording import load_recorded
    from perception.analytics.sources import load_recording
    from perception.tools.analytics import cli as stats_cli
    from server.replay import RecordingSource

    game = load_recorded(clocked_recording)
    assert game.history.periods() == [1, 2, 3]
    assert game.history.frames()[-1].period == 0  # after the end: out of play
    samples = load_recording(clocked_recording)
    assert set(samples.frame["period"]) == {0, 1, 2, 3}
    src = RecordingSource(clocked_recording)
    try:
        clocks = [st.clock for st in src.states()]
    finally:
        src.close()
    assert all(c is not None for c in clocks[1:]) and clocks[-1].ended
    assert {c.period for c in clocks if c is not None and c.in_play} == {1, 2, 3}
    parser = argparse.ArgumentParser()
    stats_cli.add_arguments(parser)
    assert stats_cli.run(parser.parse_args([str(clocked_recording), "--json", "--by-period"])) == 0
    rows = json.loads(capsys.readouterr().out)
    assert {r["period"] for r in rows} >= {1, 2, 3}
    for period in (1, 2, 3):  # about 1 s of play per quarter and player
        times = [r["playing_time_s"] for r in rows if r["period"] == period]
        assert times and max(times) <= 1.0 + 1e-6
