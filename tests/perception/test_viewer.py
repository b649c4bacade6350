import json

import numpy as np

from perception.cli import main
from perception.geometry.camera import Camera, look_at_rotation
from perception.geometry.courts import get_court
from perception.io.images import read_image
from perception.io.sequence import SequenceWriter
from perception.types import Detections, GroundTruth, LidarNode, Rig, SensorFrame
from perception.viewer import _DET_COLOR, FrameView, draw_detections, id_color, render_frame


def _scene():
    cams = []
    for cid, eye in (("cam0", (-10.0, -12.0, 6.0)), ("cam1", (10.0, 12.0, 6.0))):
        eye = np.array(eye)
        R = look_at_rotation(eye, np.array([0.0, 0.0, 1.0]))
        K = np.array([[500.0, 0, 320], [0, 500.0, 240], [0, 0, 1]])
        cams.append(Camera(cid, K, R, -R @ eye, 640, 480))
    rig = Rig("view-test", "basketball", (LidarNode("n0", np.eye(3), np.array([0.0, 0.0, 4.0])),), tuple(cams))
    rng = np.random.default_rng(0)
    pts = np.c_[rng.uniform(-14, 14, (3000, 2)), np.full(3000, -4.0), np.zeros(3000)].astype(np.float32)
    images = {c.camera_id: np.full((480, 640, 3), 90, np.uint8) for c in cams}
    frame = SensorFrame(3, 1_000_000, {"n0": pts}, images, rig)
    joints = np.zeros((1, 15, 3))
    joints[0, :, :2] = [2.0, 1.0]
    joints[0, :, 2] = np.linspace(0.1, 1.7, 15)
    gt = GroundTruth(3, 1_000_000, np.array([5]), np.array([[2.0, 1.0, 0.9, 0.6, 0.5, 1.8, 0.3]]), joints,
                     np.array([True]), point_labels={"n0": np.full(3000, -1, np.int32)})
    return rig, frame, gt


def test_ground_truth_is_drawn_where_it_projects():
    rig, frame, gt = _scene()
    view = FrameView(frame, tile_width=640)
    view.draw_ground_truth(gt)
    img = view.image()
    col = np.array(id_color(5))
    for k, cam in enumerate(rig.cameras):
        uv, ok = view.project(k, gt.joints[0][[0, 7, 14]])  # three joints of the skeleton
        assert ok.all()
        for u, v in np.round(uv).astype(int):
            patch = img[v - 2:v + 3, u - 2:u + 3].reshape(-1, 3)
            assert np.any(np.all(np.abs(patch.astype(int) - col) < 40, axis=1)), (cam.camera_id, u, v)
    c = np.round(view.bev([[2.0, 1.0]])[0]).astype(int)
    foot = np.round(view.bev([[2.3, 1.0]])[0]).astype(int)  # on the footprint's edge (l/2 = 0.3, yaw 0.3)
    assert view.grid_w < c[0] < img.shape[1]
    assert np.any(np.all(np.abs(img[foot[1] - 4:foot[1] + 5, foot[0] - 4:foot[0] + 5].reshape(-1, 3).astype(int)
                                - col) < 40, axis=1))


def test_detections_hook_draws_boxes():
    rig, frame, _ = _scene()
    view = FrameView(frame)
    before = view.image().copy()
    det = Detections(3, 1_000_000, np.array([[-5.0, 2.0, 0.9, 0.6, 0.6, 1.8, 0.0]]), np.array([0.8]))
    draw_detections(view, det)
    changed = np.any(view.image() != before, axis=2)
    corner = np.round(view.bev([[-5.3, 2.3]])[0]).astype(int)
    assert changed[corner[1] - 2:corner[1] + 3, corner[0] - 2:corner[0] + 3].any()
    yellow = np.all(view.image() == np.array(_DET_COLOR), axis=2)
    assert yellow[:, :view.grid_w].any()  # projected into the camera tiles too


def test_render_frame_shape_and_labels():
    rig, frame, gt = _scene()
    img = render_frame(frame, gt, tile_width=320)
    view = FrameView(frame, tile_width=320)
    assert img.shape[1] == view.grid_w + view.bev_w and img.dtype == np.uint8
    court = get_court("basketball")
    assert court.half_length * 2 * view.bev_scale < view.bev_w


def test_view_command_on_our_format(tmp_path, capsys):
    rig, frame, gt = _scene()
    seq = tmp_path / "seq"
    with SequenceWriter(seq, rig) as w:
        w.write(frame, gt)
    out = tmp_path / "v.png"
    assert main(["view", str(seq), "--frame", "0", "--out", str(out), "--json"]) == 0
    res = json.loads(capsys.readouterr().out)
    assert res["players"] == 1 and read_image(out).shape == (res["height"], res["width"], 3)
    assert main(["view", str(seq), "--frame", "5", "--out", str(out)]) == 1
    assert "out of range" in capsys.readouterr().err


def test_view_command_on_the_paper_layout(basketball_sample, tmp_path, capsys):
    out = tmp_path / "bb.png"
    assert main(["view", str(basketball_sample), "--out", str(out), "--tile-width", "320", "--json"]) == 0
    res = json.loads(capsys.readouterr().out)
    assert res["format"] == "basketball" and res["players"] == 0
    img = read_image(out)
    assert img.shape == (res["height"], res["width"], 3) and img[:, :640].std() > 10


def _person_scene():
    """The test rig over a flat floor (z = 0) with one standing person: a 0.4 m wide column of points 0-1.8 m
    high at (2, 1)."""
    rig, _, gt = _scene()
    rng = np.random.default_rng(1)
    floor = np.c_[rng.uniform(-14, 14, (6000, 2)) * [1.0, 0.5], np.zeros(6000)]
    ang, r = rng.uniform(0, 2 * np.pi, 1500), 0.2 * np.sqrt(rng.uniform(0, 1, 1500))
    body = np.c_[2.0 + r * np.cos(ang), 1.0 + r * np.sin(ang), rng.uniform(0.05, 1.8, 1500)]
    pts = np.c_[np.r_[floor, body], np.zeros(7500)].astype(np.float32)
    images = {c.camera_id: np.full((480, 640, 3), 90, np.uint8) for c in rig.cameras}
    labels = {"n0": np.r_[np.full(6000, -1), np.full(1500, 5)].astype(np.int32)}
    gt = GroundTruth(3, 1_000_000, gt.player_ids, gt.boxes, gt.joints, gt.on_court, point_labels=labels)
    return rig, SensorFrame(3, 1_000_000, {"n0": pts}, images, rig), gt


def test_detections_flag_finds_the_one_person(tmp_path, capsys):
    rig, frame, gt = _person_scene()
    seq = tmp_path / "seq"
    with SequenceWriter(seq, rig) as w:
        w.write(frame, gt)
    assert main(["view", str(seq), "--out", str(tmp_path / "d.png"), "--detections", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["detections"] == 1


def test_poses_flag_on_the_paper_frame_reports_every_players_state(basketball_sample, tmp_path, capsys):
    out = tmp_path / "poses.png"
    assert main(["view", str(basketball_sample), "--poses", "--out", str(out), "--tile-width", "320", "--json"]) == 0
    res = json.loads(capsys.readouterr().out)
    states = res["pose_states"]
    assert sum(states.values()) == 10  # one pose per tracked player, each with a state
    assert states.get("ESTIMATED", 0) == 1  # the one player with 2D poses (the fast model)
    assert states.get("NOT_ESTIMATED", 0) + states.get("POINTS_ONLY", 0) + states.get("IMPLAUSIBLE", 0) >= 8
    assert read_image(out).shape == (res["height"], res["width"], 3)
    assert main(["view", str(basketball_sample), "--poses", "dance", "--out", str(out)]) == 1
