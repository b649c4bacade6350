import csv
import json

import numpy as np
import pytest

from perception.errors import CalibrationError, SensorFileError, TruncatedFileError
from perception.geometry.camera import look_at_rotation
from perception.io.basketball import MERGED_NODE, BasketballDataset, estimate_court_transform
from perception.io.dataset import open_dataset
from perception.io.pcd import write_pcd
from perception.io.ply import write_ply


# -- the real sample ---------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def sample(basketball_sample):
    return BasketballDataset(basketball_sample)


def test_sample_frame(sample, basketball_sample):
    assert open_dataset(basketball_sample).format == "basketball"
    assert len(sample) == 1 and sample.court_transform.method == "backboards"
    frame = sample.frame(0)
    assert sorted(frame.images) == ["camera_0", "camera_1", "camera_2", "camera_3"]
    assert all(img.shape == (1536, 2048, 3) for img in frame.images.values())
    with (basketball_sample / "images" / "camera_timecode.csv").open() as fh:
        row = list(csv.reader(fh))[1]
    assert frame.t_capture_us == int(np.median([int(v) for v in row[1:]])) // 1000
    assert frame.clouds_in_court_frame and list(frame.clouds) == [MERGED_NODE]
    assert sample.ground_truth(0) is None
    assert sample.point_counts(0) == {MERGED_NODE: len(frame.clouds[MERGED_NODE])}


def test_sample_is_in_the_court_frame(sample):
    pts = sample.frame(0).merged_cloud()
    floor = pts[np.abs(pts[:, 2]) < 0.1]
    assert len(floor) > 0.7 * len(pts)
    assert abs(np.median(floor[:, 2])) < 0.01 and sample.court_transform.floor_rms_m < 0.03
    # the court region lies around the origin, the long axis along x
    assert abs(np.median(floor[:, 0])) < 3 and abs(np.median(floor[:, 1])) < 3
    assert np.ptp(floor[:, 0]) > np.ptp(floor[:, 1])
    for cam in sample.rig.cameras:
        assert 0.5 < cam.center[2] < 5.0  # cameras stand above the floor
    persons = sample.person_points(0)
    assert sorted(persons) == [1, 2, 3]
    for pts in persons.values():
        assert pts[:, 2].min() < 0.12 and 1.55 < pts[:, 2].max() < 1.95  # feet on the floor, heads up


def test_sample_cameras_agree_with_the_world_calibration(sample):
    rng = np.random.default_rng(0)
    world = rng.uniform([0, -15, -1.2], [33, 0, 1.0], (50, 3))
    court = sample.court_transform.apply(world)
    for wc, cc in zip(sample.world_cameras, sample.rig.cameras, strict=True):
        np.testing.assert_allclose(cc.project(court), wc.project(world), atol=1e-3)


def test_sample_person_points_land_on_the_2d_pose(sample):
    frame = sample.frame(0)
    pts = sample.person_points(0)[1]
    for cam in sample.rig.cameras:
        pose = frame.pose2d[cam.camera_id][list(frame.pose2d_ids[cam.camera_id]).index(1)]
        uv = cam.project(pts[:, :3])
        lo, hi = pose[:, :2].min(axis=0), pose[:, :2].max(axis=0)
        margin = 0.25 * (hi - lo).max()
        centre = np.median(uv, axis=0)
        assert np.all(centre > lo - margin) and np.all(centre < hi + margin), cam.camera_id
        inside = np.all((uv > lo - margin) & (uv < hi + margin), axis=1).mean()
        assert inside > 0.8, cam.camera_id


# -- a generated layout with a known transform -------------------------------------------------------
def _rot(yaw, tilt):
    c, s = np.cos(yaw), np.sin(yaw)
    rz = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])
    ct, st = np.cos(tilt), np.sin(tilt)
    rx = np.array([[1, 0, 0], [0, ct, -st], [0, st, ct]])
    return rz @ rx


def _make_layout(root, rng, yaw=0.2, tilt=0.02, origin=(16.0, -7.5, -1.23)):
    """A court (floor 30 x 16 m, two 1.8 m backboards at x = +-12.8) in a world frame
    p_world = M @ p_court + origin."""
    M = _rot(yaw, tilt)
    o = np.array(origin)
    floor = np.c_[rng.uniform(-15, 15, 6000), rng.uniform(-8, 8, 6000), rng.normal(0, 0.01, 6000)]
    boards = []
    for sgn in (-1, 1):
        n = 300
        boards.append(np.c_[sgn * (12.8 + rng.uniform(0, 0.05, n)), rng.uniform(-0.9, 0.9, n),
                            rng.uniform(2.9, 3.95, n)])
    person = np.c_[rng.normal(2.0, 0.15, 300), rng.normal(1.0, 0.15, 300), rng.uniform(0, 1.8, 300)]
    court_pts = np.concatenate([floor, *boards, person])
    world = court_pts @ M.T + o
    (root / "points_pcd_roi").mkdir(parents=True)
    write_pcd(root / "points_pcd_roi" / "000007.pcd", np.c_[world, rng.uniform(0, 1, len(world))], data="ascii")
    (root / "points_ped").mkdir()
    write_ply(root / "points_ped" / "000007_004.ply", person @ M.T + o, dtype="f8")
    calib = {}
    for i, eye in enumerate([(-16, -9, 3), (16, 9, 3)]):
        eye = np.array(eye, float)
        Rc = look_at_rotation(eye, np.zeros(3))
        Tc = -Rc @ eye
        Rw = Rc @ M.T
        Tw = Tc - Rw @ o
        calib[str(i)] = {"k": [[-0.1], [0.09], [-0.017]], "p": [[0.0002], [0.0001]], "R": Rw.tolist(),
                         "T": [[v] for v in Tw], "fx": 1200.0, "fy": 1201.0, "cx": 1024.0, "cy": 768.0}
    (root / "calibration.json").write_text(json.dumps(calib))
    (root / "images" / "camera").mkdir(parents=True)
    (root / "images" / "camera_timecode.csv").write_text(
        ",camera_0,camera_1\n7,1656236858901168309,1656236858901496950\n")
    for i in range(2):
        d = root / "pose_2d_ped" / f"camera_{i}"
        d.mkdir(parents=True)
        (d / "000007_004.json").write_text(json.dumps(rng.uniform(0, 1000, (15, 3)).tolist()))
    return M, o, court_pts


def test_generated_layout_transform_is_recovered(tmp_path):
    rng = np.random.default_rng(1)
    M, o, court_pts = _make_layout(tmp_path, rng)
    ds = open_dataset(tmp_path)
    assert ds.format == "basketball" and len(ds) == 1 and ds.court_transform.method == "backboards"
    A = ds.court_transform.A
    np.testing.assert_allclose(A @ M, np.eye(3), atol=5e-3)  # axes within ~0.3 degrees
    frame = ds.frame(0)
    assert frame.frame_id == 7 and frame.t_capture_us == 1656236858901332
    got = frame.merged_cloud()[:, :3]
    assert np.abs(got - court_pts).max() < 0.08
    assert sorted(frame.pose2d) == ["camera_0", "camera_1"] and frame.pose2d["camera_0"].shape == (1, 15, 3)
    np.testing.assert_array_equal(frame.pose2d_ids["camera_1"], [4])
    person = ds.person_points(0)[4]
    np.testing.assert_allclose(person[:, :3], court_pts[-300:], atol=0.08)
    assert frame.images == {}  # no image files: the frame still reads


def test_floor_only_cloud_uses_the_rectangle():
    rng = np.random.default_rng(2)
    floor = np.c_[rng.uniform(-14, 14, 5000), rng.uniform(-7.5, 7.5, 5000), np.full(5000, -1.0)] + [3, 4, 0]
    t = estimate_court_transform(floor)
    assert t.method == "floor-rectangle"
    court = t.apply(floor)
    assert np.abs(court[:, 2]).max() < 1e-3 and abs(court[:, 0].mean()) < 0.2 and np.ptp(court[:, 0]) > 27
    with pytest.raises(ValueError, match="100 points"):
        estimate_court_transform(floor[:10])


def test_generated_layout_bad_files(tmp_path):
    rng = np.random.default_rng(3)
    _make_layout(tmp_path, rng)
    calib = json.loads((tmp_path / "calibration.json").read_text())
    del calib["1"]["fx"]
    (tmp_path / "calibration.json").write_text(json.dumps(calib))
    with pytest.raises(CalibrationError, match="1.fx"):
        BasketballDataset(tmp_path)
    calib["1"]["fx"] = 1200.0
    calib["0"]["k"] = [[0.1]]
    (tmp_path / "calibration.json").write_text(json.dumps(calib))
    with pytest.raises(CalibrationError, match="0.k"):
        BasketballDataset(tmp_path)
    calib["0"]["k"] = [[-0.1], [0.09], [-0.017]]
    (tmp_path / "calibration.json").write_text(json.dumps(calib))
    ds = BasketballDataset(tmp_path)
    (tmp_path / "pose_2d_ped" / "camera_1" / "000007_004.json").write_text("[[1, 2, 3]]")
    with pytest.raises(SensorFileError, match="15 joints"):
        ds.frame(0)
    pcd = tmp_path / "points_pcd_roi" / "000007.pcd"
    pcd.write_bytes(pcd.read_bytes()[:-5000])
    with pytest.raises(TruncatedFileError, match="000007.pcd"):
        ds.frame(0)
    assert list(ds.iter_frames()) == [] and len(ds.errors) == 1
    (tmp_path / "images" / "camera_timecode.csv").write_text(",camera_0\n7,soon\n")
    with pytest.raises(SensorFileError, match="line 2"):
        BasketballDataset(tmp_path, court_transform=ds.court_transform)
