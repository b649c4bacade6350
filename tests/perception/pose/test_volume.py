import numpy as np

from perception.pose.volume import crop_points, cube_centre, occupancy, voxel_centres


def test_occupancy_marks_the_nearest_voxel_centre():
    centre = np.array([1.0, 2.0, 1.0])
    grid = voxel_centres(centre, 2.0, 8)
    pts = np.stack([grid[1, 2, 3] + 0.01, grid[7, 7, 7], centre + 5.0])  # the last is outside the cube
    occ = occupancy(pts, centre, 2.0, 8)
    assert occ.sum() == 2 and occ[1, 2, 3] == 1 and occ[7, 7, 7] == 1


def test_crop_keeps_the_player_and_drops_floor_and_neighbours():
    rng = np.random.default_rng(0)
    body = rng.uniform([-0.2, -0.2, 0.1], [0.2, 0.2, 1.8], (300, 3))
    floor = np.c_[rng.uniform(-3, 3, (500, 2)), np.zeros(500)]
    other = body + np.array([2.0, 0.0, 0.0])
    cloud = np.concatenate([body, floor, other])
    box = np.array([0.0, 0.0, 0.95, 0.5, 0.5, 1.9, 0.3])
    pts = crop_points(cloud, box, margin_m=0.1)
    assert len(pts) == 300
    np.testing.assert_allclose(cube_centre(pts), 0.5 * (body.min(0) + body.max(0)), atol=1e-6)
    assert np.allclose(cube_centre(np.zeros((0, 3)), box), box[:3])


def test_crop_prefilter_keeps_exactly_the_rotated_footprint_in_order():
    """The square prefilter changes nothing: the same points, in the cloud's order, as the rotated test alone."""
    rng = np.random.default_rng(3)
    cloud = np.c_[rng.uniform(-3, 3, (20000, 2)), rng.uniform(0, 2.5, 20000)].astype(np.float32)
    for yaw in (0.0, 0.7, 2.4):
        box = np.array([0.3, -0.4, 0.95, 0.9, 0.5, 1.9, yaw])
        c, s = np.cos(yaw), np.sin(yaw)
        dx, dy = cloud[:, 0] - 0.3, cloud[:, 1] - (-0.4)
        u, v = dx * c + dy * s, -dx * s + dy * c
        ref = cloud[(np.abs(u) <= 0.45 + 0.2) & (np.abs(v) <= 0.25 + 0.2) & (cloud[:, 2] > 0.08)
                    & (cloud[:, 2] < 0.95 + 0.95 + 0.4)]
        got = crop_points(cloud, box, margin_m=0.2, floor_clear_m=0.08, max_points=100000)
        assert len(ref) > 100 and np.array_equal(got, ref)


def test_cloud_crops_equal_crop_points_on_the_whole_cloud():
    import pytest

    from perception.pose import kernels
    from perception.pose.volume import CloudCrops

    if not kernels.HAVE_NUMBA:
        pytest.skip("numba is not installed")
    rng = np.random.default_rng(4)
    cloud = np.c_[rng.uniform(-20, 20, (30000, 2)), rng.uniform(0, 2.5, 30000), rng.random(30000)].astype(np.float32)
    cloud[:500, 2] = 0.08  # on the floor height exactly: left out by both
    crops = CloudCrops(cloud, floor_clear_m=0.08, cell_m=1.0)
    boxes = [np.r_[rng.uniform(-21, 21, 2), 0.9, rng.uniform(0.3, 1.2, 2), 1.8, rng.uniform(-3, 3)] for _ in range(40)]
    boxes.append(np.array([3.0, -2.0, 0.9, 0.6, 0.5, 1.8, 0.3]))
    for box in boxes:
        for max_points in (1024, 20):
            ref = crop_points(cloud, box, 0.2, 0.08, max_points)
            np.testing.assert_array_equal(crops.crop(box, 0.2, max_points), ref)
    assert CloudCrops(np.zeros((0, 3), np.float32), 0.08).crop(boxes[0]).shape == (0, 3)
