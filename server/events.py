"""Track events for the stream: lost / regained / entered / left, from consecutive Tracks.

Pure state machine (no I/O): ``EventDetector.step(tracks)`` compares each track's status with the
previous frame's and returns the Event messages to broadcast.
"""

from __future__ import annotations

from perception.types import Tracks, TrackStatus
from proto import courtside_pb2 as pb
from server.codec import make_event

__all__ = ["EventDetector"]

_VISIBLE = (TrackStatus.CONFIRMED, TrackStatus.REGAINED)


class EventDetector:
    """Emits ENTERED (first confirmed), LOST, REGAINED, LEFT (status LEFT, or gone from the Tracks)."""

    def __init__(self) -> None:
        self._status: dict[int, TrackStatus] = {}
        self._pos: dict[int, object] = {}

    def step(self, tracks: Tracks) -> list[pb.Event]:
        """Args: this frame's tracks. Returns: the events it produced, in track order."""
        out: list[pb.Event] = []
        now: dict[int, TrackStatus] = {}
        fid, t = tracks.frame_id, tracks.t_capture_us
        for tr in tracks.tracks:
            tid, st = int(tr.track_id), TrackStatus(tr.status)
            now[tid] = st
            self._pos[tid] = tr.position
            prev = self._status.get(tid)
            if st in _VISIBLE and (prev is None or prev == TrackStatus.TENTATIVE):
                out.append(make_event(pb.EVENT_TYPE_ENTERED, tid, fid, t, tr.position))
            elif st == TrackStatus.LOST and prev in _VISIBLE:
                out.append(make_event(pb.EVENT_TYPE_LOST, tid, fid, t, tr.position))
            elif st in _VISIBLE and prev in (TrackStatus.LOST, TrackStatus.LEFT):
                out.append(make_event(pb.EVENT_TYPE_REGAINED, tid, fid, t, tr.position))
            elif st == TrackStatus.LEFT and prev is not None and prev != TrackStatus.LEFT:
                out.append(make_event(pb.EVENT_TYPE_LEFT, tid, fid, t, tr.position))
        for tid, prev in self._status.items():
            if tid not in now and prev != TrackStatus.LEFT and prev != TrackStatus.TENTATIVE:
                out.append(make_event(pb.EVENT_TYPE_LEFT, tid, fid, t, self._pos.pop(tid, None), "gone"))
        self._status = now
        return out
