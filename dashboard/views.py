"""Plotly figures of the dashboard: the drawn court with positions and trails, heatmaps, speed with zones.

Pure functions (data in, ``plotly.graph_objects.Figure`` out); no Streamlit here.
"""

from __future__ import annotations

import numpy as np
import pandas as pd
import plotly.graph_objects as go

from dashboard.totals import team_colours
from dashboard.units import UNITS, Units

__all__ = ["court_figure", "heatmap_figure", "speed_figure", "ZONE_COLOURS", "player_label"]

ZONE_COLOURS = ("#e8f4ea", "#cfe8d3", "#fff3c4", "#ffd9a8", "#ffb3a1", "#ff8c8c", "#e86a6a")
_FLOOR = "#d9b382"


def player_label(pid: int, roster: dict[int, dict] | None = None) -> str:
    """"7 · #23 T1" (id, shirt number, team) or just the id when the roster does not know the player."""
    info = (roster or {}).get(int(pid))
    if not info:
        return str(pid)
    return f"{pid} · #{info.get('number', '?')} T{info.get('team', '?')}"


def _court_traces(court: dict) -> list[go.Scatter]:
    hl, hw = court["length"] / 2, court["width"] / 2
    lines = list(court.get("lines") or [])
    if not lines:
        lines = [np.array([[-hl, -hw], [hl, -hw], [hl, hw], [-hl, hw], [-hl, -hw]]), np.array([[0, -hw], [0, hw]])]
    xs: list = []
    ys: list = []
    for pl in lines:
        pl = np.asarray(pl, np.float64).reshape(-1, 2)
        xs += pl[:, 0].tolist() + [None]
        ys += pl[:, 1].tolist() + [None]
    return [go.Scatter(x=xs, y=ys, mode="lines", line={"color": "white", "width": 2}, hoverinfo="skip",
                       showlegend=False, name="court")]


def _layout(fig: go.Figure, court: dict, title: str, floor: bool = True) -> go.Figure:
    hl, hw = court["length"] / 2, court["width"] / 2
    m = 1.5
    fig.update_layout(title=title, height=420, margin={"l": 10, "r": 10, "t": 40, "b": 10},
                      plot_bgcolor=_FLOOR if floor else "white", legend={"orientation": "h"},
                      xaxis={"range": [-hl - m, hl + m], "showgrid": False, "zeroline": False, "title": "x (m)",
                             "constrain": "domain"},
                      yaxis={"range": [-hw - m, hw + m], "showgrid": False, "zeroline": False, "title": "y (m)",
                             "scaleanchor": "x", "scaleratio": 1})
    return fig


def court_figure(court: dict, trails: dict[int, np.ndarray], roster: dict[int, dict] | None = None,
                 title: str = "Court") -> go.Figure:
    """The court with each player's current position (last trail point) and trail.

    Args:
        court: {"length", "width", "lines"} (see `dashboard.stream_client.court_of`).
        trails: player_id -> (K, 2) positions, oldest first.
        roster: player_id -> {"team", "number", "kit_rgb", ...}; markers in the team's kit colour
            (`dashboard.totals.team_colours`, as the overlay and the web viewer).
    """
    roster = roster or {}
    colours = team_colours(roster)
    fig = go.Figure(_court_traces(court))
    by_team: dict[int, list[int]] = {}
    for pid in sorted(trails):
        by_team.setdefault(int(roster.get(pid, {}).get("team", -1)), []).append(pid)
    for team, pids in sorted(by_team.items()):
        colour = colours.get(team, "#2ca02c")
        tx: list = []
        ty: list = []
        for pid in pids:
            tr = trails[pid]
            tx += tr[:, 0].tolist() + [None]
            ty += tr[:, 1].tolist() + [None]
        fig.add_trace(go.Scatter(x=tx, y=ty, mode="lines", line={"color": colour, "width": 1.5}, opacity=0.5,
                                 hoverinfo="skip", showlegend=False))
        last = np.array([trails[p][-1] for p in pids])
        labels = [str(roster.get(p, {}).get("number") or p) for p in pids]
        fig.add_trace(go.Scatter(x=last[:, 0], y=last[:, 1], mode="markers+text", text=labels,
                                 textfont={"color": "white", "size": 10}, name=f"team {team}",
                                 marker={"size": 18, "color": colour, "line": {"color": "white", "width": 1}},
                                 customdata=pids, hovertemplate="player %{customdata}<br>%{x:.1f}, %{y:.1f} m"))
    return _layout(fig, court, title)


def heatmap_figure(court: dict, grid: np.ndarray | None, bin_m: float, title: str = "Heatmap") -> go.Figure:
    """A position heatmap (seconds per bin, ``grid`` is (nx, ny), x major) under the drawn court lines."""
    fig = go.Figure()
    if grid is not None and grid.size:
        nx, ny = grid.shape
        x = -court["length"] / 2 + bin_m * (np.arange(nx) + 0.5)
        y = -court["width"] / 2 + bin_m * (np.arange(ny) + 0.5)
        fig.add_trace(go.Heatmap(x=x, y=y, z=grid.T, colorscale="YlOrRd", colorbar={"title": "s"},
                                 hovertemplate="%{x:.1f}, %{y:.1f} m: %{z:.1f} s<extra></extra>"))
    for tr in _court_traces(court):
        tr.line.color = "#333333"
        fig.add_trace(tr)
    return _layout(fig, court, title, floor=False)


def speed_figure(series: pd.DataFrame, zone_edges: tuple[float, ...], roster: dict[int, dict] | None = None,
                 title: str = "Speed", units: Units = UNITS["mps"]) -> go.Figure:
    """Speed over time per player with horizontal zone bands (``series["speed"]`` and ``zone_edges``, the
    lower edges, in m/s; drawn in ``units``)."""
    roster = roster or {}
    f = units.factor
    top = float(series["speed"].max()) * f if len(series) else 0.0
    ymax = max(top * 1.1, ((zone_edges[-1] if zone_edges else 0.0) + 1.0) * f, 1.0)
    edges = [e * f for e in zone_edges] + [ymax]
    # zone bands as layout shapes in one go (add_hrect validates the whole layout per call: ~15 ms each)
    shapes = [{"type": "rect", "xref": "paper", "x0": 0, "x1": 1, "yref": "y", "y0": edges[i], "y1": edges[i + 1],
               "fillcolor": ZONE_COLOURS[i % len(ZONE_COLOURS)], "opacity": 0.6, "line": {"width": 0},
               "layer": "below"} for i in range(len(edges) - 1)]
    data = []
    for pid, g in series.groupby("player_id", sort=True):
        data.append({"type": "scatter", "x": g["t"].to_numpy(), "y": g["speed"].to_numpy() * f, "mode": "lines",
                     "name": player_label(int(pid), roster)})
    layout = {"title": {"text": title}, "height": 360, "margin": {"l": 10, "r": 10, "t": 40, "b": 10},
              "xaxis": {"title": {"text": "time (s)"}}, "yaxis": {"title": {"text": f"speed ({units.label})"},
                                                                  "range": [0, ymax]},
              "shapes": shapes}
    return go.Figure({"data": data, "layout": layout}, skip_invalid=False)
