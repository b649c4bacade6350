import cv2
import numpy as np

from perception.geometry.camera import Camera, look_at_rotation


def _camera() -> Camera:
    R = look_at_rotation(np.array([-16.0, -10.0, 5.0]), np.array([0.0, 0.0, 1.0]))
    T = -R @ np.array([-16.0, -10.0, 5.0])
    K = np.array([[1204.6, 0, 1022.2], [0, 1204.8, 779.6], [0, 0, 1]])
    dist = np.array([-0.100031137, 0.0933050838, 0.000228575233, 9.0793382e-05, -0.0172521919])
    return Camera("c0", K, R, T, 2048, 1536, dist)


def test_projection_matches_opencv():
    cam = _camera()
    rng = np.random.default_rng(0)
    pts = np.c_[rng.uniform(-14, 14, 500), rng.uniform(-7.5, 7.5, 500), rng.uniform(0, 3, 500)]
    ours = cam.project(pts)
    rvec, _ = cv2.Rodrigues(cam.R)
    ref, _ = cv2.projectPoints(pts.reshape(-1, 1, 3), rvec, cam.T, cam.K, cam.dist)
    assert np.max(np.abs(ours - ref.reshape(-1, 2))) < 1e-6


def test_unproject_and_undistort_invert_projection():
    cam = _camera()
    rng = np.random.default_rng(1)
    pts = np.c_[rng.uniform(-10, 10, 200), rng.uniform(-5, 5, 200), np.zeros(200)]
    uv = cam.project(pts)
    back = cam.unproject_to_plane(uv, 0.0)
    assert np.max(np.abs(back - pts)) < 1e-6
    und = cam.undistort_pixels(uv)
    ref = cv2.undistortPoints(uv.reshape(-1, 1, 2), cam.K, cam.dist, P=cam.K).reshape(-1, 2)
    assert np.max(np.abs(und - ref)) < 1e-3


def test_camera_centre_and_depth():
    cam = _camera()
    assert np.allclose(cam.center, [-16.0, -10.0, 5.0])
    _, depth = cam.project(np.array([[0.0, 0.0, 1.0]]), return_depth=True)
    assert depth[0] > 0
