"""Small scenes for the pose tests: a preset rig and animated skeletons, no simulator run."""

from __future__ import annotations

import numpy as np
import pytest

from perception.sim.bodies import BodyAnimator, make_profiles
from perception.sim.motion import MotionState, PlayerInfo
from perception.sim.rig import preset_rig
from perception.types import Rig


@pytest.fixture(scope="session")
def rig() -> Rig:
    base = preset_rig("basketball-4")
    return Rig(base.name, base.court, base.nodes, tuple(c.scaled(0.25) for c in base.cameras), base.rate_hz)


@pytest.fixture(scope="session")
def skeletons() -> np.ndarray:
    """(3, 15, 3) ground-truth skeletons of three players standing and walking on the court."""
    players = [PlayerInfo(1, 0, 5), PlayerInfo(2, 1, 7), PlayerInfo(3, 0, 9)]
    profiles = make_profiles(players, 0)
    state = MotionState(0.0, np.array([1, 2, 3]), np.array([[0.0, 0.0], [3.0, 1.5], [-4.0, -2.0]]),
                        np.array([[1.5, 0.0], [0.0, 0.0], [0.0, 2.0]]), np.array([0.0, 1.0, 2.5]),
                        np.ones(3, bool), np.zeros(3, np.int64))
    anim = BodyAnimator(profiles, 0)
    joints = anim.step(state, 0.0)
    for _ in range(3):
        joints = anim.step(state, 0.1)
    return np.stack([joints[i] for i in (1, 2, 3)])


def _project_all(rig: Rig, joints: np.ndarray, conf: float = 0.9) -> np.ndarray:
    """Exact 2D poses (P, V, 15, 3) of skeletons (P, 15, 3) in every camera."""
    out = np.zeros((len(joints), len(rig.cameras), 15, 3), np.float32)
    for v, cam in enumerate(rig.cameras):
        for p, jt in enumerate(joints):
            out[p, v, :, :2] = cam.project(jt)
            out[p, v, :, 2] = conf
    return out


@pytest.fixture(scope="session")
def project_all():
    """``project_all(rig, joints, conf=0.9)`` -> exact 2D poses (P, V, 15, 3)."""
    return _project_all
