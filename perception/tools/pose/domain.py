"""The shifted target domain of the unsupervised adaptation experiment (simulated).

Source domain: the simulator's defaults (``basketball-4`` rig, LiDAR noise 0.02 m, the ``shelf`` 2D-pose
noise model). Target domain: another rig layout (four nodes on the sidelines, 3.5 m high, instead of the
corners at 2 m), twice the LiDAR range noise (0.04 m) and the ``heavy`` 2D-detector noise model.

    path = write_shifted_rig("/tmp/pose/shifted.yaml")
    SimConfig(rig=str(path), lidar_noise_m=TARGET_LIDAR_NOISE_M, pose2d_noise=TARGET_POSE2D_NOISE, ...)
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from perception.types import Rig

__all__ = ["shifted_rig", "write_shifted_rig", "TARGET_LIDAR_NOISE_M", "TARGET_POSE2D_NOISE"]

TARGET_LIDAR_NOISE_M = 0.04
TARGET_POSE2D_NOISE = "heavy"


def shifted_rig() -> Rig:
    """The target-domain rig ``basketball-4-sidelines`` (full-resolution cameras)."""
    from perception.sim.rig import NodeMount, _aim_over, make_rig

    mounts = []
    for i, (x, y) in enumerate([(-7.0, -9.8), (7.0, -9.8), (7.0, 9.8), (-7.0, 9.8)]):
        pos = np.array([x, y, 3.5])
        mounts.append(NodeMount(f"node{i}", tuple(pos), _aim_over(pos, 14.0, 7.5, z=0.5)))
    return make_rig("basketball-4-sidelines", "basketball", mounts)


def write_shifted_rig(path: str | Path) -> Path:
    """Write the target-domain rig as a rig file (YAML) usable as ``SimConfig.rig`` / ``--rig``."""
    from perception.io.rigfile import write_rig

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    write_rig(path, shifted_rig())
    return path
