"""The plotly figure builders: court with trails, heatmap orientation, speed zone bands, labels."""

from __future__ import annotations

import numpy as np
import pandas as pd

from dashboard.views import court_figure, heatmap_figure, player_label, speed_figure

COURT = {"name": "basketball", "length": 28.0, "width": 15.0, "lines": []}


def test_court_figure_one_marker_trace_per_team_at_the_last_trail_point():
    trails = {1: np.array([[0.0, 0.0], [1.0, 2.0]]), 2: np.array([[5.0, 5.0]]), 3: np.array([[-3.0, 1.0]])}
    roster = {1: {"team": 0, "number": 23}, 2: {"team": 1, "number": 4}, 3: {"team": 0, "number": 9}}
    fig = court_figure(COURT, trails, roster)
    markers = [t for t in fig.data if t.mode == "markers+text"]
    assert [t.name for t in markers] == ["team 0", "team 1"]
    assert list(markers[0].customdata) == [1, 3] and list(markers[0].x) == [1.0, -3.0]
    assert list(markers[0].text) == ["23", "9"]
    assert fig.data[0].name == "court" and None in fig.data[0].x  # the default rectangle + halfway line


def test_heatmap_figure_puts_x_bins_on_the_x_axis():
    grid = np.zeros((28, 15))
    grid[27, 0] = 5.0  # the +x end, -y side
    fig = heatmap_figure(COURT, grid, 1.0)
    hm = fig.data[0]
    z = np.asarray(hm.z)
    iy, ix = np.unravel_index(np.argmax(z), z.shape)
    assert hm.x[ix] == 13.5 and hm.y[iy] == -7.0
    assert heatmap_figure(COURT, None, 1.0).data[0].type == "scatter"  # lines only, no data yet


def test_speed_figure_has_one_band_per_zone_and_labelled_lines():
    series = pd.DataFrame({"t": [0.0, 0.1, 0.0, 0.1], "player_id": [1, 1, 2, 2], "speed": [1.0, 2.0, 3.0, 9.0]})
    fig = speed_figure(series, (0.0, 2.0, 5.5), {1: {"team": 0, "number": 7}})
    assert len(fig.layout.shapes) == 3 and fig.layout.shapes[-1].y0 == 5.5
    assert fig.layout.yaxis.range[1] >= 9.0
    assert [t.name for t in fig.data] == ["1 · #7 T0", "2"]
    assert player_label(5) == "5"
