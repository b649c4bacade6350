"""Ray–capsule intersection and the fixed venue."""

from __future__ import annotations

import numpy as np

from perception.geometry.courts import get_court
from perception.sim.scene import (
    SURFACE_FLOOR,
    SURFACE_FURNITURE,
    SURFACE_WALL,
    build_furniture,
    cast_static,
    ray_capsule,
    ray_capsule_one,
    ray_capsule_pairs,
    venue_for,
)


def _seg_dist(p, a, b):
    ab = b - a
    s = np.clip(((p - a) @ ab) / (ab @ ab), 0, 1)
    return np.linalg.norm(p - (a + s[:, None] * ab), axis=1)


def _march(o, d, a, b, r, t_max=10.0, step=1e-4):
    """First distance along the ray at which the point is inside the capsule (brute force)."""
    ts = np.arange(0, t_max, step)
    inside = _seg_dist(o + ts[:, None] * d, a, b) <= r
    return ts[np.argmax(inside)] if inside.any() else np.inf


def test_ray_capsule_matches_brute_force_marching():
    rng = np.random.default_rng(1)
    o = np.zeros(3)
    checked = 0
    for _ in range(60):
        a = rng.uniform([2, -1, -1], [4, 1, 1])
        b = a + rng.normal(0, 0.4, 3)
        r = rng.uniform(0.03, 0.3)
        target = a + rng.uniform(0, 1) * (b - a) + rng.normal(0, r, 3)
        d = target / np.linalg.norm(target)
        t = ray_capsule(o, d[None], a[None], b[None], np.array([r]))[0]
        ref = _march(o, d, a, b, r, t_max=6.0)
        if np.isinf(ref):
            assert np.isinf(t)
        else:
            assert abs(t - ref) < 2e-3
            checked += 1
    assert checked > 20


def test_single_capsule_version_agrees_and_caps_are_hit():
    rng = np.random.default_rng(2)
    d = rng.normal(0, 0.12, size=(500, 3)) + np.array([1.0, 0, 0])
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    a, b, r = np.array([5.0, 0.2, -0.3]), np.array([5.5, -0.4, 0.6]), 0.35
    o = np.array([0.1, 0.0, 0.05])
    t1 = ray_capsule(o, d, np.tile(a, (500, 1)), np.tile(b, (500, 1)), np.full(500, r))
    t2 = ray_capsule_one(o, d, a, b, r)
    assert np.isfinite(t1).sum() > 50
    np.testing.assert_allclose(t1, t2, rtol=1e-9)
    # a ray along the axis hits the near cap at |a| - r
    axis = np.array([[1.0, 0.0, 0.0]])
    t = ray_capsule(np.zeros(3), axis, np.array([[3.0, 0, 0]]), np.array([[5.0, 0, 0]]), np.array([0.5]))
    assert abs(t[0] - 2.5) < 1e-9


def test_static_scene_floor_walls_and_posts():
    court = get_court("basketball")
    venue, furn = venue_for(court), build_furniture(court)
    o = np.array([0.0, 0.0, 2.0])
    d = np.array([[0.0, 0.0, -1.0], [0.0, 1.0, 0.0], [np.sqrt(0.5), 0.0, -np.sqrt(0.5)]])
    hits = cast_static(o, d, venue, furn)
    assert hits.surface[0] == SURFACE_FLOOR and abs(hits.t[0] - 2.0) < 1e-9
    assert hits.surface[1] == SURFACE_WALL and abs(hits.t[1] - venue.half_y) < 1e-9
    assert hits.surface[2] == SURFACE_FLOOR and abs(hits.t[2] - 2.0 * np.sqrt(2)) < 1e-9
    # looking at a backboard post from the court: the post (radius 0.12) is hit first
    post = court.posts[1]
    o2 = np.array([post[0] - 5.0, post[1], 1.0])
    h2 = cast_static(o2, np.array([[1.0, 0.0, 0.0]]), venue, furn)
    assert h2.surface[0] == SURFACE_FURNITURE and abs(h2.t[0] - (5.0 - post[4])) < 1e-6


def test_pairwise_kernel_agrees_with_the_reference():
    rng = np.random.default_rng(3)
    k = 20
    a = rng.uniform([3, -2, 0], [8, 2, 2], (k, 3))
    b = a + rng.normal(0, 0.5, (k, 3))
    b[0] = a[0]  # a sphere
    r = rng.uniform(0.02, 0.4, k)
    cap = rng.integers(0, k, 4000)
    target = a[cap] + rng.uniform(0, 1, (4000, 1)) * (b[cap] - a[cap]) + rng.normal(0, 0.3, (4000, 3))
    o = np.array([0.0, 0.3, 1.0])
    d = target - o
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    ref = ray_capsule(o, d, a[cap], b[cap], r[cap])
    got = ray_capsule_pairs(o, d, cap, a, b, r)
    assert np.isfinite(ref).sum() > 1000
    np.testing.assert_array_equal(np.isfinite(got), np.isfinite(ref))
    np.testing.assert_allclose(got[np.isfinite(ref)], ref[np.isfinite(ref)], rtol=1e-9, atol=1e-9)
