"""The camera render: z-buffer, id buffer, silhouettes, visibility."""

from __future__ import annotations

import numpy as np

from perception.geometry.camera import Camera, look_at_rotation
from perception.geometry.courts import get_court
from perception.sim.lidar import BodyVolumes
from perception.sim.render import CameraRenderer
from perception.sim.scene import FloorTexture, build_furniture, venue_for
from perception.types import POINT_LABEL_FLOOR


def _camera(eye, target, w=320, h=240, f=300.0) -> Camera:
    R = look_at_rotation(np.asarray(eye, float), np.asarray(target, float))
    K = np.array([[f, 0, (w - 1) / 2], [0, f, (h - 1) / 2], [0, 0, 1]])
    return Camera("c", K, R, -R @ np.asarray(eye, float), w, h)


def _renderer(cam: Camera) -> CameraRenderer:
    court = get_court("basketball")
    venue = venue_for(court)
    return CameraRenderer(
        cam, venue, FloorTexture(court, venue, max_pixels=1024), build_furniture(court), seed=1
    )


def test_every_visible_ground_truth_joint_projects_inside_its_players_silhouette(short_game):
    """Joints not hidden by anything nearer fall on their player's pixels (within one pixel), wherever
    the limbs are at least a pixel wide."""
    sim, frames = short_game
    checked = 0
    for _frame, gt, renders in frames:
        for cam in sim.rig.cameras:
            res = renders[cam.camera_id]
            uv, z = cam.project(gt.joints.reshape(-1, 3), return_depth=True)
            uv = uv.reshape(len(gt.player_ids), 15, 2)
            dist = np.linalg.norm(gt.joints - cam.center, axis=2)
            for k, pid in enumerate(gt.player_ids):
                for j in range(15):
                    u, v = uv[k, j]
                    if (
                        not (1 <= u < cam.width - 1 and 1 <= v < cam.height - 1)
                        or z.reshape(-1, 15)[k, j] <= 0
                    ):
                        continue
                    if cam.fx * 0.04 / dist[k, j] < 1.0:
                        continue  # the thinnest limbs (~4 cm) are under a pixel wide here: not resolved
                    ui, vi = int(round(u)), int(round(v))
                    win_ids = res.ids[vi - 1 : vi + 2, ui - 1 : ui + 2]
                    win_depth = res.depth[vi - 1 : vi + 2, ui - 1 : ui + 2]
                    # visible = nothing else nearer than the joint covers the joint's pixel
                    if win_ids[1, 1] != pid and win_depth[1, 1] < dist[k, j]:
                        continue
                    assert np.any(win_ids == pid), (cam.camera_id, int(pid), j)
                    checked += 1
    assert checked > 300, checked


def test_visibility_boxes_and_id_buffer_agree(short_game):
    sim, frames = short_game
    _frame, gt, renders = frames[-1]
    for cam in sim.rig.cameras:
        res = renders[cam.camera_id]
        vis = gt.visibility[cam.camera_id]
        boxes = gt.boxes2d[cam.camera_id]
        assert vis.shape == (len(gt.player_ids),) and boxes.shape == (len(gt.player_ids), 4)
        assert np.all((vis >= 0) & (vis <= 1))
        for k, pid in enumerate(gt.player_ids):
            seen = int((res.ids == pid).sum())
            if np.isnan(boxes[k, 0]):
                assert seen == 0 and vis[k] == 0
                continue
            x0, y0, x1, y1 = boxes[k].astype(int)
            ys, xs = np.nonzero(res.ids == pid)
            if seen:  # every visible pixel lies in the (full-silhouette) box
                assert xs.min() >= x0 and xs.max() < x1 and ys.min() >= y0 and ys.max() < y1
            i = int(np.nonzero(res.player_ids == pid)[0][0])
            assert abs(vis[k] - seen / res.silhouette_px[i]) < 1e-9


def test_capsule_depth_is_analytic_and_nearer_body_hides_farther():
    cam = _camera([0.0, -8.0, 1.0], [0.0, 0.0, 1.0])
    rend = _renderer(cam)
    # a vertical capsule 8 m in front of the camera, and one behind it at 10 m
    bodies = BodyVolumes(
        np.array([[0.0, 0.0, 0.5], [0.0, 2.0, 0.5]]),
        np.array([[0.0, 0.0, 1.5], [0.0, 2.0, 1.5]]),
        np.array([0.3, 0.3]),
        np.array([1, 2], np.int64),
        np.array([[0, 0, 255], [255, 0, 0]], np.uint8),
    )
    res = rend.render(bodies, 0, add_noise=False)
    u, v = cam.project(np.array([[0.0, 0.0, 1.0]]))[0]
    ui, vi = int(round(u)), int(round(v))
    assert res.ids[vi, ui] == 1
    ray = rend.rays[vi, ui]
    expected = (8.0 - 0.3) / ray[1]  # the capsule's front at y = -0.3, along that pixel's ray
    assert abs(res.depth[vi, ui] - expected) < 0.02
    assert res.visibility[1] < 0.05  # player 2 stands right behind player 1
    assert res.visibility[0] == 1.0
    assert res.image[vi, ui, 2] > 100 and res.image[vi, ui, 0] < 60  # red (BGR) body colour
    # the floor below
    assert res.ids[cam.height - 2, cam.width // 2] == POINT_LABEL_FLOOR


def test_render_is_deterministic_and_noise_varies_by_frame(make_crowd):
    cam = _camera([0.0, -10.0, 2.0], [0.0, 0.0, 1.0])
    bodies = make_crowd([(0.0, 0.0), (1.0, 1.0)])
    a = _renderer(cam).render(bodies, 3)
    b = _renderer(cam).render(bodies, 3)
    np.testing.assert_array_equal(a.image, b.image)
    c = _renderer(cam).render(bodies, 4)
    assert not np.array_equal(a.image, c.image)
    np.testing.assert_array_equal(a.ids, c.ids)
