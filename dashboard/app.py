"""Courtside coach dashboard (Streamlit).

    streamlit run dashboard/app.py -- --stream ws://127.0.0.1:8765/      # live (also env COURTSIDE_STREAM_URL)
    streamlit run dashboard/app.py -- --recording game.csrec             # recorded (a recording or sequence dir)

Live mode: one background `StreamReader` per server process (``st.cache_resource``); the views refresh
in an ``st.fragment(run_every=...)``. The tables show the server's running totals (``/stats.json``: the
whole game, whenever the dashboard was opened) or, on request, numbers recomputed by
`perception.analytics.StatsEngine` from the frames this dashboard received with the sidebar settings
(`dashboard.analysis`); charts, court and heatmaps are drawn from those frames.
"""

from __future__ import annotations

import argparse
import os
import sys
from dataclasses import dataclass

import numpy as np
import pandas as pd
import streamlit as st

from dashboard.analysis import Analysis, Settings, speed_series
from dashboard.history import PositionHistory
from dashboard.periods import clock_text, period_name, period_options, server_period_rows, split_rows
from dashboard.recording import Recorded, load_recorded
from dashboard.stream_client import StreamReader, court_of
from dashboard.tables import comparison_table, player_columns, player_table, stats_rows, team_table
from dashboard.totals import HSR_DEFAULT_MPS, hsr_choices, team_colours
from dashboard.units import UNITS, Units, units_named
from dashboard.views import court_figure, heatmap_figure, player_label, speed_figure
from perception.analytics.config import sport_config
from perception.errors import CourtsideError


def _cli() -> argparse.Namespace:
    p = argparse.ArgumentParser(prog="dashboard/app.py", add_help=False)
    p.add_argument("--stream", default=os.environ.get("COURTSIDE_STREAM_URL", "ws://127.0.0.1:8765/"))
    p.add_argument("--recording", default=os.environ.get("COURTSIDE_RECORDING", ""))
    p.add_argument("--refresh", type=float, default=float(os.environ.get("COURTSIDE_DASHBOARD_REFRESH_S", "1.0")))
    p.add_argument("--units", default=os.environ.get("COURTSIDE_UNITS", "kmh"))
    p.add_argument("--token", default=os.environ.get("COURTSIDE_TOKEN") or None)
    args, _ = p.parse_known_args(sys.argv[1:])
    return args


@st.cache_resource(show_spinner=False)
def shared_reader(url: str, token: str | None = None) -> StreamReader:
    """The one stream reader of this server process for ``url`` (shared by every session); a reader already
    registered for ``url`` in this process (`StreamReader.registry`, e.g. a benchmark's) is reused."""
    reader = StreamReader.registry.get(url)
    return reader if reader is not None else StreamReader(url, token=token).start()


@st.cache_resource(show_spinner="Loading the recording ...")
def shared_recording(path: str) -> Recorded:
    return load_recorded(path)


def _units(default: str) -> Units:
    try:
        first = units_named(default)
    except CourtsideError as exc:
        st.sidebar.error(f"--units: {exc}; using km/h.")
        first = UNITS["kmh"]
    keys = list(UNITS)
    key = st.sidebar.radio("Speed unit", keys, index=keys.index(first.key), horizontal=True, key="units",
                           format_func=lambda k: UNITS[k].label)
    return UNITS[key]


def _settings(units: Units, sport: str | None = None) -> Settings:
    """The recomputation settings, typed in ``units`` (one widget key per unit and sport), kept in m/s; the
    defaults are the sport's thresholds (`perception.analytics.config.sport_config`)."""
    sb = st.sidebar
    sb.header("Settings")
    d = Settings.from_config(sport_config(sport))
    u, f = units.label, units.factor
    tail = "" if sport in (None, "basketball") else f"_{sport}"  # a new sport: new widgets with its defaults
    k = units.key + tail
    sprint = sb.number_input(f"Sprint threshold ({u})", 0.5 * f, 12.0 * f, d.sprint_mps * f, 0.25 * f, key=f"sprint_{k}")
    dwell = sb.number_input("Sprint dwell (s)", 0.0, 5.0, d.dwell_s, 0.1, key="dwell_s" + tail)
    jog_lo, jog_hi = sb.slider(f"Jog band ({u})", 0.0, 8.0 * f, (d.jog_lo_mps * f, d.jog_hi_mps * f), 0.1 * f,
                               key=f"jog_band_{k}")
    default_edges = ", ".join(f"{e * f:g}" for e in d.zone_edges_mps)
    edges = sb.text_input(f"Zone edges ({u})", default_edges, key=f"zone_edges_{k}")
    bin_m = sb.number_input("Heatmap bin (m)", 0.25, 5.0, 1.0, 0.25, key="heatmap_bin_m")
    period_min = sb.number_input("Period length (min, 0 = one period)", 0.0, 60.0, 0.0, 1.0, key="period_min",
                                 help="Splits a stream without a game clock into periods of this length.")
    try:
        lo, hi = round(units.to_mps(jog_lo), 6), round(units.to_mps(jog_hi), 6)
        s = Settings(sprint_mps=round(units.to_mps(sprint), 6), dwell_s=dwell, jog_lo_mps=lo, jog_hi_mps=max(hi, lo + 0.1),
                     zone_edges_mps=tuple(round(units.to_mps(e), 6) for e in Settings.parse_edges(edges)),
                     heatmap_bin_m=bin_m, period_s=60.0 * period_min)
        s.config()
        return s
    except CourtsideError as exc:
        sb.error(f"Invalid setting ({exc}); using the defaults.")
        return d


def _sport(mode: str, url: str, token: str | None, path: str) -> str | None:
    """The game's sport (its court's name) when already known: the live stream's Hello, or the recording's."""
    try:
        if mode == "Live":
            return court_of(shared_reader(url, token).hello)["name"] if shared_reader(url, token).hello else None
        return shared_recording(path).court["name"] if path else None
    except (CourtsideError, OSError):
        return None


def _hsr(units: Units, settings: Settings) -> float:
    """The HSR threshold (m/s): one of the zone edges (HSR distance is the distance in the zones above)."""
    choices = hsr_choices(Settings().config().zone_names() + settings.config().zone_names()) or [HSR_DEFAULT_MPS]
    index = choices.index(HSR_DEFAULT_MPS) if HSR_DEFAULT_MPS in choices else len(choices) - 1
    return st.sidebar.selectbox("HSR threshold", choices, index=index, key="hsr_mps",
                                format_func=lambda v: f"{units.show(v):.3g} {units.label}")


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


@dataclass
class Shown:
    """What one refresh draws: the frames, roster, court, settings and (live) the server's totals."""

    history: PositionHistory
    roster: dict
    court: dict
    settings: Settings
    analysis: Analysis
    upto: int | None
    units: Units
    server_rows: list[dict] | None = None  # the server's whole-game rows; None: recompute from history
    coverage: str = ""  # what the recomputed numbers cover
    hsr_mps: float = HSR_DEFAULT_MPS
    server_heatmaps: dict | None = None  # the server's whole-game heatmaps (server totals mode)
    game_clock: dict | None = None  # the server's game clock (``/stats.json`` game_clock), None without one
    server_periods: list | None = None  # the server's per-period splits (``/stats.json`` periods)


def _table_height(rows: int) -> int:
    return 38 + 35 * max(rows, 1)  # every row visible (header + 35 px per row)


def _players_view(rows: list[dict], show: Shown, hsr: float) -> None:
    table = player_table(rows, show.roster, show.units, hsr)
    cols = player_columns(show.units, hsr)
    order = [c for c in table.columns if c != "name" or table["name"].astype(bool).any()]  # no empty name column
    st.dataframe(table, hide_index=True, width="stretch", key="player_table", height=_table_height(len(table)),
                 column_order=order, column_config={c.key: st.column_config.NumberColumn(c.header, format=c.fmt, help=c.help)
                                for c in cols})
    st.download_button("Table as CSV", _csv(table.rename(columns={c.key: c.header for c in cols})),
                       "courtside_players.csv", "text/csv", key="csv_table")
    st.subheader("Teams")
    teams = team_table(table, show.units)
    if len(teams):
        colours = team_colours(show.roster)
        teams.insert(1, "colour", [colours.get(int(t), "#2ca02c") for t in teams["team"]])
        st.table(teams.style.format(precision=1).map(lambda c: f"background-color: {c}; color: {c}",
                                                     subset=["colour"]).hide(axis="index"))
    st.caption("Team totals leave officials (team 2) out; 'per player' averages over the team's players.")


def _engine_stats(show: Shown) -> dict:
    """The engine's running stats over the history (a spinner when a settings change replays a long one)."""
    history, settings, analysis, upto = show.history, show.settings, show.analysis, show.upto
    if not len(history):
        return {}
    if analysis.needs_rebuild(history, settings, upto) and len(history) > 600:
        with st.spinner(f"Recomputing {len(history)} frames with the new settings ..."):
            return analysis.update(history, settings, upto)
    return analysis.update(history, settings, upto)


def _rows_for(show: Shown, view: str, period: int | None) -> tuple[list[dict], dict, bool, str]:
    """(table rows, engine stats, whether the server's heatmaps are drawn, a note) of the chosen period."""
    server = show.server_rows is not None
    server_maps = bool(server and show.server_heatmaps) and period is None
    rows = show.server_rows if period is None else server_period_rows(show.server_periods, period) if server else None
    note = ""
    if server and rows is None:
        note = ("This server keeps no per-period splits (no game clock, a stream worker or an edge): the period's "
                "numbers are recomputed from the frames this dashboard received.")
    need = rows is None or view == "Periods" or (view == "Heatmaps" and not server_maps)
    stats = _engine_stats(show) if need else {}
    if period is not None and need:
        stats = split_rows(show.analysis.period_stats(), period)
    return (rows if rows is not None else stats_rows(stats, show.roster)), stats, server_maps, note


def _views(show: Shown) -> None:
    """Draw the chosen view of the chosen period (only that one is built per refresh)."""
    history, upto, units = show.history, show.upto, show.units
    left, right = st.columns([1, 5])
    period = left.selectbox("Period", period_options(history.periods(), show.server_periods), key="period",
                            format_func=lambda p: period_name(p, show.game_clock)) or None  # 0: the whole game
    view = right.radio("View", VIEWS, horizontal=True, key="view", label_visibility="collapsed")
    rows, stats, server_maps, note = _rows_for(show, view, period)
    if not rows and show.server_rows is not None and period is None and len(history):
        st.warning("No server totals yet (/stats.json: see the line above). *Numbers: Recomputed here* shows "
                   "the frames this dashboard received.")
        return
    if not rows:
        st.info("No data yet: no player on court so far." if period is None else
                f"No player on court in {period_name(period, show.game_clock)} so far.")
        return
    hsr = show.hsr_mps
    ids = [int(r["player_id"]) for r in rows]

    def name(pid: int) -> str:
        return player_label(pid, show.roster)

    if note:
        st.caption(note)
    if view == "Heatmaps" and server_maps:
        st.caption("The server's heatmaps: the whole game, updated every 10 s.")
    elif show.coverage and (show.server_rows is None or view in ("Speed", "Court", "Heatmaps", "Periods")):
        st.caption(show.coverage)
    if view == "Players":
        _players_view(rows, show, hsr)
    elif view == "Speed":
        _speed_view(show, ids, name, period)
    elif view == "Court":
        title = "Positions, 5 s trails" + ("" if period is None else f" ({period_name(period, show.game_clock)})")
        st.plotly_chart(court_figure(show.court, history.trails(5.0, upto, period), show.roster, title),
                        width="stretch", key="court_chart")
    elif view == "Heatmaps":
        if server_maps:
            grids = show.server_heatmaps
            nx = next(iter(grids.values())).shape[0]
            _heatmaps(show, grids, ids, name, show.court["length"] / max(nx, 1))
        else:
            _heatmaps(show, {p: s.heatmap for p, s in stats.items()}, ids, name, show.settings.heatmap_bin_m)
    elif view == "Compare":
        pick = st.multiselect("Compare players", ids, default=ids[:2], key="compare_players", format_func=name)
        st.dataframe(comparison_table(rows, pick, {p: name(p) for p in pick}, units, hsr), width="stretch",
                     key="compare_table")
    else:
        _periods_view(show, ids, period)


def _periods_view(show: Shown, ids: list[int], period: int | None) -> None:
    """Per-period splits (the game clock's periods; without a clock, the sidebar's fixed-length blocks)."""
    units = show.units
    if show.settings.period_s <= 0 and not show.history.periods():
        st.caption("One period: this stream has no game clock; set a period length in the sidebar to split it.")
    periods = show.analysis.periods({p: int(show.roster.get(p, {}).get("team", -1)) for p in ids})
    if len(periods):
        periods = periods[periods["period"] > 0] if period is None else periods[periods["period"] == period]
    speeds = [c for c in periods.columns if c.endswith("_mps")]
    periods[speeds] = periods[speeds] * units.factor
    st.dataframe(periods.rename(columns={c: f"{c[:-4]} {units.label}" for c in speeds}), hide_index=True,
                 width="stretch", key="periods_table")


def _speed_view(show: Shown, ids: list[int], name, period: int | None = None) -> None:
    """Speed over the last 2 minutes (of the chosen period) for chosen players (the frames this dashboard received)."""
    history, settings, upto, units, rate = show.history, show.settings, show.upto, show.units, show.analysis.rate_hz
    chosen = st.multiselect("Players", ids, default=ids[:3], key="speed_players", format_func=name)
    series = speed_series(history, settings, chosen, window_s=120.0, upto=upto, rate_hz=rate, period=period)
    st.plotly_chart(speed_figure(series, settings.zone_edges_mps, show.roster, "Speed, last 2 minutes", units),
                    width="stretch", key="speed_chart")
    if chosen:
        def series_csv() -> bytes:  # built only when the button is pressed (the whole history)
            df = speed_series(history, settings, chosen, window_s=None, upto=upto, rate_hz=rate, period=period)
            return _csv(df.assign(speed=df["speed"] * units.factor).rename(columns={"speed": f"speed {units.label}"}))

        st.download_button("Time series as CSV", series_csv, "courtside_speed.csv", "text/csv", key="csv_series")


def _heatmaps(show: Shown, grids: dict, ids: list[int], name, bin_m: float) -> None:
    """One player's and one team's heatmap from ``grids`` (player_id -> (nx, ny) seconds per bin)."""
    left, right = st.columns(2)
    seen = [p for p in ids if grids.get(p) is not None]
    if not seen:
        st.info("No heatmap yet: no frame received.")
        return
    who = left.selectbox("Player", seen, key="heat_player", format_func=name)
    left.plotly_chart(heatmap_figure(show.court, grids[who], bin_m, f"Player {name(who)}"),
                      width="stretch", key="heat_player_chart")
    teams = sorted({int(show.roster.get(p, {}).get("team", -1)) for p in seen})
    team = right.selectbox("Team", teams, key="heat_team")
    members = [p for p in seen if int(show.roster.get(p, {}).get("team", -1)) == team]
    right.plotly_chart(heatmap_figure(show.court, _team_grid(grids, members), bin_m, f"Team {team}"),
                       width="stretch", key="heat_team_chart")


def _team_grid(grids: dict, members: list[int]):
    maps = [grids[p] for p in members if grids.get(p) is not None]
    return np.sum(maps, axis=0) if maps else None


def _clock(seconds: float | None) -> str:
    if seconds is None:
        return "--:--"
    m, sec = divmod(int(seconds), 60)
    return f"{m // 60}:{m % 60:02d}:{sec:02d}" if m >= 60 else f"{m:02d}:{sec:02d}"


def _indicators(status, meta: dict) -> None:
    """The state line: live / lost / ended, game clock, age of the newest data, what the totals cover."""
    age = status.seconds_since_frame
    colour = "green" if age is not None and age < 2 else "orange" if age is not None and age < 10 else "red"
    age_text = "no frame yet" if age is None else f"{age:.1f} s old"
    game = clock_text(meta.get("game_clock"))
    first = f"Game clock **{game}**" if game else f"Stream time **{_clock(meta.get('clock_s'))}** (no game clock)"
    parts = [first, f"newest data :{colour}[{age_text}]"]
    if meta.get("frame_id") is not None:
        parts.append(f"server totals at frame {meta['frame_id']}")
    if meta.get("restarts"):
        parts.append(f"{meta['restarts']} server restart(s) carried over")
    if status.totals_error:
        parts.append(f":orange[totals: {status.totals_error}]")
    st.markdown(" · ".join(parts))


def _live(url: str, token: str | None, settings: Settings, refresh: float, units: Units, hsr: float) -> None:
    reader = shared_reader(url, token)
    numbers = st.sidebar.radio("Numbers", ["Server totals (whole game)", "Recomputed here with these settings"],
                               key="numbers", help="Server totals are the server's running totals (/stats.json) "
                               "since the game began. Recomputed numbers cover only the frames this dashboard "
                               "received, with the settings below.")

    @st.fragment(run_every=refresh)
    def live_fragment() -> None:
        status = reader.status()
        if status.state == "waiting":
            st.info(f"Waiting for a stream at {url} ... (start one with `courtside serve`)")
            if status.last_error:
                st.caption(status.last_error)
            return
        rows, meta = reader.server_totals()
        game = meta.get("game_clock") or {}
        if game.get("ended"):
            st.info(f"Game ended: game {status.game_id}, final numbers ({clock_text(game)}).")
        elif status.state == "ended":
            st.info(f"Game ended: game {status.game_id}, final numbers at stream time {_clock(meta.get('clock_s'))}.")
        elif status.state == "lost":
            st.warning(f"Stream lost - reconnecting to {url} ... ({status.last_error or 'no frames'})")
        else:
            st.success(f"Live: game {status.game_id} · {status.frames} frames")
        _indicators(status, meta)
        if not len(reader.history) and not rows:
            st.info("No data yet: connected, waiting for the first frame.")
            return
        frames = reader.history.frames()
        span = (frames[-1].t_us - frames[0].t_us) / 1e6 if len(frames) > 1 else 0.0
        coverage = f"Drawn from the {span:.0f} s of frames this dashboard received."
        server = numbers.startswith("Server")
        _views(Shown(reader.history, reader.roster(), court_of(reader.hello), settings,
                     shared_analysis(url, repr(settings), reader.rate_hz), None, units,
                     rows if server else None, coverage, hsr, reader.server_heatmaps() if server else None,
                     meta.get("game_clock"), meta.get("periods") if server else None))

    live_fragment()


def _recorded(path: str, settings: Settings, units: Units, hsr: float) -> None:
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
    _views(Shown(hist, game.roster, game.court, settings, _analysis(path, game.rate_hz), max(upto, 1), units,
                 hsr_mps=hsr))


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
    units = _units(args.units)
    settings = _settings(units, _sport(mode, url if mode == "Live" else "", args.token,
                                       path if mode != "Live" else ""))
    hsr = _hsr(units, settings)
    if mode == "Live":
        _live(url, args.token, settings, refresh, units, hsr)
    elif path:
        _recorded(path, settings, units, hsr)
    else:
        st.info("Enter a recording file or a sequence directory in the sidebar.")


main()
