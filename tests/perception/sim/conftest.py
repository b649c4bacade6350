"""Fixtures of the simulator tests: hand-built capsule people and one short simulated game."""

from __future__ import annotations

import numpy as np
import pytest

from perception.sim.lidar import BodyVolumes


def capsule_person(x: float, y: float, height: float = 1.9, heading: float = 0.0) -> tuple[np.ndarray, ...]:
    """A standing person of 10 capsules (torso, head, arms, legs) at (x, y): (a, b, radius)."""
    s = height / 1.8
    c, sn = np.cos(heading), np.sin(heading)

    def pt(f, lat, z):
        return np.array([x + c * f - sn * lat, y + sn * f + c * lat, z * s])

    segs = [
        (pt(0, 0, 0.95), pt(0, 0, 1.45), 0.16),
        (pt(0, 0, 1.58), pt(0, 0, 1.72), 0.11),
        (pt(0, 0.2, 1.42), pt(0, 0.24, 1.12), 0.05),
        (pt(0, 0.24, 1.12), pt(0.05, 0.26, 0.86), 0.04),
        (pt(0, -0.2, 1.42), pt(0, -0.24, 1.12), 0.05),
        (pt(0, -0.24, 1.12), pt(0.05, -0.26, 0.86), 0.04),
        (pt(0, 0.1, 0.92), pt(0.05, 0.11, 0.5), 0.075),
        (pt(0.05, 0.11, 0.5), pt(0, 0.11, 0.1), 0.055),
        (pt(0, -0.1, 0.92), pt(-0.05, -0.11, 0.5), 0.075),
        (pt(-0.05, -0.11, 0.5), pt(0, -0.11, 0.1), 0.055),
    ]
    return (np.array([q[0] for q in segs]), np.array([q[1] for q in segs]), np.array([q[2] for q in segs]))


def capsule_crowd(positions, first_id: int = 1) -> BodyVolumes:
    """BodyVolumes of capsule people at (x, y) positions, ids first_id, first_id + 1, ..."""
    A, B, R, owners = [], [], [], []
    for i, (x, y) in enumerate(positions):
        a, b, r = capsule_person(x, y)
        A.append(a)
        B.append(b)
        R.append(r)
        owners.append(np.full(len(r), first_id + i))
    r = np.concatenate(R)
    colours = np.tile(np.array([[40, 40, 200]], np.uint8), (len(r), 1))
    part = np.tile(np.arange(10), len(positions))
    return BodyVolumes(
        np.concatenate(A), np.concatenate(B), r, np.concatenate(owners).astype(np.int64), colours, part
    )


@pytest.fixture(scope="session")
def short_game():
    """One simulated game shared by the tests: 10 players, 4 nodes, 1.5 s (15 frames), image scale 0.25,
    with 4 spectators. Yields the simulator and a list of (frame, gt, renders) per frame."""
    from perception.sim import SimConfig, Simulator

    sim = Simulator(SimConfig(players=10, seconds=1.5, seed=5, image_scale=0.25, spectators=4))
    frames = []
    for frame, gt in sim.frames():
        frames.append((frame, gt, dict(sim.last_renders)))
    return sim, frames


@pytest.fixture(scope="session")
def make_crowd():
    """The ``capsule_crowd`` builder (test modules cannot import conftest under importlib mode)."""
    return capsule_crowd


@pytest.fixture
def mid_pose():
    """The middle frame of a generated clip of a kind, on a 1.9-m body at the origin (one seeded generator)."""
    from perception.sim.body_motion import bone_lengths, retarget
    from perception.sim.pose_generator import generate_clip

    rng = np.random.default_rng(1)
    bones = bone_lengths(1.9)

    def mid(kind: str) -> np.ndarray:
        c = generate_clip(kind, rng)
        f = len(c.dirs) // 2
        return retarget(c.dirs[f], float(c.lift[f]), bones, np.zeros(2), 0.0)

    return mid
