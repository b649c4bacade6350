"""Court and pitch definitions in the court frame (origin at the centre, x long axis, y across, z up)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["Court", "COURTS", "EDGE_INWARD", "get_court", "basketball_court", "football_pitch"]

# unit normals into the field from each boundary edge: 0 = -x end, 1 = +x end, 2 = -y side, 3 = +y side
EDGE_INWARD = np.array([[1.0, 0.0], [-1.0, 0.0], [0.0, 1.0], [0.0, -1.0]])


@dataclass(frozen=True)
class Court:
    """A playing surface: its size, painted lines and fixed furniture."""

    name: str
    length: float  # along x, metres
    width: float  # along y, metres
    lines: tuple[np.ndarray, ...]  # each (K, 2) polyline on the floor (z = 0)
    # furniture as vertical capsules / boxes: (x, y, z0, z1, radius) posts, and hoops as (x, y, z, radius)
    posts: tuple[tuple[float, float, float, float, float], ...] = ()
    hoops: tuple[tuple[float, float, float, float], ...] = ()
    line_width: float = 0.05

    @property
    def half_length(self) -> float:
        return self.length / 2

    @property
    def half_width(self) -> float:
        return self.width / 2

    def contains(self, xy: np.ndarray, margin: float = 0.0) -> np.ndarray:
        """Which (N, 2) points are inside the playing area grown by ``margin``."""
        xy = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
        return (np.abs(xy[:, 0]) <= self.half_length + margin) & (np.abs(xy[:, 1]) <= self.half_width + margin)

    def edge_distances(self, xy: np.ndarray) -> np.ndarray:
        """Signed distances (N, 4) of (N, 2) points to the four boundary edges (0 = -x end, 1 = +x end,
        2 = -y side, 3 = +y side), positive inside."""
        xy = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
        return np.stack([xy[:, 0] + self.half_length, self.half_length - xy[:, 0],
                         xy[:, 1] + self.half_width, self.half_width - xy[:, 1]], axis=1)

    def nearest_edge(self, xy: np.ndarray) -> np.ndarray:
        """Index of the nearest boundary edge for (N, 2) points (``edge_distances`` numbering)."""
        return np.argmin(self.edge_distances(xy), axis=1)


def _rect(hl: float, hw: float) -> np.ndarray:
    return np.array([[-hl, -hw], [hl, -hw], [hl, hw], [-hl, hw], [-hl, -hw]])


def _arc(cx: float, cy: float, r: float, a0: float, a1: float, n: int = 48) -> np.ndarray:
    a = np.linspace(a0, a1, n)
    return np.stack([cx + r * np.cos(a), cy + r * np.sin(a)], axis=1)


def basketball_court() -> Court:
    """FIBA court: 28 x 15 m, hoops 3.05 m high, 1.575 m from the baseline."""
    hl, hw = 14.0, 7.5
    lines = [_rect(hl, hw), np.array([[0.0, -hw], [0.0, hw]]), _arc(0, 0, 1.8, 0, 2 * np.pi)]
    hoops, posts = [], []
    for sgn in (-1.0, 1.0):
        hx = sgn * (hl - 1.575)
        # key (restricted area rectangle 5.8 x 4.9 m) and free-throw circle
        kx = sgn * (hl - 5.8)
        lines.append(np.array([[sgn * hl, -2.45], [kx, -2.45], [kx, 2.45], [sgn * hl, 2.45]]))
        lines.append(_arc(kx, 0, 1.8, 0, 2 * np.pi))
        # three-point line: 6.75 m arc, straight parts 0.9 m from the sidelines
        yline = hw - 0.9
        ang = np.arcsin(yline / 6.75)
        if sgn > 0:
            arc = _arc(hx, 0, 6.75, np.pi - ang, np.pi + ang)
        else:
            arc = _arc(hx, 0, 6.75, -ang, ang)
        xa = hx + sgn * -6.75 * np.cos(ang)
        lines.append(np.vstack([[sgn * hl, -yline], [xa, -yline]]))
        lines.append(arc)
        lines.append(np.vstack([[xa, yline], [sgn * hl, yline]]))
        hoops.append((hx, 0.0, 3.05, 0.225))
        # backboard support post 1 m behind the baseline
        posts.append((sgn * (hl + 1.0), 0.0, 0.0, 3.3, 0.12))
    return Court("basketball", 28.0, 15.0, tuple(lines), tuple(posts), tuple(hoops))


def football_pitch() -> Court:
    """Football pitch: 105 x 68 m, goals 7.32 m wide and 2.44 m high."""
    hl, hw = 52.5, 34.0
    lines = [_rect(hl, hw), np.array([[0.0, -hw], [0.0, hw]]), _arc(0, 0, 9.15, 0, 2 * np.pi)]
    posts = []
    for sgn in (-1.0, 1.0):
        bx = sgn * (hl - 16.5)
        lines.append(np.array([[sgn * hl, -20.16], [bx, -20.16], [bx, 20.16], [sgn * hl, 20.16]]))
        gx = sgn * (hl - 5.5)
        lines.append(np.array([[sgn * hl, -9.16], [gx, -9.16], [gx, 9.16], [sgn * hl, 9.16]]))
        for gy in (-3.66, 3.66):
            posts.append((sgn * hl, gy, 0.0, 2.44, 0.06))
    return Court("football", 105.0, 68.0, tuple(lines), tuple(posts), ())


COURTS = {"basketball": basketball_court, "football": football_pitch}


def get_court(name: str) -> Court:
    """A court by name ('basketball' or 'football')."""
    try:
        return COURTS[name]()
    except KeyError:
        raise KeyError(f"unknown court '{name}'; known: {', '.join(sorted(COURTS))}") from None
