"""The simulated Livox Mid-100 scan."""

from __future__ import annotations

import numpy as np

from perception.geometry.courts import get_court
from perception.sim.lidar import MidScanner, ScanConfig, rosette_directions
from perception.sim.rig import MID40_FOV_DEG, preset_rig
from perception.types import POINT_LABEL_FLOOR


def _body_distance(p: np.ndarray, bodies, pid: int) -> np.ndarray:
    """Distance of points (N, 3) to the surface of player pid's nearest capsule."""
    m = bodies.owner == pid
    best = np.full(len(p), np.inf)
    for a, b, r in zip(bodies.a[m], bodies.b[m], bodies.radius[m], strict=True):
        ab = b - a
        s = np.clip(((p - a) @ ab) / max(ab @ ab, 1e-12), 0, 1)
        dist = np.abs(np.linalg.norm(p - (a + s[:, None] * ab), axis=1) - r)
        best = np.minimum(best, dist)
    return best


def test_rosette_stays_inside_the_field_of_view_and_differs_per_theta0():
    d = rosette_directions(0, 10_000, 0.3)
    off_axis = np.degrees(np.arccos(np.clip(d[:, 0], -1, 1)))
    assert off_axis.max() <= MID40_FOV_DEG / 2 + 1e-6
    assert off_axis.max() > MID40_FOV_DEG / 2 - 0.5  # it reaches the edge
    assert not np.allclose(d, rosette_directions(0, 10_000, 1.3))
    assert not np.allclose(d, rosette_directions(10_000, 10_000, 0.3))  # the next frame scans elsewhere


def test_points_per_mid40_unit_per_frame_within_10_percent(make_crowd):
    rig = preset_rig("basketball-4")
    scanner = MidScanner(rig.nodes, get_court("basketball"), seed=3)
    bodies = make_crowd([(0.0, 0.0), (5.0, 2.0), (-6.0, -3.0)])
    for f in range(3):
        clouds, labels = scanner.scan(f, bodies)
        for node in rig.nodes:
            counts = scanner.unit_counts[node.node_id]
            assert len(counts) == 3
            for c in counts:
                assert abs(c - 10_000) <= 1_000, counts
            assert clouds[node.node_id].shape == (sum(counts), 4)
            assert clouds[node.node_id].dtype == np.float32
            assert labels[node.node_id].shape == (sum(counts),)


def test_player_points_lie_within_5cm_of_that_players_body(make_crowd):
    rig = preset_rig("basketball-4")
    scanner = MidScanner(rig.nodes, get_court("basketball"), ScanConfig(noise_m=0.02), seed=4)
    bodies = make_crowd([(0.0, 0.0), (0.6, 0.3), (4.0, -2.0), (-8.0, 3.0)])
    total = 0
    for f in range(2):
        clouds, labels = scanner.scan(f, bodies)
        for node in rig.nodes:
            pts = node.to_court(clouds[node.node_id])[:, :3].astype(np.float64)
            lab = labels[node.node_id]
            for pid in np.unique(bodies.owner):
                sel = lab == pid
                if sel.any():
                    assert _body_distance(pts[sel], bodies, int(pid)).max() <= 0.05
                    total += int(sel.sum())
            floor = lab == POINT_LABEL_FLOOR
            assert np.abs(pts[floor, 2]).max() <= 0.05 + 1e-3  # near-vertical rays: small z error
    assert total > 400


def test_noise_free_points_are_on_the_surfaces_and_scan_is_deterministic(make_crowd):
    rig = preset_rig("basketball-4")
    court = get_court("basketball")
    bodies = make_crowd([(1.0, 1.0), (-3.0, 2.0)])
    s1 = MidScanner(rig.nodes, court, ScanConfig(noise_m=0.0), seed=9)
    s2 = MidScanner(rig.nodes, court, ScanConfig(noise_m=0.0), seed=9)
    c1, l1 = s1.scan(5, bodies)
    c2, l2 = s2.scan(5, bodies)
    for node in rig.nodes:
        np.testing.assert_array_equal(c1[node.node_id], c2[node.node_id])
        np.testing.assert_array_equal(l1[node.node_id], l2[node.node_id])
        pts = node.to_court(c1[node.node_id])[:, :3].astype(np.float64)
        for pid in (1, 2):
            sel = l1[node.node_id] == pid
            if sel.any():
                assert _body_distance(pts[sel], bodies, pid).max() < 2e-3
        floor = l1[node.node_id] == POINT_LABEL_FLOOR
        assert np.abs(pts[floor, 2]).max() < 5e-3
        inten = c1[node.node_id][:, 3]
        assert inten.min() >= 0 and inten.max() <= 1
        assert 0.03 <= np.median(inten[floor]) <= 0.1  # the paper's floor: median 0.063
    other = MidScanner(rig.nodes, court, ScanConfig(noise_m=0.0), seed=10).scan(5, bodies)[0]
    assert not np.array_equal(other["node0"], c1["node0"])


def test_lidar_points_per_player_match_the_real_sample(short_game):
    """REFERENCES.md: players 5-25 m from the nodes carry 239-412 points per frame (four nodes merged)."""
    sim, frames = short_game
    counts = []
    for _frame, gt, _ in frames:
        labels = np.concatenate(list(gt.point_labels.values()))
        for k, pid in enumerate(gt.player_ids):
            dist = [np.hypot(*(gt.boxes[k, :2] - n.translation[:2])) for n in sim.rig.nodes]
            if min(dist) >= 5.0 and max(dist) <= 25.0:
                counts.append(int((labels == pid).sum()))
    assert len(counts) >= 20
    median = float(np.median(counts))
    assert 180 <= median <= 412, median
    assert np.percentile(counts, 90) >= 239  # the real range is reached, not just approached
