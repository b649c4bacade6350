"""A late joiner's snapshot carries each player's latest heatmap, though only some Stats carry the grids."""

from __future__ import annotations

import numpy as np

from perception.analytics.engine import PlayerStats
from server import codec
from server.hub import Hub
from server.source import SimulatedSource


def _stats(grid: float | None, players=(4, 7)):
    heat = None if grid is None else np.full((2, 3), grid)
    return codec.encode_stats({p: PlayerStats(player_id=p, distance_m=float(p), heatmap=heat) for p in players},
                              frame_id=1, heatmaps=grid is not None)


def _snapshot_grids(hub: Hub) -> dict:
    snap = codec.unpack(hub.snapshot_message()).snapshot
    return {pid: s.heatmap for pid, s in codec.decode_stats(snap.stats).items()}


def test_snapshot_between_heatmap_stats_keeps_the_last_grids():
    hub = Hub(SimulatedSource(players=2, seconds=1, backend="walkers").info)
    hub.latest_stats = _stats(1.0)
    hub.latest_stats = _stats(None)  # a light Stats: numbers, no grids
    grids = _snapshot_grids(hub)
    assert set(grids) == {4, 7} and grids[4].shape == (2, 3) and float(grids[4][1, 2]) == 1.0
    assert not any(len(p.heatmap) for p in hub.latest_stats.players)  # the held message itself is untouched


def test_a_later_heatmap_stats_replaces_the_held_grids():
    hub = Hub(SimulatedSource(players=2, seconds=1, backend="walkers").info)
    hub.latest_stats = _stats(1.0)
    hub.latest_stats = _stats(2.0, players=(4,))  # e.g. after a reset: player 7's old grid is not carried
    hub.latest_stats = _stats(None, players=(4, 7))
    grids = _snapshot_grids(hub)
    assert float(grids[4][0, 0]) == 2.0 and grids[7] is None
