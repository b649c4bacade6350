"""Measured body profiles on the wire: Roster updates, Snapshot.roster for late joiners, record / replay."""

from __future__ import annotations

import asyncio
from types import SimpleNamespace

import numpy as np

from proto import courtside_pb2 as pb
from server import codec
from server.client import StreamClient
from server.hub import Published
from server.local import LocalStream
from server.recorder import Recorder, RecordingReader
from server.replay import RecordingSource
from server.source import ProfileChanges, SimulatedSource


def _estimate(tid: int, height: float, conf: float = 0.8):
    return SimpleNamespace(track_id=tid, height_m=height, bone_lengths_m=np.linspace(0.1, 0.5, 14),
                           confidence=conf, frames=40)


def test_measured_profile_encoding_and_change_filter():
    (m,) = codec.encode_measured_profiles([_estimate(7, 1.93)])
    assert m.player_id == 7 and m.team == codec.TEAM_UNKNOWN and abs(m.height_m - 1.93) < 1e-6
    assert len(m.bone_length_m) == 14 and m.profile_frames == 40 and abs(m.profile_confidence - 0.8) < 1e-6
    changes = ProfileChanges()
    assert [p.player_id for p in changes({7: _estimate(7, 1.93), 8: _estimate(8, 1.80)})] == [7, 8]
    assert changes({7: _estimate(7, 1.935), 8: _estimate(8, 1.80)}) is None  # < 1 cm: not re-sent
    assert [p.player_id for p in changes({7: _estimate(7, 1.95)})] == [7]


def test_roster_update_reaches_viewers_and_late_joiners():
    async def main():
        async with LocalStream(SimulatedSource(players=3, seconds=60, backend="walkers", rate_hz=50),
                               keep=True) as s:
            await s.wait_frames(2)
            async with StreamClient(s.url) as early:
                entry = codec.encode_measured_profiles([_estimate(101, 1.88)])
                item = s.published[max(s.published)]
                s.hub.publish(Published(item.frame_id + 1000, item.t_capture_us + 1, item.frame, item.frame_bytes,
                                        roster=entry))
                for _ in range(200):
                    env = await early.recv(timeout=5)
                    if env.WhichOneof("payload") == "roster":
                        break
                assert env.roster.players[0].player_id == 101
                assert abs(early.state.roster[101].height_m - 1.88) < 1e-6
                assert len(early.state.roster) == 4  # the 3 declared players + the measured one
            async with StreamClient(s.url) as late:
                assert [p.player_id for p in late.state.snapshot.roster] == [101]
                assert abs(late.state.roster[101].height_m - 1.88) < 1e-6
    asyncio.run(main())


def test_roster_is_recorded_and_replayed(tmp_path):
    path = tmp_path / "r.csrec"
    src = SimulatedSource(players=2, seconds=0.5, backend="walkers")
    with Recorder(path, codec.make_hello(game_id="r", rate_hz=10)) as rec:
        for st in src.states():
            frame = codec.encode_frame(st.tracks, st.poses)
            roster = codec.encode_measured_profiles([_estimate(5, 1.7 + st.frame_id / 100)]) if st.frame_id == 2 else []
            rec.write_published(Published(st.frame_id, 1_000_000 + st.t_capture_us, frame, frame.SerializeToString(),
                                          roster=roster))
    kinds = [e.WhichOneof("payload") for e in RecordingReader(path).envelopes()]
    assert kinds.count("roster") == 1 and kinds[kinds.index("roster") + 1] == "frame"
    states = list(RecordingSource(path).states())
    with_roster = [s for s in states if s.roster]
    assert len(with_roster) == 1 and with_roster[0].frame_id == 2
    assert isinstance(with_roster[0].roster[0], pb.PlayerProfile) and abs(with_roster[0].roster[0].height_m - 1.72) < 1e-6
