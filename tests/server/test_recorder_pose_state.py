"""The pose state (schema v3) survives recording and replay, and unplaced joints travel with confidence 0."""

from __future__ import annotations

import numpy as np

from perception.types import Pose, Poses, PoseState, Track, Tracks, TrackStatus
from server import codec
from server.hub import Published
from server.recorder import Recorder
from server.replay import RecordingSource

_STATES = [PoseState.ESTIMATED, PoseState.NOT_ESTIMATED, PoseState.POINTS_ONLY, PoseState.IMAGES_ONLY,
           PoseState.IMPLAUSIBLE]


def _frame(fid: int) -> tuple[Tracks, Poses]:
    tracks, poses = [], {}
    for k, state in enumerate(_STATES):
        box = np.array([k * 1.0, 0.5, 0.95, 0.6, 0.5, 1.9, 0.0])
        tracks.append(Track(k + 1, box, np.zeros(3), TrackStatus.CONFIRMED, hits=5))
        joints = box[:3] + np.linspace(-0.5, 0.5, 45).reshape(15, 3)
        conf = np.full(15, 0.8)
        if state == PoseState.NOT_ESTIMATED:
            joints[:], conf[:] = np.nan, 0.0
        if state == PoseState.IMAGES_ONLY:
            joints[5] = np.nan  # an unplaced wrist
            conf[5] = 0.0
        poses[k + 1] = Pose(k + 1, joints, conf, state)
    t = 1_000_000 + fid * 100_000
    return Tracks(fid, t, tracks), Poses(fid, t, poses)


def test_recorder_and_replay_keep_every_pose_state(tmp_path):
    path = tmp_path / "states.csrec"
    with Recorder(path, codec.make_hello(game_id="states", rate_hz=10)) as rec:
        for fid in range(3):
            tracks, poses = _frame(fid)
            msg = codec.encode_frame(tracks, poses)
            rec.write_published(Published(fid, tracks.t_capture_us, msg, msg.SerializeToString(), None, []))
    states = list(RecordingSource(path).states())
    assert len(states) == 3
    for st in states:
        got = {tid: p.state for tid, p in st.poses.poses.items()}
        assert got == {k + 1: s for k, s in enumerate(_STATES)}
        assert np.isnan(st.poses.poses[2].joints).all()  # NOT_ESTIMATED: no joints travelled
        images_only = st.poses.poses[4]
        assert np.isfinite(images_only.joints).all() and images_only.confidence[5] == 0.0
        assert images_only.confidence[4] > 0.7
