"""The Streamlit app under `streamlit.testing.v1.AppTest` against a real in-process stream server."""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import pytest
import streamlit as st
from streamlit.testing.v1 import AppTest

from dashboard.analysis import Settings
from dashboard.history import ON_COURT_STATUSES, PositionHistory
from dashboard.stream_client import StreamReader
from perception.analytics.engine import StatsEngine
from server import codec

APP = str(Path(__file__).resolve().parents[2] / "dashboard" / "app.py")
FIELDS = {"speed": "speed_mps", "top_speed": "top_speed_mps", "distance_m": "distance_m",
          "sprint_distance_m": "sprint_distance_m", "sprint_count": "sprint_count", "accelerations": "accelerations",
          "decelerations": "decelerations", "jog_time_s": "jog_time_s", "playing_time_s": "playing_time_s",
          "metres_per_minute": "metres_per_minute"}
KMH = {"speed", "top_speed"}  # shown in km/h (the default unit)


@pytest.fixture(autouse=True)
def _fresh_caches():
    st.cache_resource.clear()
    st.cache_data.clear()
    yield
    for reader in list(StreamReader.registry.values()):
        reader.stop()
    StreamReader.registry.clear()
    st.cache_resource.clear()


def _wait_until_source_ends(reader: StreamReader, stream, timeout: float = 20.0) -> None:
    """Until the finite source has published everything and the reader has stopped receiving."""
    deadline = time.monotonic() + timeout
    last, still = None, 0
    while time.monotonic() < deadline:
        n = (reader.status().frames, stream.local.hub.frames_published)
        still = still + 1 if (n == last and n[0] > 0) else 0
        if still >= 4:  # neither the server nor the reader moved for 0.8 s: the finite game is over
            return
        last = n
        time.sleep(0.2)
    raise TimeoutError(f"the stream did not end ({reader.status()})")


def _expected(stream, reader: StreamReader, settings: Settings) -> dict:
    """StatsEngine over the server's own published frames (decoded from what the server sent) for the
    frames the reader received (a slow viewer may skip frames: latest-frame-wins)."""
    hist = PositionHistory(reader.history.court_size)
    got = {r.frame_id for r in reader.history.frames()}
    later = [fid for fid in stream.local.published if fid >= min(got)]
    assert len(got) >= 0.9 * len(later), (len(got), len(later))
    for fid in sorted(stream.local.published):
        if fid not in got:
            continue
        item = stream.local.published[fid]
        a = codec.decode_frame(item.frame)
        keep = np.isin(a.status, ON_COURT_STATUSES)
        hist.append(item.t_capture_us, fid, a.ids[keep], a.position[keep, :2])
    eng = StatsEngine(settings.config(), field_size=hist.court_size, rate_hz=reader.rate_hz)
    for tf in hist.track_frames():
        eng.step(tf)
    return eng.stats()


def _table(at: AppTest):
    tables = [d for d in at.dataframe if "pct_of_top" in d.value.columns]
    assert tables, "no player table on the page"
    return tables[0].value


def _check_equal(df, expected: dict) -> None:
    assert sorted(df["player"].tolist()) == sorted(expected)
    for _, row in df.iterrows():
        st_ = expected[int(row["player"])]
        for col, f in FIELDS.items():
            want = getattr(st_, f) if not isinstance(st_, dict) else st_[f]
            assert row[col] == pytest.approx(want * (3.6 if col in KMH else 1.0), abs=1e-9), (int(row["player"]), col)


def test_waiting_state_without_a_server(monkeypatch):
    monkeypatch.setenv("COURTSIDE_STREAM_URL", "ws://127.0.0.1:9/")  # discard port: nothing listens
    at = AppTest.from_file(APP, default_timeout=30).run()
    assert not at.exception
    assert any("Waiting for a stream" in i.value for i in at.info)


def test_table_equals_engine_and_sprint_threshold_recomputes(stream, monkeypatch):
    monkeypatch.setenv("COURTSIDE_STREAM_URL", stream.url)
    at = AppTest.from_file(APP, default_timeout=30).run()
    assert not at.exception
    reader = StreamReader.registry[stream.url]
    _wait_until_source_ends(reader, stream)
    at.sidebar.radio(key="numbers").set_value("Recomputed here with these settings")
    at.run()  # run_every never fires under AppTest: rerun by hand
    assert not at.exception
    roster = {p.player_id for p in reader.hello.roster}
    df = _table(at)
    assert set(df["player"]) <= roster and len(df) > 0
    _check_equal(df, _expected(stream, reader, Settings()))
    assert df["distance_m"].min() > 0

    at.number_input(key="sprint_kmh").set_value(3.6)
    at.number_input(key="dwell_s").set_value(0.3)
    at.run()
    assert not at.exception
    low = _table(at)
    assert low["sprint_count"].sum() >= df["sprint_count"].sum()
    expected = _expected(stream, reader, Settings(sprint_mps=1.0, dwell_s=0.3))
    _check_equal(low, expected)
    assert low["sprint_distance_m"].sum() > df["sprint_distance_m"].sum()  # a lower threshold: more sprinting


def test_stream_lost_shows_reconnecting(stream, monkeypatch):
    monkeypatch.setenv("COURTSIDE_STREAM_URL", stream.url)
    at = AppTest.from_file(APP, default_timeout=30).run()
    reader = StreamReader.registry[stream.url]
    deadline = time.monotonic() + 10
    while reader.status().frames < 3 and time.monotonic() < deadline:
        time.sleep(0.1)
    stream.close()
    deadline = time.monotonic() + 10
    while reader.status().state != "lost" and time.monotonic() < deadline:
        time.sleep(0.1)
    at.run()
    assert not at.exception
    assert any("Stream lost" in w.value for w in at.warning)


def test_server_totals_equal_stats_json_and_show_clock_and_teams(stream, monkeypatch):
    """Default numbers: the server's running totals (/stats.json), whole game, in the chosen unit."""
    monkeypatch.setenv("COURTSIDE_STREAM_URL", stream.url)
    at = AppTest.from_file(APP, default_timeout=30).run()
    reader = StreamReader.registry[stream.url]
    _wait_until_source_ends(reader, stream)
    time.sleep(1.5)  # one more /stats.json poll after the last Stats
    at.run()
    assert not at.exception
    doc = reader.totals.doc
    assert doc is not None and doc["frame_id"] == stream.local.hub.latest_stats.frame_id
    df = _table(at)
    _check_equal(df, {p["player_id"]: p for p in doc["players"]})
    assert df["hsr_m"].min() >= 0 and (df["pct_of_top"] <= 100.0 + 1e-9).all()
    text = " ".join(m.value for m in at.markdown)
    assert "Stream time **00:0" in text and "(no game clock)" in text and "server totals at frame" in text
    teams = at.table[0].value
    assert teams["players"].sum() == len(df)
    at.sidebar.radio(key="units").set_value("mps")
    at.run()
    assert _table(at)["top_speed"].max() == pytest.approx(max(p["top_speed_mps"] for p in doc["players"]))
    at.radio(key="view").set_value("Heatmaps")
    at.run()
    assert not at.exception and reader.server_heatmaps()
    assert any("server's heatmaps" in c.value for c in at.caption)


def test_game_ended_keeps_the_final_numbers(stream, monkeypatch):
    monkeypatch.setenv("COURTSIDE_STREAM_URL", stream.url)
    reader = StreamReader(stream.url, end_after_s=1.0, poll_s=0.2).start()  # the app reuses this reader
    deadline = time.monotonic() + 20
    while reader.status().state != "ended" and time.monotonic() < deadline:
        time.sleep(0.1)
    time.sleep(0.5)
    at = AppTest.from_file(APP, default_timeout=30).run()
    assert not at.exception
    assert any("Game ended" in i.value for i in at.info)
    assert len(_table(at)) == len(reader.totals.players()) > 0


def test_every_view_renders_in_the_chosen_unit(stream, monkeypatch):
    monkeypatch.setenv("COURTSIDE_STREAM_URL", stream.url)
    at = AppTest.from_file(APP, default_timeout=30).run()
    reader = StreamReader.registry[stream.url]
    _wait_until_source_ends(reader, stream)
    at.run()
    at.sidebar.number_input(key="period_min").set_value(0.02)  # periods of 1.2 s
    for view in ("Speed", "Court", "Heatmaps", "Compare", "Periods"):
        at.radio(key="view").set_value(view)
        at.run()
        assert not at.exception, view
    periods = [d.value for d in at.dataframe if "period" in d.value.columns][0]
    assert "top_speed km/h" in periods.columns and periods["period"].nunique() >= 2
    at.radio(key="view").set_value("Speed")
    at.run()
    assert "speed (km" in at.get("plotly_chart")[0].proto.spec  # the axis in the chosen unit


def test_game_clock_periods_and_the_period_filter(stream_factory, monkeypatch):
    """A clocked stream (auto, 1.5-s quarters of a 5-s game): the clock line, a "game ended" state, and the
    period filter showing the server's split of that quarter in every view."""
    from perception.analytics.clock import GameClock, preset_for

    clock = GameClock(preset_for("basketball", periods=3, period_minutes=1.5 / 60), "auto")
    stream = stream_factory(players=4, seconds=5.0, clock=clock)
    try:
        monkeypatch.setenv("COURTSIDE_STREAM_URL", stream.url)
        at = AppTest.from_file(APP, default_timeout=30).run()
        reader = StreamReader.registry[stream.url]
        _wait_until_source_ends(reader, stream)
        time.sleep(1.5)
        at.run()
        assert not at.exception
        text = " ".join(m.value for m in at.markdown)
        assert "Game clock **Q3 00:00 · game ended**" in text
        assert any("Game ended" in i.value and "final numbers" in i.value for i in at.info)
        doc = reader.totals.doc
        assert [p["label"] for p in doc["periods"]] == ["Q1", "Q2", "Q3"]
        box = at.selectbox(key="period")
        assert box.options == ["Whole game", "Q1", "Q2", "Q3"]
        box.set_value(2)
        at.run()
        assert not at.exception
        q2 = {p["player_id"]: p for p in doc["periods"][1]["players"]}
        df = _table(at)
        assert sorted(df["player"]) == sorted(q2)
        for _, row in df.iterrows():
            assert row["distance_m"] == pytest.approx(q2[int(row["player"])]["distance_m"], abs=1e-6)
            assert row["playing_time_s"] <= 1.5 + 0.11  # one quarter (plus the frame that began it)
        for view in ("Speed", "Court", "Heatmaps", "Compare", "Periods"):
            at.radio(key="view").set_value(view)
            at.run()
            assert not at.exception, view
        periods = [d for d in at.dataframe if "period" in d.value.columns][0].value
        assert set(periods["period"]) == {2}
    finally:
        stream.close()
