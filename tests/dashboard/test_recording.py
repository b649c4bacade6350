"""Recorded mode: a server recording read back into a history, and the app's scrubber."""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import pytest
import streamlit as st
from streamlit.testing.v1 import AppTest

from dashboard.recording import load_recorded
from perception.errors import DataSourceError
from server.hub import Hub
from server.recorder import Recorder

APP = str(Path(__file__).resolve().parents[2] / "dashboard" / "app.py")


@pytest.fixture(scope="module")
def recording(tmp_path_factory, stream_factory):
    path = tmp_path_factory.mktemp("rec") / "game.csrec"
    holder = {}

    def make(info):
        holder["rec"] = Recorder(path, Hub(info).hello, {"source": "test"})
        return holder["rec"]

    s = stream_factory(players=4, seconds=3.0, speed=1.0, recorder=make)
    deadline = time.monotonic() + 20
    while s.local.runner._thread.is_alive() and time.monotonic() < deadline:
        time.sleep(0.1)
    published = dict(s.local.published)
    s.close()
    holder["rec"].close()
    return path, published


def test_recording_reads_back_every_published_frame(recording):
    path, published = recording
    game = load_recorded(path)
    frames = game.history.frames()
    assert [r.frame_id for r in frames] == sorted(published)
    assert game.court["length"] == 28.0 and len(game.roster) == 4 and game.rate_hz == 10.0
    assert np.all(np.diff([r.t_us for r in frames]) > 0)


def test_missing_path_raises():
    with pytest.raises(DataSourceError, match="no such file"):
        load_recorded("/nonexistent/game.csrec")


def test_app_recorded_mode_scrubber_recomputes(recording, monkeypatch):
    st.cache_resource.clear()
    path, _ = recording
    monkeypatch.setenv("COURTSIDE_RECORDING", str(path))
    at = AppTest.from_file(APP, default_timeout=30).run()
    assert not at.exception
    full = [d.value for d in at.dataframe if "pct_of_top" in d.value.columns][0]
    at.slider(key="scrub").set_value(1.0).run()
    assert not at.exception
    part = [d.value for d in at.dataframe if "pct_of_top" in d.value.columns][0]
    assert part["playing_time_s"].max() < full["playing_time_s"].max()
    assert part["distance_m"].sum() < full["distance_m"].sum()
    st.cache_resource.clear()


def test_app_every_view_renders_from_a_recording(recording, monkeypatch):
    st.cache_resource.clear()
    path, _ = recording
    monkeypatch.setenv("COURTSIDE_RECORDING", str(path))
    at = AppTest.from_file(APP, default_timeout=30).run()
    for view in ("Speed", "Court", "Heatmaps", "Compare", "Periods"):
        at.radio(key="view").set_value(view).run()
        assert not at.exception, view
    at.number_input(key="period_min").set_value(1.0).run()  # periods of 1 min: still one period in 3 s
    assert not at.exception
    periods = [d.value for d in at.dataframe if "period" in d.value.columns][0]
    assert set(periods["period"]) == {1} and len(periods) == 4
    at.text_input(key="zone_edges_kmh").set_value("3.6, 7.2").run()  # invalid: must start at 0
    assert not at.exception and any("Invalid setting" in e.value for e in at.error)
    st.cache_resource.clear()


@pytest.mark.slow
def test_sequence_directory_is_read_from_its_ground_truth(tmp_path):
    from perception.io.sequence import SequenceWriter
    from perception.sim import SimConfig, Simulator

    sim = Simulator(SimConfig(rig="basketball-4", players=4, seconds=2.0, seed=1, render_images=False, pose2d=False))
    truth = []
    with SequenceWriter(tmp_path / "seq", sim.rig) as w:
        for frame, gt in sim.frames():
            w.write(frame, gt)
            truth.append(gt)
    game = load_recorded(tmp_path / "seq")
    frames = game.history.frames()
    assert len(frames) == len(truth) and game.court["length"] == pytest.approx(sim.court.length)
    np.testing.assert_allclose(frames[-1].xy, truth[-1].boxes[:, :2])
    assert sorted(game.roster) == sorted(int(p) for p in truth[-1].player_ids)
