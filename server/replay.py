"""Replay: a recording as a LiveSource (``courtside replay FILE [--speed X]``), with Seek.

The recorded Hello is announced (marked ``is_replay`` with the recording's first / last capture
times); frames keep their recorded capture times; the runner paces them at ``speed`` and executes the
viewers' Seek / pause / resume / speed commands.
"""

from __future__ import annotations

import logging
from collections.abc import Iterator
from pathlib import Path

from perception.geometry.courts import get_court
from server import codec
from server.recorder import RecordingReader
from server.source import GameInfo, LiveSource, LiveState

__all__ = ["RecordingSource"]

log = logging.getLogger(__name__)


class RecordingSource(LiveSource):
    """Serve a recording.

    Args:
        path: the recording file.
        loop: start again after the last frame.
    Raises:
        SensorFileError: not a readable recording.
    """

    realtime = True

    def __init__(self, path: str | Path, loop: bool = False):
        self.reader = RecordingReader(path)
        self.loop = loop
        self.errors = len(self.reader.skipped)
        for line in self.reader.problems():
            log.warning("%s", line)
        h = self.reader.hello
        try:
            court = get_court(h.court.name or "basketball")
        except KeyError:
            court = get_court("basketball")
        hello = type(h)()
        hello.CopyFrom(h)
        hello.is_replay = True
        hello.start_time_us, hello.end_time_us = self.reader.start_time_us, self.reader.end_time_us
        self.info = GameInfo(game_id=h.game_id, court=court, rig=None, profiles=[], rate_hz=h.rate_hz or 10.0,
                             is_replay=True, start_time_us=hello.start_time_us, end_time_us=hello.end_time_us,
                             description=f"replay of {path}", hello=hello)
        self._start = 0

    def states(self) -> Iterator[LiveState]:
        return self._from(self._start)

    def seek(self, time_us: int) -> Iterator[LiveState]:
        """A new state iterator starting at the last frame at or before ``time_us``."""
        return self._from(self.reader.frame_index_at(time_us))

    def _from(self, start: int) -> Iterator[LiveState]:
        while True:
            stats = clock = None
            roster: list = []
            for env in self.reader.envelopes(start):
                kind = env.WhichOneof("payload")
                if kind == "stats":
                    stats = codec.decode_stats(env.stats)
                    clock = _recorded_clock(env, clock)
                elif kind == "roster":
                    roster.extend(env.roster.players)
                elif kind == "frame":
                    tracks, poses = codec.frame_to_tracks_poses(env.frame, env.capture_time_us)
                    yield LiveState(tracks.frame_id, env.capture_time_us, tracks, poses, stats, roster or None,
                                    _clock_at(clock, env.capture_time_us))
                    roster = []
            if not self.loop:
                return
            start = 0

    def close(self) -> None:
        self.reader.close()


def _recorded_clock(env, last):
    """The game clock of a recorded Stats envelope (v5; None before v5); a bad one is logged, the last kept."""
    from perception.errors import ProtocolError

    try:
        return codec.decode_clock(env.stats, env.capture_time_us)
    except ProtocolError as exc:
        log.warning("recording: a Stats clock at %d us skipped: %s", env.capture_time_us, exc)
        return last


def _clock_at(clock, t_us: int):
    """A recorded clock state carried forward to capture time ``t_us`` (running: its elapsed time advances)."""
    if clock is None or not clock.running or t_us <= clock.t_us:
        return clock
    from dataclasses import replace

    elapsed = min(clock.elapsed_s + (t_us - clock.t_us) / 1e6, clock.period_length_s)
    return replace(clock, elapsed_s=elapsed, in_play=clock.in_play and elapsed < clock.period_length_s, t_us=t_us)
