"""3D boxes (centre, size, yaw) in the court frame: corners, BEV polygons, 3D IoU and the paper's DIoU.

A box is ``(cx, cy, cz, l, w, h, yaw)``: centre (cz is the centre height, not the bottom), length along
the box's own x axis, width along its y axis, height along z, yaw about +z from the court's x axis.

The paper's affinity (3D distance-IoU, mapped to [0, 1])::

    G = 0.5 * (IoU3D - rho^2(c_d, c_g) / rho^2(d, g) + 1)

with ``rho(c_d, c_g)`` the distance of the centres and ``rho(d, g)`` the distance of the two boxes'
farthest corners (the largest distance between a corner of one and a corner of the other).
"""

from __future__ import annotations

import numpy as np

__all__ = ["box_corners", "bev_polygon", "polygon_area", "convex_intersection_area", "iou3d",
           "diou3d", "iou3d_matrix", "diou3d_matrix"]


def bev_polygon(box: np.ndarray) -> np.ndarray:
    """The box's footprint, (4, 2) counter-clockwise."""
    cx, cy, _, length, w, _, yaw = np.asarray(box, dtype=np.float64)[:7]
    c, s = np.cos(yaw), np.sin(yaw)
    local = np.array([[length, w], [-length, w], [-length, -w], [length, -w]]) * 0.5
    local = local[[2, 3, 0, 1]]  # start bottom-left, counter-clockwise
    rot = np.array([[c, -s], [s, c]])
    return local @ rot.T + np.array([cx, cy])


def box_corners(box: np.ndarray) -> np.ndarray:
    """The 8 corners (8, 3): the bottom 4 (counter-clockwise) then the top 4."""
    b = np.asarray(box, dtype=np.float64)
    poly = bev_polygon(b)
    z0, z1 = b[2] - b[5] / 2, b[2] + b[5] / 2
    return np.concatenate([np.c_[poly, np.full(4, z0)], np.c_[poly, np.full(4, z1)]], axis=0)


def polygon_area(poly: np.ndarray) -> float:
    """Shoelace area of a simple polygon (K, 2)."""
    if len(poly) < 3:
        return 0.0
    x, y = poly[:, 0], poly[:, 1]
    return float(0.5 * abs(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1))))


def convex_intersection_area(a: np.ndarray, b: np.ndarray) -> float:
    """Area of the intersection of two convex counter-clockwise polygons (Sutherland-Hodgman)."""
    out = [tuple(p) for p in a]
    n = len(b)
    for i in range(n):
        if not out:
            return 0.0
        p1, p2 = b[i], b[(i + 1) % n]
        ex, ey = p2[0] - p1[0], p2[1] - p1[1]
        inp, out = out, []
        for j in range(len(inp)):
            cur, prev = inp[j], inp[j - 1]
            cur_in = ex * (cur[1] - p1[1]) - ey * (cur[0] - p1[0]) >= 0
            prev_in = ex * (prev[1] - p1[1]) - ey * (prev[0] - p1[0]) >= 0
            if cur_in != prev_in:
                dx, dy = cur[0] - prev[0], cur[1] - prev[1]
                den = ex * dy - ey * dx
                if abs(den) > 1e-15:
                    t = (ex * (p1[1] - prev[1]) - ey * (p1[0] - prev[0])) / den
                    out.append((prev[0] + t * dx, prev[1] + t * dy))
            if cur_in:
                out.append(cur)
    return polygon_area(np.array(out)) if len(out) >= 3 else 0.0


def iou3d(a: np.ndarray, b: np.ndarray) -> float:
    """3D intersection over union of two yawed boxes."""
    a = np.asarray(a, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)
    zo = min(a[2] + a[5] / 2, b[2] + b[5] / 2) - max(a[2] - a[5] / 2, b[2] - b[5] / 2)
    if zo <= 0:
        return 0.0
    # quick reject on circumscribed circles
    ra = 0.5 * np.hypot(a[3], a[4])
    rb = 0.5 * np.hypot(b[3], b[4])
    if np.hypot(a[0] - b[0], a[1] - b[1]) >= ra + rb:
        return 0.0
    inter = convex_intersection_area(bev_polygon(a), bev_polygon(b)) * zo
    union = a[3] * a[4] * a[5] + b[3] * b[4] * b[5] - inter
    return float(inter / union) if union > 0 else 0.0


def _farthest_corner_sq(a: np.ndarray, b: np.ndarray) -> float:
    ca, cb = box_corners(a), box_corners(b)
    d = ca[:, None, :] - cb[None, :, :]
    return float(np.max(np.einsum("ijk,ijk->ij", d, d)))


def diou3d(a: np.ndarray, b: np.ndarray) -> float:
    """The paper's 3D DIoU affinity G in [0, 1] (1 = identical boxes)."""
    a = np.asarray(a, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)
    rho_c = float(np.sum((a[:3] - b[:3]) ** 2))
    rho_d = _farthest_corner_sq(a, b)
    penalty = rho_c / rho_d if rho_d > 0 else 0.0
    return float(np.clip(0.5 * (iou3d(a, b) - penalty + 1.0), 0.0, 1.0))


def iou3d_matrix(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Pairwise 3D IoU, (N, M)."""
    a = np.asarray(a, dtype=np.float64).reshape(-1, 7)
    b = np.asarray(b, dtype=np.float64).reshape(-1, 7)
    out = np.zeros((len(a), len(b)))
    for i in range(len(a)):
        for j in range(len(b)):
            out[i, j] = iou3d(a[i], b[j])
    return out


def _corners_batch(boxes: np.ndarray) -> np.ndarray:
    """Corners of many boxes, (N, 8, 3)."""
    b = boxes
    c, s = np.cos(b[:, 6]), np.sin(b[:, 6])
    sx = np.array([-1, 1, 1, -1, -1, 1, 1, -1]) * 0.5
    sy = np.array([-1, -1, 1, 1, -1, -1, 1, 1]) * 0.5
    sz = np.array([-1, -1, -1, -1, 1, 1, 1, 1]) * 0.5
    lx = sx[None] * b[:, 3:4]
    ly = sy[None] * b[:, 4:5]
    x = b[:, 0:1] + c[:, None] * lx - s[:, None] * ly
    y = b[:, 1:2] + s[:, None] * lx + c[:, None] * ly
    z = b[:, 2:3] + sz[None] * b[:, 5:6]
    return np.stack([x, y, z], axis=2)


def diou3d_matrix(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Pairwise DIoU affinity G, (N, M), values in [0, 1]."""
    a = np.asarray(a, dtype=np.float64).reshape(-1, 7)
    b = np.asarray(b, dtype=np.float64).reshape(-1, 7)
    if len(a) == 0 or len(b) == 0:
        return np.zeros((len(a), len(b)))
    ca, cb = _corners_batch(a), _corners_batch(b)
    d = ca[:, None, :, None, :] - cb[None, :, None, :, :]  # N, M, 8, 8, 3
    rho_d = np.max(np.sum(d * d, axis=-1), axis=(2, 3))
    rho_c = np.sum((a[:, None, :3] - b[None, :, :3]) ** 2, axis=-1)
    iou = iou3d_matrix(a, b)
    with np.errstate(divide="ignore", invalid="ignore"):
        pen = np.where(rho_d > 0, rho_c / rho_d, 0.0)
    return np.clip(0.5 * (iou - pen + 1.0), 0.0, 1.0)
