"""The compiled kernels agree with the numpy reference paths."""

from __future__ import annotations

import numpy as np
import pytest

from perception.geometry.courts import get_court
from perception.sim import kernels
from perception.sim.lidar import MidScanner, ScanConfig
from perception.sim.render import CameraRenderer
from perception.sim.rig import preset_rig
from perception.sim.scene import FloorTexture, build_furniture, cast_static, cast_static_numpy, venue_for

pytestmark = pytest.mark.skipif(
    not kernels.HAVE_NUMBA, reason="numba is not installed: only the numpy path runs"
)


def test_static_cast_agrees():
    court = get_court("basketball")
    venue, furn = venue_for(court), build_furniture(court)
    rng = np.random.default_rng(0)
    for o in (np.array([-17.0, -8.8, 2.0]), np.array([10.0, 0.5, 1.5])):
        d = rng.normal(size=(20_000, 3))
        d[:, 0] += 2.0 * np.sign(-o[0])  # mostly towards the hoop at that end
        d /= np.linalg.norm(d, axis=1, keepdims=True)
        a, b = cast_static(o, d, venue, furn), cast_static_numpy(o, d, venue, furn)
        np.testing.assert_array_equal(a.surface, b.surface)
        np.testing.assert_array_equal(a.index, b.index)
        np.testing.assert_allclose(a.t, b.t, rtol=1e-9)
        np.testing.assert_allclose(a.cos_incidence, b.cos_incidence, atol=1e-9)
        assert (a.surface == 4).sum() > 0  # some furniture was hit


def test_lidar_scan_agrees(make_crowd, monkeypatch):
    rig = preset_rig("basketball-4")
    court = get_court("basketball")
    bodies = make_crowd([(0.0, 0.0), (0.5, 0.4), (6.0, -2.0), (-9.0, 4.0)])
    fast = MidScanner(rig.nodes, court, ScanConfig(), seed=2).scan(1, bodies)
    monkeypatch.setattr(kernels, "HAVE_NUMBA", False)
    slow = MidScanner(rig.nodes, court, ScanConfig(), seed=2).scan(1, bodies)
    for node in rig.nodes:
        np.testing.assert_array_equal(fast[1][node.node_id], slow[1][node.node_id])
        np.testing.assert_allclose(fast[0][node.node_id], slow[0][node.node_id], atol=1e-4)


def test_render_agrees(make_crowd, monkeypatch):
    court = get_court("basketball")
    venue = venue_for(court)
    floor, furn = FloorTexture(court, venue, max_pixels=1024), build_furniture(court)
    cam = preset_rig("basketball-4").cameras[1].scaled(0.2)
    bodies = make_crowd([(0.0, 0.0), (0.5, 0.4), (6.0, -2.0), (12.0, 6.0), (3.0, 3.0)])
    fast = CameraRenderer(cam, venue, floor, furn, seed=1).render(bodies, 2, {1: 7, 2: 23}, 0)
    monkeypatch.setattr(kernels, "HAVE_NUMBA", False)
    slow = CameraRenderer(cam, venue, floor, furn, seed=1).render(bodies, 2, {1: 7, 2: 23}, 0)
    np.testing.assert_array_equal(fast.ids, slow.ids)
    np.testing.assert_allclose(fast.depth, slow.depth, rtol=1e-5)
    np.testing.assert_array_equal(fast.silhouette_px, slow.silhouette_px)
    np.testing.assert_allclose(fast.visibility, slow.visibility)
    np.testing.assert_array_equal(fast.boxes2d, slow.boxes2d)
    assert np.abs(fast.image.astype(int) - slow.image.astype(int)).max() <= 1
    assert (fast.ids > 0).sum() > 100


def test_rosette_directions_compiled_are_the_numpy_floats(monkeypatch):
    rig = preset_rig("basketball-4")
    scanner = MidScanner(rig.nodes, get_court("basketball"), ScanConfig(), seed=3)
    node = rig.nodes[1]
    compiled = scanner._directions(node, 4321)
    monkeypatch.setattr(kernels, "HAVE_NUMBA", False)
    reference = scanner._directions(node, 4321)
    assert compiled.shape == (node.units * scanner.per_frame, 3)
    np.testing.assert_array_equal(compiled, reference)
