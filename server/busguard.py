"""What an edge accepts from the bus before it re-broadcasts anything (schema, size, players, frame ids).

Anyone who can publish on the game's subject can reach an edge's viewers, so every message is checked:

- size: at most ``max_bytes`` (default 1 MiB; a 64-player frame with joints is ~12 kB);
- schema: an Envelope (``codec.unpack``) whose payload is one the origin publishes (frame, stats, event,
  roster); a Frame must decode (``codec.decode_frame``: packed fields of the right length) with finite
  positions;
- players: at most ``max_players`` in a Frame, Stats or Roster (default 64), ids unique;
- frame ids: strictly increasing. An origin that restarts begins again at 0, so after ``restart_after``
  refused frames in a row (about 3 s at 10 Hz) the next one is taken as a new start: a forged frame with
  a huge id can hold the stream back that long at most (bus auth is what keeps forgers out).

Refusals raise ``ProtocolError`` naming the field; the edge counts them in
``courtside_bus_rejected_total{reason=...}``.
"""

from __future__ import annotations

import numpy as np

from perception.errors import ProtocolError
from proto import courtside_pb2 as pb
from server import codec

__all__ = ["BusGuard", "BUS_PAYLOADS"]

BUS_PAYLOADS = ("frame", "stats", "event", "roster")


class BusGuard:
    """Validate bus messages in order (holds the last frame id)."""

    def __init__(self, max_bytes: int = 1 << 20, max_players: int = 64, restart_after: int = 30):
        self.max_bytes, self.max_players, self.restart_after = max_bytes, max_players, restart_after
        self.last_frame_id: int | None = None
        self._refused_in_a_row = 0

    def check(self, data: bytes) -> pb.Envelope:
        """The message as an Envelope. Raises: ProtocolError (field = the reason, for the metric)."""
        if len(data) > self.max_bytes:
            raise ProtocolError("size", f"{len(data)} bytes is over {self.max_bytes}")
        env = codec.unpack(data)
        kind = env.WhichOneof("payload")
        if kind not in BUS_PAYLOADS:
            raise ProtocolError("kind", f"'{kind}' is not published on the bus")
        if kind == "frame":
            self._frame(env.frame)
        elif kind == "stats":
            self._count(len(env.stats.players), "stats.players")
        elif kind == "roster":
            self._count(len(env.roster.players), "roster.players")
        return env

    def _count(self, n: int, field: str) -> None:
        if n > self.max_players:
            raise ProtocolError(field, f"{n} players is over {self.max_players}")

    def _frame(self, frame: pb.Frame) -> None:
        self._count(len(frame.players), "frame.players")
        arrays = codec.decode_frame(frame)
        if len(set(arrays.ids.tolist())) != len(arrays.ids):
            raise ProtocolError("frame.players", "player ids are not unique")
        if not np.isfinite(arrays.position).all():
            raise ProtocolError("frame.players", "a position is not finite")
        fid = int(frame.frame_id)
        if self.last_frame_id is not None and fid <= self.last_frame_id:
            self._refused_in_a_row += 1
            if self._refused_in_a_row < self.restart_after:
                raise ProtocolError("frame.frame_id", f"{fid} is not after {self.last_frame_id}")
        self._refused_in_a_row = 0
        self.last_frame_id = fid
