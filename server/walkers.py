"""Simulated walkers: a tiny, self-contained simulated game for the stream when ``perception.sim`` is absent.

Players move on the court with an Ornstein-Uhlenbeck velocity (mean speed ~2 m/s, reflected at the
lines), face where they run, and carry a body-15 skeleton posed from a standing template with a simple
gait swing. Everything is simulated and deterministic for a seed; it exists so the server, its tests and
its benches run without the simulator (``perception.sim``), which is the real source of simulated games.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from perception.geometry.courts import Court, get_court
from perception.skeleton import J

__all__ = ["SimulatedWalkers", "WalkerProfile", "standing_skeleton"]


@dataclass(frozen=True)
class WalkerProfile:
    """Roster entry of a simulated walker (the fields the wire's PlayerProfile carries)."""

    player_id: int
    team: int
    number: int
    height_m: float
    build: float
    kit_bgr: tuple[int, int, int]
    shorts_bgr: tuple[int, int, int]
    skin_bgr: tuple[int, int, int] = (120, 150, 200)
    hair_bgr: tuple[int, int, int] = (30, 30, 30)
    shoe_bgr: tuple[int, int, int] = (240, 240, 240)
    name: str = ""


def standing_skeleton(height_m: float) -> np.ndarray:
    """Body-15 joints (15, 3) of a person standing at the origin facing +x, metres."""
    h = height_m / 1.8
    j = np.zeros((15, 3))
    j[J["neck"]] = (0, 0, 1.50)
    j[J["nose"]] = (0.08, 0, 1.66)
    j[J["mid_hip"]] = (0, 0, 0.95)
    for side, y in (("l", 0.19), ("r", -0.19)):
        j[J[f"{side}_shoulder"]] = (0, y, 1.45)
        j[J[f"{side}_elbow"]] = (0, y * 1.1, 1.15)
        j[J[f"{side}_wrist"]] = (0.03, y * 1.1, 0.88)
    for side, y in (("l", 0.10), ("r", -0.10)):
        j[J[f"{side}_hip"]] = (0, y, 0.95)
        j[J[f"{side}_knee"]] = (0.02, y, 0.50)
        j[J[f"{side}_ankle"]] = (0, y, 0.08)
    return j * h


class SimulatedWalkers:
    """A simulated game: ``state(dt)`` advances and returns positions, velocities, headings and joints."""

    def __init__(self, players: int = 10, *, court: str = "basketball", seed: int = 1, rate_hz: float = 10.0):
        self.court: Court = get_court(court)
        self.rng = np.random.default_rng(seed)
        self.rate_hz = rate_hz
        n = int(players)
        self.ids = np.arange(1, n + 1, dtype=np.int64)
        teams = np.array([i % 2 for i in range(n)])
        heights = self.rng.uniform(1.75, 2.10, n)
        kits = ((40, 40, 200), (200, 120, 30))
        self.profiles = {int(pid): WalkerProfile(int(pid), int(teams[i]), int(4 + i // 2), float(heights[i]),
                                                 float(self.rng.uniform(0.9, 1.15)), kits[teams[i]], kits[teams[i]])
                         for i, pid in enumerate(self.ids)}
        self.xy = np.stack([self.rng.uniform(-self.court.half_length + 1, self.court.half_length - 1, n),
                            self.rng.uniform(-self.court.half_width + 1, self.court.half_width - 1, n)], axis=1)
        self.v = self.rng.normal(0, 1.5, (n, 2))
        self.heading = np.arctan2(self.v[:, 1], self.v[:, 0])
        self.phase = self.rng.uniform(0, 2 * np.pi, n)
        self.templates = np.stack([standing_skeleton(self.profiles[int(p)].height_m) for p in self.ids])

    def step(self, dt: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Advance by ``dt`` seconds.

        Returns:
            ids (P,), xy (P, 2), velocity (P, 2), joints (P, 15, 3) in the court frame.
        """
        theta, sigma = 0.5, 2.0
        self.v += -theta * self.v * dt + sigma * np.sqrt(dt) * self.rng.normal(size=self.v.shape)
        speed = np.linalg.norm(self.v, axis=1, keepdims=True)
        self.v *= np.minimum(1.0, 7.5 / np.maximum(speed, 1e-9))
        self.xy += self.v * dt
        lim = np.array([self.court.half_length - 0.5, self.court.half_width - 0.5])
        over = np.abs(self.xy) > lim
        self.v[over] *= -1
        self.xy = np.clip(self.xy, -lim, lim)
        speed = np.linalg.norm(self.v, axis=1)
        moving = speed > 0.3
        target = np.arctan2(self.v[:, 1], self.v[:, 0])
        turn = (target - self.heading + np.pi) % (2 * np.pi) - np.pi
        self.heading = np.where(moving, self.heading + np.clip(turn, -6 * dt, 6 * dt), self.heading)
        self.phase += dt * 2 * np.pi * np.clip(speed / 1.4, 0.0, 3.0)
        return self.ids.copy(), self.xy.copy(), self.v.copy(), self._joints(speed)

    def _joints(self, speed: np.ndarray) -> np.ndarray:
        out = self.templates.copy()
        swing = np.clip(speed / 4.0, 0, 1) * 0.35 * np.sin(self.phase)
        for k, sgn in (("l", 1.0), ("r", -1.0)):
            out[:, J[f"{k}_ankle"], 0] += sgn * swing
            out[:, J[f"{k}_knee"], 0] += sgn * swing * 0.5
            out[:, J[f"{k}_wrist"], 0] -= sgn * swing * 0.8
            out[:, J[f"{k}_elbow"], 0] -= sgn * swing * 0.4
        c, s = np.cos(self.heading), np.sin(self.heading)
        x, y = out[..., 0].copy(), out[..., 1].copy()
        out[..., 0] = c[:, None] * x - s[:, None] * y + self.xy[:, None, 0]
        out[..., 1] = s[:, None] * x + c[:, None] * y + self.xy[:, None, 1]
        return out
