"""Courtside coach dashboard (Streamlit).

    streamlit run dashboard/app.py -- --stream ws://127.0.0.1:8765/      # live (also env COURTSIDE_STREAM_URL)
    streamlit run dashboard/app.py -- --recording game.csrec             # recorded (a recording or sequence dir)

Live mode: one background `StreamReader` per server process (``st.cache_resource``); the views refresh
in an ``st.fragment(run_every=...)``. Every number is recomputed by `perception.analytics.StatsEngine` from
the reader's position history with the sidebar settings (`dashboard.analysis`).
"""

from __future__ import annotations

import argparse
import os
import sys

import pandas as pd
import streamlit as st

from dashboard.analysis import (
    TABLE_COLUMNS,
    Analysis,
    Settings,
    comparison_table,
    player_table,
    speed_series,
    team_heatmap,
)
from dashboard.recording import Recorded, load_recorded
from dashboard.stream_client import StreamReader, court_of, roster_of
from dashboard.views import court_figure, heatmap_figure, player_label, speed_figure
from perception.errors import CourtsideError


def _cli() -> argparse.Namespace:
    p = argparse.ArgumentParser(prog="dashboard/app.py", add_help=False)
    p.add_argument("--stream", default=os.environ.get("COURTSIDE_STREAM_URL", "ws://127.0.0.1:8765/"))
    p.add_argument("--recording", default=os.environ.get("COURTSIDE_RECORDING", ""))
    p.add_argument("--refresh", type=float, default=float(os.environ.get("COURTSIDE_DASHBOARD_REFRESH_S", "1.0")))
    args, _ = p.parse_known_args(sys.argv[1:])
    return args


@st.cache_resource(show_spinner=False)
def shared_reader(url: str) -> StreamReader:
    """The one stream reader of this server process for ``url`` (shared by every session); a reader already
    registered for ``url`` in this process (`StreamReader.registry`, e.g. a benchmark's) is reused."""
    reader = StreamReader.registry.get(url)
    return reader if reader is not None else StreamReader(url).start()


@st.cache_resource(show_spinner="Loading the recording ...")
def shared_recording(path: str) -> Recorded:
    return load_recorded(path)


def _settings() -> Settings:
    sb = st.sidebar
    sb.header("Settings")
    sprint = sb.number_input("Sprint threshold (m/s)", 0.5, 12.0, 6.0, 0.25, key="sprint_mps")
    dwell = sb.number_input("Sprint dwell (s)", 0.0, 5.0, 1.0, 0.1, key="dwell_s")
    jog_lo, jog_hi = sb.slider("Jog band (m/s)", 0.0, 8.0, (0.0, 1.0), 0.1, key="jog_band")
    edges = sb.text_input("Zone edges (m/s)", "0, 1, 2, 4, 5.5, 7", key="zone_edges")
    bin_m = sb.number_input("Heatmap bin (m)", 0.25, 5.0, 1.0, 0.25, key="heatmap_bin_m")
    period_min = sb.number_input("Period length (min, 0 = one period)", 0.0, 60.0, 0.0, 1.0, key="period_min")
    try:
        s = Settings(sprint_mps=sprint, dwell_s=dwell, jog_lo_mps=jog_lo, jog_hi_mps=max(jog_hi, jog_lo + 0.1),
                     zone_edges_mps=Settings.parse_edges(edges), heatmap_bin_m=bin_m, period_s=60.0 * period_min)
        s.config()
        return s
    except CourtsideError as exc:
        sb.error(f"Invalid setting ({exc}); using the defaults.")
        return Settings()


@st.cache_resource(max_entries=8, show_spinner=False)
def shared_analysis(url: str, settings_key: str, rate_hz: float) -> Analysis:
    """Live mode: one engine per stream and settings, shared by the sessions that use those settings (a new
    session on a long game does not replay it). ``settings_key`` is ``repr(settings)``."""
    return Analysis(rate_hz)


def _analysis(source: str, rate_hz: float) -> Analysis:
    """Recorded mode: one engine per session (each scrubs on its own)."""
    key = f"analysis::{source}"
    if key not in st.session_state:
        st.session_state[key] = Analysis(rate_hz)
    return st.session_state[key]


def _csv(df: pd.DataFrame) -> bytes:
    return df.to_csv(index=False).encode()


VIEWS = ("Players", "Speed", "Court", "Heatmaps", "Compare", "Periods")


def _views(history, roster: dict, court: dict, settings: Settings, analysis: Analysis, upto: int | None) -> None:
    """Recompute with the analytics engine and draw the chosen view (only that one is built per refresh)."""
    if analysis.needs_rebuild(history, settings, upto) and len(history) > 600:
        with st.spinner(f"Recomputing {len(history)} frames with the new settings ..."):
            stats = analysis.update(history, settings, upto)
    else:
        stats = analysis.update(history, settings, upto)
    if not stats:
        st.info("No data yet: no player on court so far.")
        return
    table = player_table(stats, roster)
    ids = [int(p) for p in table["player"]]
    def name(pid: int) -> str:
        return player_label(pid, roster)

    view = st.radio("View", VIEWS, horizontal=True, key="view", label_visibility="collapsed")
    if view == "Players":
        labels = {key: header for key, header in TABLE_COLUMNS}
        st.dataframe(table, hide_index=True, width="stretch", key="player_table",
                     column_config={k: st.column_config.NumberColumn(v, format="%d" if k == "sprint_count" else "%.1f")
                                    for k, v in labels.items()})
        st.download_button("Table as CSV", _csv(table), "courtside_players.csv", "text/csv", key="csv_table")
    elif view == "Speed":
        chosen = st.multiselect("Players", ids, default=ids[:3], key="speed_players", format_func=name)
        series = speed_series(history, settings, chosen, window_s=120.0, upto=upto, rate_hz=analysis.rate_hz)
        st.plotly_chart(speed_figure(series, settings.zone_edges_mps, roster, "Speed, last 2 minutes"),
                        width="stretch", key="speed_chart")
        if chosen:
            def series_csv() -> bytes:  # built only when the button is pressed (the whole game)
                return _csv(speed_series(history, settings, chosen, window_s=None, upto=upto,
                                         rate_hz=analysis.rate_hz))

            st.download_button("Time series as CSV (whole game)", series_csv, "courtside_speed.csv", "text/csv",
                               key="csv_series")
    elif view == "Court":
        st.plotly_chart(court_figure(court, history.trails(5.0, upto), roster, "Positions, 5 s trails"),
                        width="stretch", key="court_chart")
    elif view == "Heatmaps":
        left, right = st.columns(2)
        who = left.selectbox("Player", ids, key="heat_player", format_func=name)
        left.plotly_chart(heatmap_figure(court, stats[who].heatmap, settings.heatmap_bin_m, f"Player {name(who)}"),
                          width="stretch", key="heat_player_chart")
        teams = sorted({int(roster.get(p, {}).get("team", -1)) for p in ids})
        team = right.selectbox("Team", teams, key="heat_team")
        members = [p for p in ids if int(roster.get(p, {}).get("team", -1)) == team]
        right.plotly_chart(heatmap_figure(court, team_heatmap(stats, members), settings.heatmap_bin_m,
                                          f"Team {team}"), width="stretch", key="heat_team_chart")
    elif view == "Compare":
        pick = st.multiselect("Compare players", ids, default=ids[:2], key="compare_players", format_func=name)
        st.dataframe(comparison_table(stats, pick, {p: name(p) for p in pick}), width="stretch",
                     key="compare_table")
    else:
        if settings.period_s <= 0:
            st.caption("One period: set a period length in the sidebar to split the game.")
        periods = analysis.periods({p: int(roster.get(p, {}).get("team", -1)) for p in ids})
        st.dataframe(periods, hide_index=True, width="stretch", key="periods_table")


def _live(url: str, settings: Settings, refresh: float) -> None:
    reader = shared_reader(url)

    @st.fragment(run_every=refresh)
    def live_fragment() -> None:
        status = reader.status()
        if status.state == "waiting":
            st.info(f"Waiting for a stream at {url} ... (start one with `courtside serve`)")
            if status.last_error:
                st.caption(status.last_error)
            return
        if status.state == "lost":
            st.warning(f"Stream lost - reconnecting to {url} ... ({status.last_error or 'no frames'})")
        else:
            st.success(f"Live: game {status.game_id} · {status.frames} frames")
        if not len(reader.history):
            st.info("No data yet: connected, waiting for the first frame.")
            return
        _views(reader.history, roster_of(reader.hello), court_of(reader.hello), settings,
               shared_analysis(url, repr(settings), reader.rate_hz), None)

    live_fragment()


def _recorded(path: str, settings: Settings) -> None:
    try:
        game = shared_recording(path)
    except (CourtsideError, OSError) as exc:
        st.error(f"Cannot open {path}: {exc}")
        return
    hist = game.history
    n = len(hist)
    frames = hist.frames()
    duration = (frames[-1].t_us - frames[0].t_us) / 1e6
    t = st.slider("Time (s)", 0.0, max(duration, 0.1), duration, 0.1, key="scrub")
    t_cut = frames[0].t_us + int(t * 1e6)
    upto = next((i for i, r in enumerate(frames) if r.t_us > t_cut), n)
    st.caption(f"{game.source}: {n} frames, {duration:.1f} s" + (f", {game.skipped} skipped" if game.skipped else ""))
    _views(hist, game.roster, game.court, settings, _analysis(path, game.rate_hz), max(upto, 1))


def main() -> None:
    args = _cli()
    st.set_page_config(page_title="Courtside dashboard", layout="wide")
    st.title("Courtside · coach dashboard")
    mode = st.sidebar.radio("Mode", ["Live", "Recorded"], index=1 if args.recording else 0, key="mode")
    if mode == "Live":
        url = st.sidebar.text_input("Stream URL", args.stream, key="stream_url")
    else:
        path = st.sidebar.text_input("Recording file or sequence directory", args.recording, key="recording_path")
    refresh = st.sidebar.number_input("Refresh (s)", 0.2, 10.0, args.refresh, 0.1, key="refresh_s")
    settings = _settings()
    if mode == "Live":
        _live(url, settings, refresh)
    elif path:
        _recorded(path, settings)
    else:
        st.info("Enter a recording file or a sequence directory in the sidebar.")


main()
