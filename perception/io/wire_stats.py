"""Codec of the Stats message: PlayerStats (perception.types) <-> pb.Stats, and its game clock
(`perception.analytics.clock.ClockState` <-> pb.GameClock, schema v5); see ``perception.io.wire``."""

from __future__ import annotations

from collections.abc import Iterable, Mapping

import numpy as np

from perception.analytics.clock import ClockState
from perception.errors import ProtocolError
from perception.types import PlayerStats
from proto import courtside_pb2 as pb

__all__ = ["encode_stats", "decode_stats", "encode_clock", "decode_clock"]

# ---------------------------------------------------------------------------------------------------
# Stats
# ---------------------------------------------------------------------------------------------------

_STAT_FLOATS = ("playing_time_s", "distance_m", "speed_mps", "mean_speed_mps", "top_speed_mps",
                "sprint_distance_m", "sprint_time_s", "jog_time_s", "metres_per_minute")
_STAT_INTS = ("sprint_count", "accelerations", "decelerations")


def encode_clock(clock: ClockState) -> pb.GameClock:
    """The GameClock message of a clock state (false / zero fields are not written)."""
    return pb.GameClock(period=int(clock.period), periods=int(clock.periods),
                        period_length_s=float(clock.period_length_s), elapsed_s=float(clock.elapsed_s),
                        running=bool(clock.running), ended=bool(clock.ended), in_play=bool(clock.in_play),
                        counts_down=bool(clock.counts_down), offset_s=float(clock.offset_s), sport=clock.sport)


def decode_clock(msg: pb.Stats | pb.GameClock, t_us: int = 0) -> ClockState | None:
    """The clock of a Stats message (or a GameClock) at capture time ``t_us``; None when it has none (a
    writer older than v5, or a server without a clock).

    Raises:
        ProtocolError: a period of 0, or a negative or non-finite time.
    """
    if isinstance(msg, pb.Stats):
        if not msg.HasField("clock"):
            return None
        msg = msg.clock
    length, elapsed, offset = float(msg.period_length_s), float(msg.elapsed_s), float(msg.offset_s)
    if msg.period < 1:
        raise ProtocolError("stats.clock.period", f"must be >= 1, got {msg.period}")
    if not all(np.isfinite(v) and v >= 0 for v in (length, elapsed, offset)):
        raise ProtocolError("stats.clock", f"times must be finite and >= 0, got length {length}, elapsed "
                            f"{elapsed}, offset {offset}")
    return ClockState(int(msg.period), int(msg.periods), length, min(elapsed, length) if length else elapsed,
                      bool(msg.running), bool(msg.ended), bool(msg.in_play), bool(msg.counts_down), offset,
                      msg.sport, int(t_us))


def encode_stats(stats: Mapping[int, PlayerStats] | Iterable[PlayerStats], frame_id: int = 0, *,
                 heatmaps: bool = True, clock: ClockState | None = None) -> pb.Stats:
    """Build the Stats message of every player's PlayerStats (a dict keyed by id or an iterable).

    Args:
        heatmaps: include each player's heatmap grid (the bulk of the message: 28 x 15 floats per player).
        clock: the game clock at this frame (v5; None: no clock field).
    """
    items = stats.values() if isinstance(stats, Mapping) else stats
    msg = pb.Stats(frame_id=int(frame_id))
    if clock is not None:
        msg.clock.CopyFrom(encode_clock(clock))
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
