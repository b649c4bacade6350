"""GroundTruthConverter against the plain per-player definition of its output (same floats, same statuses)."""

from __future__ import annotations

import numpy as np

from perception.types import GroundTruth, TrackStatus
from server.gtconvert import GroundTruthConverter


class _Reference:
    """Each player on its own: velocity by finite difference against the previous frame's position."""

    def __init__(self):
        self.prev = {}

    def convert(self, gt):
        out, seen = [], {}
        for i, pid in enumerate(np.asarray(gt.player_ids, dtype=np.int64).tolist()):
            box = np.asarray(gt.boxes[i], dtype=np.float64)
            vel = np.zeros(3)
            prev = self.prev.get(pid)
            if prev is not None and gt.t_capture_us > prev[0]:
                vel = (box[:3] - prev[1]) / ((gt.t_capture_us - prev[0]) * 1e-6)
            seen[pid] = (gt.t_capture_us, box[:3].copy())
            on = bool(gt.on_court[i]) if gt.on_court is not None and len(gt.on_court) > i else True
            out.append((pid, box, vel, TrackStatus.CONFIRMED if on else TrackStatus.LEFT,
                        np.asarray(gt.joints[i], dtype=np.float64)))
        self.prev = seen
        return out


def test_converter_matches_the_per_player_definition():
    rng = np.random.default_rng(5)
    conv, ref = GroundTruthConverter(), _Reference()
    t = 0
    for k in range(60):
        n = int(rng.integers(0, 9))
        ids = rng.choice(12, n, replace=k % 7 == 3) + 1  # players come and go; now and then an id twice
        t += int(rng.choice([100_000, 33_333, 0, -50_000]))  # a repeated and a backwards time too
        on = None if k % 5 == 0 else rng.uniform(size=max(0, n - k % 3)) > 0.3  # absent, or short
        gt = GroundTruth(k, t, ids, rng.normal(0, 10, (n, 7)), rng.normal(0, 1, (n, 15, 3)), on)
        tracks, poses = conv.convert(gt)
        want = ref.convert(gt)
        assert [tr.track_id for tr in tracks.tracks] == [w[0] for w in want]
        for tr, (_, box, vel, status, _) in zip(tracks.tracks, want, strict=True):
            assert np.array_equal(tr.box, box) and np.array_equal(tr.velocity, vel) and tr.status == status
        last = {w[0]: w[4] for w in want}  # an id twice: the later one's pose, as in a dict
        assert set(poses.poses) == set(last)
        for pid, joints in last.items():
            assert np.array_equal(poses.poses[pid].joints, joints)
            assert np.array_equal(poses.poses[pid].confidence, np.ones(15))
