"""Pose.state: what each pose rests on, implausible skeletons flagged, unplaced joints marked, mode checks."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from perception.errors import ConfigError
from perception.pose import make_pose_estimator
from perception.pose.bonefit import fit_bone_lengths
from perception.pose.config import NetConfig, PoseConfig
from perception.pose.estimator import PoseEstimator
from perception.pose.model import PoseModel
from perception.pose.plausibility import nominal_lengths, skeleton_deviation
from perception.pose.states import (
    ROUTE_IMAGES,
    ROUTE_MAIN,
    ROUTE_NONE,
    ROUTE_POINTS,
    ROUTE_TRIANGULATE,
    route_players,
)
from perception.pose.triangulation import triangulate_pose
from perception.skeleton import BONES
from perception.types import PoseState, Rig
from tests.perception.pose.test_estimator import _scene

_TINY = dict(variant="fast", resolution=8, channels=(4, 4, 8, 8), sigma_m=0.15)
N, E, P, IM = (int(s) for s in (PoseState.NOT_ESTIMATED, PoseState.ESTIMATED, PoseState.POINTS_ONLY,
                                PoseState.IMAGES_ONLY))


def test_routes_follow_the_table():
    seen, pts = np.array([1, 1, 0, 0], bool), np.array([1, 0, 1, 0], bool)
    r, s = route_players("both", seen, pts, points_model=False)
    assert r.tolist() == [ROUTE_MAIN, ROUTE_TRIANGULATE, ROUTE_NONE, ROUTE_NONE] and s.tolist() == [E, IM, N, N]
    r, s = route_players("both", seen, pts, points_model=True)
    assert r.tolist() == [ROUTE_MAIN, ROUTE_TRIANGULATE, ROUTE_POINTS, ROUTE_NONE] and s.tolist() == [E, IM, P, N]
    r, s = route_players(None, seen, pts, points_model=False)
    assert s.tolist() == [E, E, N, N]
    r, s = route_players("points", seen, pts, points_model=False)
    assert s.tolist() == [P, IM, P, N]


def _no_2d(frame, players=(0, 1, 2)):
    keep = [k for k in range(3) if k not in players]
    perm = np.array([1, 2, 0])  # _scene's order of the 2D poses
    rows = [i for i, p in enumerate(perm) if p in keep]
    return dataclasses.replace(frame, pose2d={c: v[rows] for c, v in frame.pose2d.items()})


def test_no_2d_pose_is_not_estimated_without_a_points_model(rig, skeletons, project_all, tmp_path):
    frame, tracks = _scene(rig, skeletons, project_all)
    PoseModel(NetConfig(**_TINY)).save(tmp_path / "both.pt")
    est = make_pose_estimator(PoseConfig(), rig, checkpoint=tmp_path / "both.pt")
    est.points_model = None  # whatever is shipped
    poses = est.step(_no_2d(frame, players=(1,)), tracks)
    assert poses.poses[11].state == PoseState.NOT_ESTIMATED
    assert np.isnan(poses.poses[11].joints).all() and (poses.poses[11].confidence == 0).all()
    assert poses.poses[10].state in (PoseState.ESTIMATED, PoseState.IMPLAUSIBLE)


def test_no_2d_pose_gets_the_points_model(rig, skeletons, project_all, tmp_path):
    frame, tracks = _scene(rig, skeletons, project_all)
    PoseModel(NetConfig(**_TINY, mode="points", heat_skip=False)).save(tmp_path / "points.pt")
    cfg = PoseConfig(points_checkpoint=str(tmp_path / "points.pt"), estimator="triangulation")
    est = make_pose_estimator(cfg, rig)
    poses = est.step(_no_2d(frame, players=(0, 2)), tracks)
    assert poses.poses[11].state == PoseState.ESTIMATED  # triangulated
    for tid in (10, 12):  # an untrained points net: a points-only pose, implausible or not, never ESTIMATED
        assert poses.poses[tid].state in (PoseState.POINTS_ONLY, PoseState.IMPLAUSIBLE)
        assert np.isfinite(poses.poses[tid].joints).all()


def test_a_stretched_skeleton_is_flagged_and_its_confidence_lowered(rig, skeletons):
    est = PoseEstimator(PoseConfig(), rig, None)
    joints = skeletons.copy()
    joints[1, 1] = joints[1, 0] + np.array([0.0, 0.0, 0.94])  # a neck-to-nose bone of 0.94 m
    boxes = np.array([[*j.mean(0), 0.8, 0.8, 1.9, 0.0] for j in skeletons])
    conf, states = np.full((3, 15), 0.9), np.full(3, E)
    dev = est.flag_implausible([1, 2, 3], joints, conf, states, boxes)
    assert states.tolist() == [E, int(PoseState.IMPLAUSIBLE), E]
    assert dev[1] > 2.5 and dev[0] < 0.4 and dev[2] < 0.4
    assert conf[1].max() <= 0.25 and conf[0].min() == 0.9


def test_a_joint_far_outside_the_box_is_implausible(skeletons):
    boxes = np.array([[*skeletons[0].mean(0), 0.8, 0.8, 1.9, 0.0]])
    far = skeletons[:1].copy()
    far[0, 5] += np.array([1.5, 0.0, 0.0])
    ref = nominal_lengths(1.9)
    assert skeleton_deviation(skeletons[:1], ref, boxes)[0] < 0.4
    assert skeleton_deviation(far, ref, boxes)[0] >= 1.0


def test_triangulation_marks_unplaceable_joints(rig, skeletons, project_all):
    p2d = project_all(rig, skeletons[:1])[0]
    p2d[1:, 5, 2] = 0.0  # the left wrist seen in one view only
    r = triangulate_pose(p2d, rig.cameras)
    assert np.isnan(r.joints[5]).all() and r.confidence[5] == 0
    est = PoseEstimator(PoseConfig(), rig, None)
    j, c = est.estimate([np.zeros((0, 3))], skeletons[:1].mean(1), p2d[None], np.zeros((1, 7)))
    assert np.isnan(j[0, 5]).all() and c[0, 5] == 0  # not parked at the box centre


def test_bone_fit_leaves_unplaced_joints_and_moves_unsure_ones(skeletons):
    x = skeletons[:1].copy()
    lengths = np.linalg.norm(x[0, [c for _, c in BONES]] - x[0, [p for p, _ in BONES]], axis=1)
    x[0, 5] = np.nan  # unplaced wrist
    x[0, 4] += np.array([0.1, 0.0, 0.0])  # an elbow 10 cm off, with no confidence
    conf = np.full((1, 15), 0.9)
    conf[0, 4] = 0.0
    mob = PoseEstimator(PoseConfig(), Rig("r", "basketball", (), ()), None).mobility(conf)
    out = fit_bone_lengths(x, lengths[None], mob, iters=5)
    assert np.isnan(out[0, 5]).all() and np.isfinite(np.delete(out[0], 5, 0)).all()
    np.testing.assert_allclose(out[0, 3], skeletons[0, 3], atol=1e-3)  # the sure shoulder stayed
    upper = np.linalg.norm(out[0, 4] - out[0, 3])
    assert abs(upper - lengths[3]) < 1e-3


def test_a_points_checkpoint_on_a_rig_without_lidar_is_refused(rig, tmp_path):
    PoseModel(NetConfig(**_TINY, mode="points", heat_skip=False)).save(tmp_path / "pts.pt")
    camera_rig = Rig("cams", rig.court, (), rig.cameras)
    with pytest.raises(ConfigError, match="pts.pt.*no LiDAR"):
        make_pose_estimator(PoseConfig(), camera_rig, checkpoint=tmp_path / "pts.pt")
    PoseModel(NetConfig(**_TINY)).save(tmp_path / "both.pt")
    with pytest.raises(ConfigError, match="both.pt.*not 'points'"):
        make_pose_estimator(PoseConfig(points_checkpoint=str(tmp_path / "both.pt")), rig, variant="triangulation")


def test_a_heatmaps_model_takes_the_players_without_points(rig, skeletons, project_all, tmp_path):
    seen, pts = np.array([1, 1, 0], bool), np.array([1, 0, 1], bool)
    r, s = route_players("both", seen, pts, points_model=False, images_model=True)
    assert r.tolist() == [ROUTE_MAIN, ROUTE_IMAGES, ROUTE_NONE] and s.tolist() == [E, IM, N]
    frame, tracks = _scene(rig, skeletons, project_all)
    frame = dataclasses.replace(frame, clouds={})  # no LiDAR this frame: every player has 2D only
    PoseModel(NetConfig(**_TINY)).save(tmp_path / "both.pt")
    PoseModel(NetConfig(**_TINY, mode="heatmaps")).save(tmp_path / "heat.pt")
    cfg = PoseConfig(heatmaps_checkpoint=str(tmp_path / "heat.pt"), points_checkpoint="")
    est = make_pose_estimator(cfg, rig, checkpoint=tmp_path / "both.pt")
    assert est.images_model is not None and est.images_model.cfg.mode == "heatmaps"
    poses = est.step(frame, tracks)
    for tid in (10, 11, 12):
        assert poses.poses[tid].state in (PoseState.IMAGES_ONLY, PoseState.IMPLAUSIBLE)
        assert np.linalg.norm(poses.poses[tid].joints - skeletons[tid - 10], axis=1).mean() < 0.3
    with pytest.raises(ConfigError, match="not 'heatmaps'"):
        make_pose_estimator(PoseConfig(heatmaps_checkpoint=str(tmp_path / "both.pt")), rig,
                            checkpoint=tmp_path / "both.pt")
