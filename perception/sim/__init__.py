"""The rig simulator: motion sources, articulated bodies, LiDAR scan, camera render, a simulated
2D-pose detector and ground truth.

    from perception.sim import SimConfig, Simulator
    sim = Simulator(SimConfig(rig="basketball-4", players=10, seconds=5.0, seed=1))
    for frame, gt in sim.frames():
        ...
"""

from __future__ import annotations

__all__ = ["SimConfig", "Simulator"]


def __getattr__(name: str):
    # lazy, so that importing a sibling module (motion, bodies) does not pull in the whole simulator
    if name in ("SimConfig", "Simulator"):
        from perception.sim import simulator

        return getattr(simulator, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
