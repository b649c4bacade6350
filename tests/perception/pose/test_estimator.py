import numpy as np
import pytest

from perception.errors import SensorFileError
from perception.pose import make_pose_estimator
from perception.pose.config import NetConfig, PoseConfig
from perception.pose.model import PoseModel
from perception.types import Detections, SensorFrame, Track, Tracks, TrackStatus


def _scene(rig, skeletons, project_all):
    rng = np.random.default_rng(1)
    pts, boxes = [], []
    for jt in skeletons:
        p = jt[rng.integers(0, 15, 300)] + rng.normal(0, 0.06, (300, 3))
        pts.append(p)
        lo, hi = jt.min(0) - 0.15, jt.max(0) + 0.15
        lo[2] = 0.0
        c, s = 0.5 * (lo + hi), hi - lo
        boxes.append([c[0], c[1], c[2], s[0], s[1], s[2], 0.0])
    cloud = np.concatenate([np.c_[np.concatenate(pts), np.ones(900)],
                            np.c_[rng.uniform(-10, 10, (2000, 2)), np.zeros((2000, 2))]]).astype(np.float32)
    exact = project_all(rig, skeletons)
    perm = np.array([1, 2, 0])
    frame = SensorFrame(3, 1_000_000, {"node0": cloud}, {}, rig,
                        pose2d={c.camera_id: exact[perm, v] for v, c in enumerate(rig.cameras)},
                        pose2d_ids={c.camera_id: np.full(3, -1) for c in rig.cameras},  # not read at run time
                        clouds_in_court_frame=True)
    tracks = Tracks(3, 1_000_000, [Track(10 + k, np.array(b), np.zeros(3), TrackStatus.CONFIRMED, hits=5)
                                   for k, b in enumerate(boxes)]
                    + [Track(99, np.array(boxes[0]), np.zeros(3), TrackStatus.LOST, time_since_update=3)])
    return frame, tracks


def test_triangulation_fallback_recovers_every_tracked_player(rig, skeletons, project_all):
    frame, tracks = _scene(rig, skeletons, project_all)
    est = make_pose_estimator(PoseConfig(), rig, checkpoint=None, variant="triangulation")
    assert est.model is None
    poses = est.step(frame, tracks, Detections.empty(3, 1_000_000))
    assert sorted(poses.poses) == [10, 11, 12]  # the lost track gets no pose
    for k in range(3):
        err = np.linalg.norm(poses.poses[10 + k].joints - skeletons[k], axis=1)
        assert err.max() < 1e-3
        assert poses.poses[10 + k].confidence.min() > 0.5


def test_pointvoxel_checkpoint_round_trip_and_batched_step(rig, skeletons, project_all, tmp_path):
    frame, tracks = _scene(rig, skeletons, project_all)
    cfg = NetConfig(variant="fast", resolution=8, channels=(4, 4, 8, 8), sigma_m=0.15)
    PoseModel(cfg, meta={"note": "test"}).save(tmp_path / "tiny.pt")
    est = make_pose_estimator(PoseConfig(), rig, checkpoint=tmp_path / "tiny.pt", variant="fast")
    assert est.model is not None and est.model.cfg.resolution == 8
    poses = est.step(frame, tracks, None)
    assert sorted(poses.poses) == [10, 11, 12]
    for k in range(3):
        p = poses.poses[10 + k]
        assert p.joints.shape == (15, 3) and np.isfinite(p.joints).all()
        # an untrained net with the heatmap skip already lands near the joints (coarse cube: R = 8)
        assert np.linalg.norm(p.joints - skeletons[k], axis=1).mean() < 0.3
        assert ((0 <= p.confidence) & (p.confidence <= 1)).all()


def test_bad_checkpoint_names_the_file(rig, tmp_path):
    bad = tmp_path / "bad.pt"
    bad.write_bytes(b"not a checkpoint")
    with pytest.raises(SensorFileError, match="bad.pt"):
        make_pose_estimator(PoseConfig(), rig, checkpoint=bad)
    with pytest.raises(SensorFileError, match="no such checkpoint"):
        make_pose_estimator(PoseConfig(), rig, checkpoint=tmp_path / "missing.pt")


def test_unknown_variant_is_a_config_error(rig):
    from perception.errors import ConfigError

    with pytest.raises(ConfigError, match="variant"):
        make_pose_estimator(PoseConfig(), rig, variant="huge")
