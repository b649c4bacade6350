"""Hand-built LiDAR scenes for the detection tests: points on the surfaces of upright capsule bodies.

A body is a few capsules (legs, two torso halves, arms) and a head sphere; surface points are kept when
they face at least one of the four nodes (back-face culling, no occlusion between bodies). The floor is
a slightly tilted, slightly uneven plane. Clouds are handed to the detector in each node's own sensor
frame, so the node transforms are exercised too.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pytest

from perception.geometry.camera import Camera, look_at_rotation
from perception.geometry.courts import get_court
from perception.types import LidarNode, Rig, SensorFrame

NODE_POS = np.array([[-15.5, -9.0, 4.0], [15.5, -9.0, 4.0], [15.5, 9.0, 4.0], [-15.5, 9.0, 4.0]])


def _rot_z(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])


def make_rig() -> Rig:
    nodes = tuple(LidarNode(f"n{i}", _rot_z(0.3 * i + 0.1), NODE_POS[i].copy()) for i in range(4))
    cams = []
    for i, eye in enumerate([np.array([0.0, -12.0, 4.0]), np.array([0.0, 12.0, 4.0])]):
        K = np.array([[400.0, 0, 320], [0, 400.0, 240], [0, 0, 1]])
        R = look_at_rotation(eye, np.array([0.0, 0.0, 1.0]))
        cams.append(Camera(f"c{i}", K, R, -R @ eye, 640, 480))
    return Rig("test-4", "basketball", nodes, tuple(cams))


def _cylinder(rng, a, b, r, n):
    a, b = np.asarray(a, float), np.asarray(b, float)
    ax = b - a
    ax_u = ax / np.linalg.norm(ax)
    tmp = np.array([1.0, 0, 0]) if abs(ax_u[0]) < 0.9 else np.array([0, 1.0, 0])
    e1 = np.cross(ax_u, tmp)
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(ax_u, e1)
    t = rng.random(n)
    phi = rng.random(n) * 2 * np.pi
    normal = np.cos(phi)[:, None] * e1 + np.sin(phi)[:, None] * e2
    return a + t[:, None] * ax + r * normal, normal


def _sphere(rng, c, r, n):
    u = rng.normal(size=(n, 3))
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    return np.asarray(c, float) + r * u, u


def body_surface(rng, x, y, heading=0.0, height=1.9, build=1.0, density=1.0, lift=0.0):
    """Surface points and normals of one upright body at (x, y) facing ``heading``."""
    f = np.array([np.cos(heading), np.sin(heading), 0.0])
    s = np.array([-np.sin(heading), np.cos(heading), 0.0])
    o = np.array([x, y, lift])
    H, b = height, build
    parts = []
    for side in (-1, 1):
        parts.append(_cylinder(rng, o + side * 0.1 * s + [0, 0, 0.05], o + side * 0.1 * s + [0, 0, 0.48 * H],
                               0.07 * b, int(90 * density)))
        parts.append(_cylinder(rng, o + side * 0.09 * s + [0, 0, 0.5 * H], o + side * 0.09 * s + [0, 0, 0.8 * H],
                               0.13 * b, int(120 * density)))
        parts.append(_cylinder(rng, o + side * 0.24 * b * s + [0, 0, 0.8 * H],
                               o + side * 0.26 * b * s + 0.05 * f + [0, 0, 0.46 * H], 0.045, int(40 * density)))
    parts.append(_sphere(rng, o + [0, 0, 0.93 * H], 0.1, int(80 * density)))
    pts = np.concatenate([p for p, _ in parts])
    nrm = np.concatenate([n for _, n in parts])
    return pts, nrm


def visible(pts, nrm):
    """Keep points facing at least one node; returns the points and the index of the node seeing each."""
    facing = np.einsum("nk,nmk->nm", nrm, NODE_POS[None, :, :] - pts[:, None, :]) > 0  # (N, 4)
    # the first node (in a per-point rotating order) that sees each point
    ok = facing.any(axis=1)
    node = np.argmax(facing, axis=1)
    return pts[ok], node[ok]


@dataclass
class Scene:
    """A scene under construction."""

    rng: np.random.Generator = field(default_factory=lambda: np.random.default_rng(0))
    points: list = field(default_factory=list)  # (N, 3) court-frame arrays
    nodes: list = field(default_factory=list)  # (N,) node index arrays
    people: list = field(default_factory=list)  # (x, y) of each person added

    def person(self, x, y, **kw):
        pts, nrm = body_surface(self.rng, x, y, **kw)
        pts, node = visible(pts, nrm)
        self.points.append(pts + self.rng.normal(scale=0.01, size=pts.shape))
        self.nodes.append(node)
        self.people.append((x, y))
        return self

    def pole(self, x, y, r=0.1, top=3.3):
        pts, nrm = _cylinder(self.rng, [x, y, 0.0], [x, y, top], r, 400)
        pts, node = visible(pts, nrm)
        self.points.append(pts)
        self.nodes.append(node)
        return self

    def ball(self, x, y, r=0.12):
        pts, nrm = _sphere(self.rng, [x, y, r], r, 120)
        pts, node = visible(pts, nrm)
        self.points.append(pts)
        self.nodes.append(node)
        return self

    def bag(self, x, y):
        g = self.rng.random((150, 3)) * [0.5, 0.3, 0.35] + [x - 0.25, y - 0.15, 0.0]
        self.points.append(g)
        self.nodes.append(self.rng.integers(0, 4, len(g)))
        return self

    def floor(self, n=20000, tilt=(0.008, -0.004), bump=0.015, half=(15.5, 9.0)):
        xy = (self.rng.random((n, 2)) * 2 - 1) * np.array(half)
        z = tilt[0] * xy[:, 0] + tilt[1] * xy[:, 1] + bump * np.sin(xy[:, 0] * 0.7) * np.cos(xy[:, 1] * 0.9)
        z = z + self.rng.normal(scale=0.01, size=n)
        self.points.append(np.c_[xy, z])
        self.nodes.append(self.rng.integers(0, 4, n))
        return self

    def frame(self, rig: Rig, frame_id: int = 0) -> SensorFrame:
        pts = np.concatenate(self.points) if self.points else np.zeros((0, 3))
        node = np.concatenate(self.nodes) if self.nodes else np.zeros(0, int)
        clouds = {}
        for i, nd in enumerate(rig.nodes):
            p = pts[node == i]
            local = (p - nd.translation) @ nd.rotation  # R^T (p - t)
            clouds[nd.node_id] = np.c_[local, np.full(len(p), 0.5)].astype(np.float32)
        return SensorFrame(frame_id, 1_700_000_000_000_000 + frame_id * 100_000, clouds, {}, rig)


@pytest.fixture
def rig() -> Rig:
    return make_rig()


@pytest.fixture
def court():
    return get_court("basketball")


@pytest.fixture
def scene():
    def make(seed: int = 0) -> Scene:
        return Scene(rng=np.random.default_rng(seed))
    return make
