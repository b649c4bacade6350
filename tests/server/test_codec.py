"""Codec: numpy frames <-> protobuf, sizes, round trips, malformed input."""

from __future__ import annotations

import numpy as np
import pytest

from perception.errors import ProtocolError
from perception.geometry.courts import basketball_court
from perception.skeleton import BONES, JOINT_NAMES
from perception.types import PlayerStats, Pose, Poses, PoseState, Track, Tracks, TrackStatus
from proto import courtside_pb2 as pb
from server import codec


def _game(players: int = 10, seed: int = 0, conf: bool = True) -> tuple[Tracks, Poses]:
    rng = np.random.default_rng(seed)
    tracks, poses = [], {}
    for i in range(players):
        c = np.array([rng.uniform(-14, 14), rng.uniform(-7.5, 7.5), 0.95])
        box = np.concatenate([c, [0.6, 0.5, 1.9], [rng.uniform(-np.pi, np.pi)]])
        tracks.append(Track(i + 1, box, rng.normal(0, 3, 3), TrackStatus(i % 5), 0.9))
        j = c + rng.uniform(-0.9, 0.9, (15, 3))
        j[:, 2] = rng.uniform(0.05, 1.85, 15)
        poses[i + 1] = Pose(i + 1, j, rng.uniform(0.3, 1, 15) if conf else np.ones(15))
    return Tracks(3, 1_700_000_000_000_000, tracks), Poses(3, 1_700_000_000_000_000, poses)


def test_frame_round_trip_within_half_a_millimetre():
    tracks, poses = _game()
    data = codec.pack(codec.encode_frame(tracks, poses), sequence=9, capture_time_us=tracks.t_capture_us)
    env = codec.unpack(data)
    assert env.WhichOneof("payload") == "frame"
    assert env.sequence == 9 and env.capture_time_us == tracks.t_capture_us
    assert env.schema_version == codec.SCHEMA_VERSION
    a = codec.decode_frame(env.frame)
    want_j = np.stack([poses.poses[t.track_id].joints for t in tracks.tracks])
    want_c = np.stack([poses.poses[t.track_id].confidence for t in tracks.tracks])
    assert a.ids.tolist() == [t.track_id for t in tracks.tracks]
    assert a.status.tolist() == [int(t.status) for t in tracks.tracks]
    assert np.abs(a.position - np.stack([t.box[:3] for t in tracks.tracks])).max() <= 0.0005 + 1e-9
    assert np.abs(a.joints - want_j).max() <= 0.0005 + 1e-9  # relative encoding adds no error
    assert np.abs(a.confidence - want_c).max() <= 0.5 / 255 + 1e-9
    assert np.abs(a.yaw - np.array([t.box[6] for t in tracks.tracks])).max() <= 0.0005 + 1e-9
    assert a.has_pose.all()


def test_size_is_at_most_150_bytes_per_player_with_15_joints():
    tracks, poses = _game(players=23, seed=1)
    frame = codec.encode_frame(tracks, poses)
    per_player = [p.ByteSize() + 3 for p in frame.players]  # + tag and 2-byte length inside Frame
    assert max(per_player) <= 150, per_player


def test_full_confidence_is_omitted_and_decodes_as_one():
    tracks, poses = _game(players=2, conf=False)
    frame = codec.encode_frame(tracks, poses)
    assert all(len(p.joint_confidence) == 0 for p in frame.players)
    assert (codec.decode_frame(frame).confidence == 1.0).all()


def test_tracks_without_pose_and_joints_off():
    tracks, poses = _game(players=3)
    del poses.poses[2]
    a = codec.decode_frame(codec.encode_frame(tracks, poses))
    assert a.has_pose.tolist() == [True, False, True]
    assert np.isnan(a.joints[1]).all()
    off = codec.encode_frame(tracks, poses, joints=False)
    assert all(len(p.joints_mm) == 0 for p in off.players)


def test_filter_frame_keeps_selected_players():
    tracks, poses = _game(players=5)
    frame = codec.encode_frame(tracks, poses)
    sub = codec.filter_frame(frame, [2, 4], joints=False)
    assert [p.player_id for p in sub.players] == [2, 4]
    assert all(len(p.joints_mm) == 0 for p in sub.players)
    assert len(frame.players[1].joints_mm) == 45  # the original is untouched


def test_tracks_poses_round_trip():
    tracks, poses = _game(players=4)
    t2, p2 = codec.frame_to_tracks_poses(codec.encode_frame(tracks, poses), tracks.t_capture_us)
    assert [t.status for t in t2.tracks] == [t.status for t in tracks.tracks]
    assert np.allclose(p2.poses[3].joints, poses.poses[3].joints, atol=6e-4)


def test_pose_state_round_trip_and_not_estimated_sends_no_joints():
    tracks, poses = _game(players=4)
    poses.poses[1].state = PoseState.NOT_ESTIMATED
    poses.poses[1].joints[:] = np.nan
    poses.poses[2].state = PoseState.POINTS_ONLY
    msg = codec.encode_frame(tracks, poses)
    assert not msg.players[0].joints_mm and msg.players[0].pose_state == pb.POSE_STATE_NOT_ESTIMATED
    assert msg.players[1].pose_state == pb.POSE_STATE_POINTS_ONLY
    assert msg.players[2].pose_state == pb.POSE_STATE_UNSPECIFIED  # ESTIMATED costs no bytes
    _, p2 = codec.frame_to_tracks_poses(msg)
    assert p2.poses[1].state == PoseState.NOT_ESTIMATED and np.isnan(p2.poses[1].joints).all()
    assert p2.poses[2].state == PoseState.POINTS_ONLY and p2.poses[3].state == PoseState.ESTIMATED
    assert [int(s) for s in PoseState] == [pb.PoseState.Value("POSE_STATE_" + s.name) for s in PoseState]


def test_bad_pose_shape_names_the_field():
    tracks, poses = _game(players=1)
    poses.poses[1] = Pose(1, np.zeros((17, 3)), np.ones(17))
    with pytest.raises(ProtocolError, match="joints"):
        codec.encode_frame(tracks, poses)


def test_decode_rejects_wrong_packed_lengths():
    frame = pb.Frame(frame_id=1)
    frame.players.add(player_id=1, position_mm=[1, 2])
    with pytest.raises(ProtocolError, match=r"players\[0\]\.position_mm"):
        codec.decode_frame(frame)
    frame = pb.Frame(frame_id=1)
    frame.players.add(player_id=1, position_mm=[1, 2, 3], joints_mm=[0] * 44)
    with pytest.raises(ProtocolError, match="joints_mm"):
        codec.decode_frame(frame)


@pytest.mark.parametrize("data", [b"\xff\xff\xff", b"", "text", b"\x0a\x05abc"])
def test_unpack_rejects_malformed(data):
    with pytest.raises(ProtocolError):
        codec.unpack(data)


def test_unpack_refuses_oversized():
    ping = codec.pack(pb.Ping(client_time_us=1))
    with pytest.raises(ProtocolError, match="over the limit"):
        codec.unpack(ping, max_size=len(ping) - 1)


def test_stats_round_trip():
    s = PlayerStats(player_id=4, distance_m=123.5, top_speed_mps=7.25, sprint_count=3,
                    mean_position=np.array([1.0, -2.0]), zone_time_s={"jog": 10.0},
                    heatmap=np.arange(6, dtype=float).reshape(2, 3))
    back = codec.decode_stats(codec.encode_stats({4: s}, frame_id=9))[4]
    assert back.distance_m == pytest.approx(123.5) and back.sprint_count == 3
    assert back.zone_time_s == {"jog": 10.0}
    assert back.heatmap.shape == (2, 3) and back.heatmap[1, 2] == 5.0
    assert back.mean_position.tolist() == [1.0, -2.0]
    light = codec.encode_stats({4: s}, heatmaps=False)
    assert codec.decode_stats(light)[4].heatmap is None and light.ByteSize() < 100


def test_hello_carries_court_skeleton_and_roster():
    class Profile:  # duck-typed BodyProfile
        player_id, team, number, height_m, build = 5, 1, 23, 1.98, 1.05
        kit_bgr = (255, 0, 16)

    hello = codec.make_hello(game_id="g1", court=basketball_court(), profiles=[Profile()], rate_hz=10)
    env = codec.unpack(codec.pack(hello))
    h = env.hello
    assert h.game_id == "g1" and h.schema_version == codec.SCHEMA_VERSION and h.position_unit_um == 1000
    assert h.court.name == "basketball" and h.court.length_m == 28.0 and len(h.court.lines) > 5
    assert list(h.skeleton.joint_names) == list(JOINT_NAMES)
    assert list(h.skeleton.bones) == [i for b in BONES for i in b]
    assert h.roster[0].number == 23 and h.roster[0].kit_rgb == 0x1000FF
    assert h.roster[0].height_m == pytest.approx(1.98)


def test_track_status_values_match_perception():
    for status in TrackStatus:
        assert pb.TrackStatus.Value(f"TRACK_STATUS_{status.name}") == int(status)


def test_pack_bytes_equals_pack():
    tracks, poses = _game(players=3)
    frame = codec.encode_frame(tracks, poses)
    a = codec.pack(frame, sequence=3, capture_time_us=11, send_time_us=12)
    b = codec.pack_bytes("frame", frame.SerializeToString(), sequence=3, capture_time_us=11, send_time_us=12)
    assert codec.unpack(a) == codec.unpack(b)
    with pytest.raises(ProtocolError):
        codec.pack_bytes("nope", b"")
