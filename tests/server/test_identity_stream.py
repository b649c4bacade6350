"""Schema v4: player identities on the stream (codec), the pipeline's identity layer, and a team sheet on
``serve`` / ``demo`` (roster entries, officials out of the stats, a bad file in one line)."""

from __future__ import annotations

import numpy as np
import pytest

from perception.types import PlayerStats, Track, Tracks, TrackStatus
from server import codec


def _track(tid, x, identity=0, status=TrackStatus.CONFIRMED):
    return Track(tid, np.array([x, 1.0, 0.9, 0.6, 0.5, 1.8, 0.0]), np.zeros(3), status, identity_id=identity)


def test_identity_travels_only_when_set():
    tracks = Tracks(3, 0, [_track(4, 1.0, identity=2), _track(9, -3.0)])
    frame = codec.encode_frame(tracks)
    assert [p.identity_id for p in frame.players] == [2, 0]
    plain = codec.encode_frame(Tracks(3, 0, [_track(4, 1.0), _track(9, -3.0)]))
    assert len(frame.SerializeToString()) == len(plain.SerializeToString()) + 2  # tag + one varint byte
    a = codec.decode_frame(codec.unpack(codec.pack(frame)).frame)
    assert a.identity.tolist() == [2, 0]
    back, _ = codec.frame_to_tracks_poses(frame)
    assert [t.identity_id for t in back.tracks] == [2, 0]
    assert codec.SCHEMA_VERSION >= 4 and codec.unpack(codec.pack(frame)).schema_version == codec.SCHEMA_VERSION


def test_stats_keyed_per_identity_round_trip():
    msg = codec.encode_stats([PlayerStats(player_id=5, distance_m=3.0, identity_id=5), PlayerStats(player_id=8)])
    assert [m.identity_id for m in msg.players] == [5, 0]
    out = codec.decode_stats(msg)
    assert out[5].identity_id == 5 and out[8].identity_id == 0


class _Scripted:
    """A tracker stand-in: the tracks of each frame from a script."""

    def __init__(self, script):
        self.script, self.k = script, 0

    def step(self, dets, frame=None):
        tracks = self.script[self.k]
        self.k += 1
        return tracks


class _NoDetector:
    def step(self, frame):
        from perception.types import Detections

        return Detections(frame.frame_id, frame.t_capture_us, np.zeros((0, 7)), np.zeros(0))


def test_pipeline_labels_tracks_and_keeps_stats_per_identity():
    from types import SimpleNamespace

    from perception.geometry.courts import get_court
    from perception.pipeline import Pipeline, PipelineOptions
    from perception.sim.rig import preset_rig

    pipe = Pipeline(preset_rig("basketball-4"), get_court("basketball"),
                    options=PipelineOptions(pose=None, appearance=False, profiles=False))
    # track 1 walks along x for 2 s, is lost, and comes back as track 5 a step further on (a fragment)
    script = []
    for k in range(40):
        t = 1_000_000 + k * 100_000
        x = -5.0 + 0.15 * k
        trs = [_track(1, x)] if k < 20 else ([] if k < 23 else [_track(5, x)])
        script.append(Tracks(k, t, trs))
    pipe.detector, pipe.tracker = _NoDetector(), _Scripted(script)
    outs = [pipe.step(SimpleNamespace(frame_id=k, t_capture_us=s.t_capture_us)) for k, s in enumerate(script)]
    assert outs[5].tracks.tracks[0].identity_id == 1
    assert outs[30].tracks.tracks[0].track_id == 5 and outs[30].tracks.tracks[0].identity_id == 1
    stats = outs[-1].stats
    assert list(stats) == [1] and stats[1].identity_id == 1
    # about 0.15 m per frame over 36 frames with the player (the 3 unseen frames bridged or not: >= 33)
    assert 33 * 0.15 * 0.9 < stats[1].distance_m < 39 * 0.15 * 1.1
    frame = codec.encode_frame(outs[30].tracks)
    assert frame.players[0].player_id == 5 and frame.players[0].identity_id == 1


SHEET = """
teams:
  - team: 0
    name: Home
    kit: "#ff0000"
    players:
      - {number: 7, name: A. Player, id: 1}
      - {number: 9, name: C. Player}
  - team: 1
    name: Away
    kit: "#0000ff"
    players: [{number: 4, name: B. Player, id: 2}]
officials:
  - {name: Referee, id: 3}
"""


class _Inner:
    """A LiveSource stand-in: three people walking, no stats of its own, one declared profile."""

    realtime = True
    errors = 0

    def __init__(self):
        from perception.geometry.courts import get_court
        from server.source import GameInfo

        declared = SimpleProfile(2, 3, 0, "sim-2", 1.9)
        self.info = GameInfo(game_id="t", court=get_court("basketball"), profiles=[declared], rate_hz=10.0)

    def states(self):
        from perception.types import Poses
        from server.source import LiveState

        for k in range(15):
            t = k * 100_000
            trs = Tracks(k, t, [_track(i, -4.0 + i + 0.1 * k) for i in (1, 2, 3)])
            yield LiveState(k, t, trs, Poses(k, t, {}))


class SimpleProfile:
    def __init__(self, pid, team, number, name, height):
        self.player_id, self.team, self.number, self.name, self.height_m = pid, team, number, name, height


def test_team_sheet_source_roster_and_officials(tmp_path):
    from perception.analytics.teamsheet import load_team_sheet
    from server.teamsheet import with_roster_size, with_team_sheet

    path = tmp_path / "sheet.yaml"
    path.write_text(SHEET)
    sheet = load_team_sheet(path)
    inner = _Inner()
    src = with_team_sheet(inner, sheet)
    assert with_team_sheet(inner, None) is inner
    hello = codec.make_hello(game_id="t", profiles=src.info.profiles)
    roster = {p.player_id: p for p in hello.roster}
    assert sorted(roster) == [1, 2, 3]  # the declared profile of 2 under the sheet's entry, and the bound entries
    assert (roster[3].name, roster[3].team) == ("Referee", 2)  # the official: in the roster as team 2
    assert (roster[1].name, roster[1].number, roster[1].team, roster[1].kit_rgb) == ("A. Player", 7, 0, 0xFF0000)
    assert (roster[2].name, roster[2].team, roster[2].kit_rgb) == ("B. Player", 1, 0x0000FF)
    assert roster[2].height_m == pytest.approx(1.9)  # the declared profile's measurements are kept
    states = list(src.states())
    assert states[-1].stats and 3 not in states[-1].stats and sorted(states[-1].stats) == [1, 2]
    assert all(len(st.tracks.tracks) == 3 for st in states)  # the official stays in the frames
    cfg = with_roster_size(None, sheet)
    assert cfg.tracking.roster_size == 4 and with_roster_size(None, None) is None


@pytest.mark.parametrize("command", [["serve"], ["demo", "--no-dashboard"]])
def test_a_bad_team_sheet_is_one_line_naming_file_and_field(tmp_path, capsys, command):
    from perception.cli import main

    bad = tmp_path / "bad.yaml"
    bad.write_text('teams:\n  - team: 0\n    kit: "#12"\n')
    rc = main([*command, "--team-sheet", str(bad), "--port", "0"])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc != 0 and len(err) == 1
    assert str(bad) in err[0] and "teams[0].kit" in err[0]
