"""The geometric detector on hand-built capsule scenes (see conftest.py)."""

from __future__ import annotations

import numpy as np
import pytest

from perception.detection import GeometricConfig, make_detector
from perception.errors import ConfigError, PipelineError
from perception.types import SensorFrame


def _match(det_xy: np.ndarray, truth: list[tuple[float, float]], tol: float = 0.25) -> int:
    """How many true positions have a distinct detection within ``tol``."""
    used, hits = set(), 0
    for p in truth:
        d = np.linalg.norm(det_xy - np.asarray(p), axis=1) if len(det_xy) else np.zeros(0)
        for j in np.argsort(d):
            if d[j] < tol and j not in used:
                used.add(j)
                hits += 1
                break
    return hits


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_two_players_in_contact_give_two_boxes(rig, court, scene, seed):
    sc = scene(seed).floor()
    sc.person(1.0, 1.0, heading=0.0).person(1.0, 1.55, heading=0.2)  # shoulder to shoulder (arms touching)
    det = make_detector("geometric", rig, court).step(sc.frame(rig))
    assert len(det) == 2
    assert _match(det.centers[:, :2], sc.people) == 2
    assert np.all(det.boxes[:, 5] > 1.6) and np.all(det.scores > 0.5)


@pytest.mark.parametrize("layout", [
    [(0.0, 0.0, 0.0), (0.0, 0.56, 0.0), (0.0, 1.12, 0.0)],  # three in a row, shoulders touching
    [(0.0, 0.0, 0.0), (0.0, 0.56, 0.0), (0.5, 0.28, np.pi)],  # a triangle
])
def test_three_players_in_contact_give_three_boxes(rig, court, scene, layout):
    sc = scene(1).floor()
    for x, y, hd in layout:
        sc.person(x, y, heading=hd)
    det = make_detector("geometric", rig, court).step(sc.frame(rig))
    assert len(det) == 3
    assert _match(det.centers[:, :2], sc.people) == 3


def test_spectators_outside_the_margin_give_no_box(rig, court, scene):
    sc = scene(2).floor(half=(18.0, 12.0))
    sc.person(3.0, 7.5 + 1.4)  # outside court + 1 m margin, inside the clustering pad
    sc.person(-4.0, -7.5 - 3.0)  # far outside
    sc.person(14.0 + 1.5, 2.0)  # behind a baseline
    sc.person(2.0, 7.2)  # a player inside the court near the sideline
    det = make_detector("geometric", rig, court).step(sc.frame(rig))
    assert len(det) == 1
    np.testing.assert_allclose(det.centers[0, :2], [2.0, 7.2], atol=0.2)


def test_posts_balls_and_bags_are_not_players(rig, court, scene):
    sc = scene(3).floor()
    sc.pole(15.0, 0.0, r=0.12)  # the court's own hoop post (known furniture)
    sc.pole(5.0, 6.0, r=0.1)  # an unknown pole inside the court
    sc.ball(2.0, -2.0).bag(-3.0, 3.0)
    sc.person(-6.0, -2.0)
    det = make_detector("geometric", rig, court).step(sc.frame(rig))
    assert len(det) == 1
    np.testing.assert_allclose(det.centers[0, :2], [-6.0, -2.0], atol=0.2)


def test_boxes_views_and_points(rig, court, scene):
    sc = scene(4).floor()
    sc.person(0.0, -2.0).person(0.0, 2.0).person(6.0, 0.0, height=2.05)
    cfg = GeometricConfig(keep_points=True, occlusion_measure="cover", occlusion_iou=0.5)
    det = make_detector("geometric", rig, court, cfg).step(sc.frame(rig, 7))
    assert det.frame_id == 7 and len(det) == 3
    assert det.camera_ids == ("c0", "c1")
    assert det.boxes2d.shape == (3, 2, 4) and det.valid2d.shape == (3, 2)
    assert len(det.points) == 3 and all(p.shape[1] == 4 for p in det.points)
    tall = int(np.argmin(np.linalg.norm(det.centers[:, :2] - [6.0, 0.0], axis=1)))
    assert det.boxes[tall, 5] == pytest.approx(2.05, abs=0.1)
    assert det.boxes[tall, 2] == pytest.approx(det.boxes[tall, 5] / 2, abs=0.05)  # stands on the floor
    # from camera c0 at y = -12 the player at y = +2 is straight behind the one at y = -2: hidden
    back = int(np.argmin(np.linalg.norm(det.centers[:, :2] - [0.0, 2.0], axis=1)))
    front = int(np.argmin(np.linalg.norm(det.centers[:, :2] - [0.0, -2.0], axis=1)))
    assert det.valid2d[front, 0] and not det.valid2d[back, 0]
    assert det.valid2d[back, 1] and not det.valid2d[front, 1]


def test_merged_court_frame_and_own_frame_clouds(rig, court, scene):
    sc = scene(5).floor()
    sc.person(-1.0, 0.5)
    frame = sc.frame(rig)
    merged = SensorFrame(1, 0, {"all": frame.merged_cloud()}, {}, rig, clouds_in_court_frame=True)
    det = make_detector("geometric", rig, court).step(merged)
    np.testing.assert_allclose(det.centers[:, :2], [[-1.0, 0.5]], atol=0.2)
    # a recording in its own frame (floor at z = -1.23, far from the court's origin): roi "auto"
    # keeps the whole cloud
    shifted = merged.clouds["all"].copy()
    shifted[:, :3] += np.array([40.0, -20.0, -1.23], np.float32)
    other = SensorFrame(2, 0, {"all": shifted}, {}, rig, clouds_in_court_frame=True)
    det = make_detector("geometric", rig, court).step(other)
    np.testing.assert_allclose(det.centers[:, :2], [[39.0, -19.5]], atol=0.2)


@pytest.mark.parametrize("bad", ["nan", "shape", "dtype"])
def test_a_corrupt_cloud_raises_the_typed_error(rig, court, scene, bad):
    frame = scene(6).floor(n=2000).person(0.0, 0.0).frame(rig)
    cloud = frame.clouds["n1"]
    if bad == "nan":
        cloud[5, 1] = np.nan
    elif bad == "shape":
        frame.clouds["n1"] = cloud[:, :2]
    else:
        frame.clouds["n1"] = np.array([["x"] * 4] * 3)
    with pytest.raises(PipelineError, match="node 'n1'") as info:
        make_detector("geometric", rig, court).step(frame)
    assert info.value.stage == "detection"


def test_empty_frames_and_unknown_detectors(rig, court):
    empty = SensorFrame(3, 5, {n.node_id: np.zeros((0, 4), np.float32) for n in rig.nodes}, {}, rig)
    det = make_detector("geometric", rig, court).step(empty)
    assert len(det) == 0 and det.boxes2d.shape == (0, 2, 4)
    with pytest.raises(ConfigError, match="unknown detector"):
        make_detector("magic", rig, court)
    with pytest.raises(PipelineError, match="roi"):
        make_detector("geometric", rig, court, GeometricConfig(roi="sky"))


def test_check_cloud_equals_the_frames_own_merge(rig, scene):
    from perception.detection import check_cloud

    frame = scene(7).floor(n=3000).person(2.0, -1.0).frame(rig)
    np.testing.assert_allclose(check_cloud(frame), frame.merged_cloud(), atol=1e-4)


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_a_crowded_pair_is_split_at_the_heads(rig, court, scene, seed):
    # 0.46 m apart, diagonal to the rig: their upper bodies give one density peak; the heads stay apart
    def frame():
        sc = scene(seed).floor()
        sc.person(2.0, 1.0, heading=0.3, height=1.95)
        sc.person(2.0 + 0.46 * np.cos(1.0), 1.0 + 0.46 * np.sin(1.0), heading=0.3, height=1.8)
        return sc, sc.frame(rig)

    sc, fr = frame()
    without = make_detector("geometric", rig, court).step(fr)  # the default: no head split
    assert len(without) == 1  # the case the head split is for
    sc, fr = frame()
    det = make_detector("geometric", rig, court, GeometricConfig(head_split=True)).step(fr)
    assert len(det) == 2
    assert _match(det.centers[:, :2], sc.people, tol=0.2) == 2
