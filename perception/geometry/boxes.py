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
           "diou3d", "iou3d_matrix", "diou3d_matrix", "iou3d_pairs", "diou3d_pairs"]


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
    """Pairwise 3D IoU, (N, M) (vectorised; equal to ``iou3d`` per pair up to float rounding)."""
    a = np.asarray(a, dtype=np.float64).reshape(-1, 7)
    b = np.asarray(b, dtype=np.float64).reshape(-1, 7)
    ii, jj = np.meshgrid(np.arange(len(a)), np.arange(len(b)), indexing="ij")
    return iou3d_pairs(a[ii.ravel()], b[jj.ravel()]).reshape(len(a), len(b))


_NEXT4 = np.array([1, 2, 3, 0])  # the next corner of a quad


def _bev_corners_batch(b: np.ndarray) -> np.ndarray:
    """Footprints of many boxes, (K, 4, 2) counter-clockwise (the same order as ``bev_polygon``)."""
    c, s = np.cos(b[:, 6]), np.sin(b[:, 6])
    sx = np.array([-1, 1, 1, -1]) * 0.5
    sy = np.array([-1, -1, 1, 1]) * 0.5
    lx = sx[None] * b[:, 3:4]
    ly = sy[None] * b[:, 4:5]
    return np.stack([b[:, 0:1] + c[:, None] * lx - s[:, None] * ly,
                     b[:, 1:2] + s[:, None] * lx + c[:, None] * ly], axis=2)


def _bev_intersection_pairs(pa: np.ndarray, pb: np.ndarray) -> np.ndarray:
    """Intersection areas of paired convex ccw quads (K, 4, 2), (K,).

    Green's theorem: the boundary of A ∩ B is the part of each edge of A inside B plus the part of each
    edge of B inside A; each part is one segment, found by clipping the edge against the other quad's four
    half-planes (Cyrus-Beck), and the area is half the sum of its endpoints' cross products. Both directions
    run as one batch of 2K quads. A collinear edge pair counts once (from A, when both run the same way), so
    identical and touching boxes come out exact. No sorting: about 1.5x faster than clipping polygons.
    """
    k = len(pa)
    # relative to the pair's middle (the mean of the two diagonals' midpoints): less cancellation
    c = (0.25 * (pa[:, 0] + pa[:, 2] + pb[:, 0] + pb[:, 2]))[:, None, :]
    p = np.concatenate([pa - c, pb - c])  # (2K, 4, 2): the edges of p are clipped to q
    q = np.concatenate([pb - c, pa - c])
    d = p[:, _NEXT4] - p
    e = q[:, _NEXT4] - q
    ex, ey = e[:, None, :, 0], e[:, None, :, 1]
    dx, dy = d[:, :, None, 0], d[:, :, None, 1]
    n = ex * (p[:, :, None, 1] - q[:, None, :, 1]) - ey * (p[:, :, None, 0] - q[:, None, :, 0])  # (2K, 4, 4)
    m = ex * dy - ey * dx  # inside half-plane j of q: n + t * m >= 0
    t = -n / np.where(m != 0, m, 1.0)
    t0 = np.maximum(np.where(m > 0, t, 0.0).max(axis=2), 0.0)
    t1 = np.minimum(np.where(m < 0, t, 1.0).min(axis=2), 1.0)
    first = (np.arange(2 * k) < k)[:, None, None]
    parallel_ok = (n > 0) | ((n == 0) & first & (dx * ex + dy * ey > 0))
    ok = ((m != 0) | parallel_ok).all(axis=2) & (t1 > t0)
    x0, y0 = p[..., 0] + t0 * d[..., 0], p[..., 1] + t0 * d[..., 1]
    x1, y1 = p[..., 0] + t1 * d[..., 0], p[..., 1] + t1 * d[..., 1]
    s = np.where(ok, x0 * y1 - x1 * y0, 0.0).sum(axis=1)
    return np.maximum(0.5 * (s[:k] + s[k:]), 0.0)


def iou3d_pairs(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """3D IoU of paired boxes a[k], b[k] (K, 7), (K,) (vectorised ``iou3d``)."""
    a = np.asarray(a, dtype=np.float64).reshape(-1, 7)
    b = np.asarray(b, dtype=np.float64).reshape(-1, 7)
    out = np.zeros(len(a))
    zo = np.minimum(a[:, 2] + a[:, 5] / 2, b[:, 2] + b[:, 5] / 2) - np.maximum(a[:, 2] - a[:, 5] / 2,
                                                                             b[:, 2] - b[:, 5] / 2)
    ra = 0.5 * np.hypot(a[:, 3], a[:, 4])
    rb = 0.5 * np.hypot(b[:, 3], b[:, 4])
    cand = np.nonzero((zo > 0) & (np.hypot(a[:, 0] - b[:, 0], a[:, 1] - b[:, 1]) < ra + rb))[0]
    if len(cand) == 0:
        return out
    a, b = a[cand], b[cand]
    inter = _bev_intersection_pairs(_bev_corners_batch(a), _bev_corners_batch(b)) * zo[cand]
    union = a[:, 3] * a[:, 4] * a[:, 5] + b[:, 3] * b[:, 4] * b[:, 5] - inter
    out[cand] = np.where(union > 0, inter / np.where(union > 0, union, 1.0), 0.0)
    return out


def diou3d_pairs(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The DIoU affinity G of paired boxes a[k], b[k] (K, 7), (K,) in [0, 1]."""
    a = np.asarray(a, dtype=np.float64).reshape(-1, 7)
    b = np.asarray(b, dtype=np.float64).reshape(-1, 7)
    if len(a) == 0:
        return np.zeros(0)
    d = _corners_batch(a)[:, :, None, :] - _corners_batch(b)[:, None, :, :]  # K, 8, 8, 3
    rho_d = np.max(np.einsum("kijx,kijx->kij", d, d), axis=(1, 2))
    rho_c = np.sum((a[:, :3] - b[:, :3]) ** 2, axis=-1)
    pen = np.where(rho_d > 0, rho_c / np.where(rho_d > 0, rho_d, 1.0), 0.0)
    return np.clip(0.5 * (iou3d_pairs(a, b) - pen + 1.0), 0.0, 1.0)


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
    ii, jj = np.meshgrid(np.arange(len(a)), np.arange(len(b)), indexing="ij")
    return diou3d_pairs(a[ii.ravel()], b[jj.ravel()]).reshape(len(a), len(b))
