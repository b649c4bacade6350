"""The Frame encoder's bytes pinned (schema v5): the simulated game's frames and synthetic frames that reach
every branch (each pose state, unplaced joints, full and partial confidence, identities, float32 input).

The digests were taken with the encoder before it was vectorised; a change in any byte fails here.
"""

from __future__ import annotations

import hashlib

import numpy as np

from perception.types import Pose, Poses, PoseState, Track, Tracks, TrackStatus
from server import codec
from server.source import SimulatedSource

SIM_DIGEST = "eef6f592a21cf2a0fee9e0e72f5abc5cdca5a3bc071129fd965f8a328e218e7c"
SYNTH_DIGEST = "51970c67eb59bd7db3efddc7db74d3251bc1c1b2ba59aeb1f10776f4ceea2dfd"


def _digest(frames) -> str:
    h = hashlib.sha256()
    for f in frames:
        b = f.SerializeToString()
        h.update(len(b).to_bytes(4, "little") + b)
    return h.hexdigest()


def _synthetic(n_frames: int = 40, seed: int = 3):
    rng = np.random.default_rng(seed)
    states = list(PoseState)
    for k in range(n_frames):
        tracks, poses = [], {}
        for i in range(int(rng.integers(0, 14))):
            box = np.concatenate([rng.uniform(-30, 30, 3), rng.uniform(0.2, 2.2, 3), rng.uniform(-9, 9, 1)])
            vel = rng.normal(0, 3, 3)
            t = Track(track_id=int(rng.integers(1, 500)) * 16 + i, box=box if i % 3 else box.astype(np.float32),
                      velocity=vel, status=TrackStatus(int(rng.integers(1, 4))), score=float(rng.uniform()),
                      identity_id=int(rng.integers(0, 3)) * int(rng.integers(1, 99)))
            tracks.append(t)
            if i % 5 == 4:
                continue  # no pose
            j = box[:3] + rng.normal(0, 0.5, (15, 3))
            c = rng.uniform(0, 1.2, 15) if i % 4 else np.ones(15)
            j[rng.uniform(size=15) < 0.1] = np.nan
            state = states[(i + k) % len(states)]
            if state == PoseState.NOT_ESTIMATED:
                j[:] = np.nan
            poses[t.track_id] = Pose(t.track_id, j.astype(np.float32) if i % 2 else j, c, state)
        yield codec.encode_frame(Tracks(k, k * 100_000, tracks), Poses(k, k * 100_000, poses))
        yield codec.encode_frame(Tracks(k, k * 100_000, tracks), Poses(k, k * 100_000, poses), joints=False)
        yield codec.encode_frame(Tracks(k, k * 100_000, tracks))


def test_simulated_game_frames_keep_their_bytes():
    src = SimulatedSource(players=10, seconds=1e6, backend="walkers", rate_hz=10)
    frames = []
    for st in src.states():
        frames.append(codec.encode_frame(st.tracks, st.poses))
        if len(frames) == 150:
            break
    assert _digest(frames) == SIM_DIGEST


def test_synthetic_frames_keep_their_bytes():
    assert _digest(_synthetic()) == SYNTH_DIGEST
