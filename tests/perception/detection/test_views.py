"""2D boxes of 3D detections and the occlusion validity flag."""

from __future__ import annotations

import numpy as np

from perception.detection.views import iou2d_matrix, project_boxes
from perception.geometry.camera import Camera, look_at_rotation


def _camera(eye=(0.0, -10.0, 1.5)):
    eye = np.array(eye)
    R = look_at_rotation(eye, np.array([0.0, 0.0, 1.0]))
    return Camera("c0", np.array([[500.0, 0, 320], [0, 500.0, 240], [0, 0, 1]]), R, -R @ eye, 640, 480)


def test_iou2d_matrix_hand_values():
    a = np.array([[0, 0, 2, 2]])
    b = np.array([[1, 1, 3, 3], [5, 5, 6, 6], [0, 0, 2, 2]])
    np.testing.assert_allclose(iou2d_matrix(a, b), [[1 / 7, 0.0, 1.0]])


def test_a_player_behind_another_is_flagged_invalid():
    cam = _camera()
    # box 0 in front (closer to the camera at y = -10), box 1 straight behind it, box 2 off to the side
    boxes = np.array([[0, -2, 0.9, 0.5, 0.4, 1.8, 0], [0, 0, 0.9, 0.5, 0.4, 1.8, 0], [4, 0, 0.9, 0.5, 0.4, 1.8, 0]])
    b2d, valid = project_boxes(boxes, (cam,), occlusion_iou=0.3)
    assert b2d.shape == (3, 1, 4) and valid.shape == (3, 1)
    assert valid[:, 0].tolist() == [True, False, True]
    # the 2D box of the centre box contains the projection of its centre
    uv = cam.project(boxes[:1, :3])[0]
    x0, y0, x1, y1 = b2d[0, 0]
    assert x0 < uv[0] < x1 and y0 < uv[1] < y1


def test_cover_measure_flags_a_small_far_box_mostly_hidden():
    cam = _camera(eye=(0.0, -12.0, 4.0))
    boxes = np.array([[0, -2, 0.95, 0.5, 0.4, 1.9, 0], [0, 2, 0.95, 0.5, 0.4, 1.9, 0]])
    _, by_iou = project_boxes(boxes, (cam,), occlusion_iou=0.3, measure="iou")
    _, by_cover = project_boxes(boxes, (cam,), occlusion_iou=0.5, measure="cover")
    assert by_iou[:, 0].tolist() == [True, True]  # IoU ~0.25 although more than half is hidden
    assert by_cover[:, 0].tolist() == [True, False]


def test_boxes_behind_the_camera_or_outside_the_image_are_invalid():
    cam = _camera()
    boxes = np.array([[0, -12, 0.9, 0.5, 0.4, 1.8, 0], [60, 0, 0.9, 0.5, 0.4, 1.8, 0]])
    _, valid = project_boxes(boxes, (cam,))
    assert not valid.any()
