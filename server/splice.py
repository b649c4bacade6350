"""Filtered Frames spliced from per-player bytes: the fan-out cost of a subscription filter (see hub.py)."""

from __future__ import annotations

from proto import courtside_pb2 as pb
from server import codec
from server.codec import _varint

__all__ = ["FrameSplicer", "envelope_head", "with_head"]


def envelope_head(name: str, *, sequence: int = 0, capture_time_us: int = 0) -> bytes:
    """The bytes of an Envelope up to its ``name`` payload's length (``with_head`` completes it): built once
    per broadcast, shared by every filtered variant of the frame. Same bytes as ``codec.pack_bytes``."""
    return codec.pack_bytes(name, b"", sequence=sequence, capture_time_us=capture_time_us)[:-1]  # drop len 0


def with_head(head: bytes, payload: bytes) -> bytes:
    """``envelope_head(...)`` joined with a serialised payload: one Envelope."""
    return head + _varint(len(payload)) + payload


class FrameSplicer:
    """Filtered copies of one Frame as bytes, spliced from per-player pieces serialised once.

    A Frame is ``frame_id`` (field 1) plus repeated ``players`` (field 2); protobuf parses concatenated
    fields, so a frame holding some players is the frame-id bytes followed by those players' encoded
    fields. Each player is serialised once (and once more without joints, when asked), so a viewer's
    filter costs a ``bytes.join`` instead of a message copy and serialisation. The output parses to the
    same message as ``filter_frame(...).SerializeToString()``.
    """

    _TAG = b"\x12"  # field 2, wire type 2 (length-delimited)

    def __init__(self, frame: pb.Frame):
        self.frame = frame
        self._head = pb.Frame(frame_id=frame.frame_id).SerializeToString()
        self._ids = [int(ps.player_id) for ps in frame.players]
        self._full: list[bytes] | None = None
        self._bare: list[bytes] | None = None

    def _pieces(self, joints: bool) -> list[bytes]:
        if joints:
            if self._full is None:
                self._full = [self._field(ps.SerializeToString()) for ps in self.frame.players]
            return self._full
        if self._bare is None:
            bare = []
            for ps in self.frame.players:
                q = pb.PlayerState()
                q.CopyFrom(ps)
                q.ClearField("joints_mm")
                q.ClearField("joint_confidence")
                bare.append(self._field(q.SerializeToString()))
            self._bare = bare
        return self._bare

    def _field(self, body: bytes) -> bytes:
        return self._TAG + _varint(len(body)) + body

    def bytes(self, players: frozenset[int] | None = None, joints: bool = True) -> bytes:
        """The serialised Frame with only ``players`` (None: all), joints or not."""
        pieces = self._pieces(joints)
        if players is None:
            return self._head + b"".join(pieces)
        return self._head + b"".join(p for pid, p in zip(self._ids, pieces, strict=True) if pid in players)
