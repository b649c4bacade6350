"""Codec of the Stats message: PlayerStats (perception.types) <-> pb.Stats (see ``perception.io.wire``)."""

from __future__ import annotations

from collections.abc import Iterable, Mapping

import numpy as np

from perception.errors import ProtocolError
from perception.types import PlayerStats
from proto import courtside_pb2 as pb

__all__ = ["encode_stats", "decode_stats"]

# ---------------------------------------------------------------------------------------------------
# Stats
# ---------------------------------------------------------------------------------------------------

_STAT_FLOATS = ("playing_time_s", "distance_m", "speed_mps", "mean_speed_mps", "top_speed_mps",
                "sprint_distance_m", "sprint_time_s", "jog_time_s", "metres_per_minute")
_STAT_INTS = ("sprint_count", "accelerations", "decelerations")


def encode_stats(stats: Mapping[int, PlayerStats] | Iterable[PlayerStats], frame_id: int = 0, *,
                 heatmaps: bool = True) -> pb.Stats:
    """Build the Stats message of every player's PlayerStats (a dict keyed by id or an iterable).

    Args:
        heatmaps: include each player's heatmap grid (the bulk of the message: 28 x 15 floats per player).
    """
    items = stats.values() if isinstance(stats, Mapping) else stats
    msg = pb.Stats(frame_id=int(frame_id))
    for s in items:
        m = msg.players.add(player_id=int(s.player_id))
        if s.identity_id:  # v4: kept per player identity; 0 is not written
            m.identity_id = int(s.identity_id)
        for name in _STAT_FLOATS:
            setattr(m, name, float(getattr(s, name)))
        for name in _STAT_INTS:
            setattr(m, name, int(getattr(s, name)))
        m.mean_position.extend(np.asarray(s.mean_position, dtype=np.float64).reshape(-1)[:2].tolist())
        for k, v in s.zone_time_s.items():
            m.zone_time_s[str(k)] = float(v)
        for k, v in s.zone_distance_m.items():
            m.zone_distance_m[str(k)] = float(v)
        if heatmaps and s.heatmap is not None:
            h = np.asarray(s.heatmap, dtype=np.float64)
            if h.ndim != 2:
                raise ProtocolError("stats.heatmap", f"player {s.player_id}: expected 2-D, got shape {h.shape}")
            m.heatmap_nx, m.heatmap_ny = int(h.shape[0]), int(h.shape[1])
            m.heatmap.extend(h.ravel().tolist())
    return msg


def decode_stats(msg: pb.Stats) -> dict[int, PlayerStats]:
    """Turn a Stats message back into PlayerStats keyed by player id.

    Raises:
        ProtocolError: a heatmap's size does not match its nx * ny.
    """
    out: dict[int, PlayerStats] = {}
    for i, m in enumerate(msg.players):
        s = PlayerStats(player_id=int(m.player_id), identity_id=int(m.identity_id))
        for name in _STAT_FLOATS:
            setattr(s, name, float(getattr(m, name)))
        for name in _STAT_INTS:
            setattr(s, name, int(getattr(m, name)))
        mp = list(m.mean_position)
        s.mean_position = np.array(mp[:2] if len(mp) >= 2 else [0.0, 0.0])
        s.zone_time_s = dict(m.zone_time_s)
        s.zone_distance_m = dict(m.zone_distance_m)
        if m.heatmap_nx or m.heatmap_ny or len(m.heatmap):
            if len(m.heatmap) != m.heatmap_nx * m.heatmap_ny:
                raise ProtocolError(f"stats.players[{i}].heatmap",
                                    f"{len(m.heatmap)} values for a {m.heatmap_nx} x {m.heatmap_ny} grid")
            s.heatmap = np.array(m.heatmap, dtype=np.float64).reshape(m.heatmap_nx, m.heatmap_ny)
        out[s.player_id] = s
    return out
