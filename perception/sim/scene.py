"""The simulated venue the sensors see: floor (with painted lines), court furniture, hall walls, and
the ray–capsule intersection shared by the LiDAR scan and the camera render.

Everything is in the court frame (x along the court, y across, z up, metres). Surfaces carry a
diffuse reflectivity (0..1) for the LiDAR and a BGR colour for the cameras.

Ray–capsule intersection (capsule = segment ``a``–``b`` swept by radius ``r``; ray ``o + t d``, ``|d| = 1``)::

    ba = b - a, oa = o - a
    A = ba·ba - (ba·d)^2,  B = (ba·ba)(d·oa) - (ba·oa)(ba·d),  C = (ba·ba)(oa·oa) - (ba·oa)^2 - r^2 (ba·ba)
    t = (-B - sqrt(B^2 - A C)) / A      if the hit lies between the caps (0 < ba·oa + t ba·d < ba·ba)
    otherwise the nearer sphere cap:  t = -(d·oc) - sqrt((d·oc)^2 - (oc·oc - r^2)),  oc = o - a or o - b
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from perception.geometry.courts import Court

__all__ = [
    "dot3", "ray_capsule", "ray_capsule_pairs", "ray_capsule_one", "Furniture", "Venue", "FloorTexture",
    "StaticHits", "build_furniture", "venue_for", "cast_static", "cast_static_numpy", "SURFACE_NONE",
    "SURFACE_WALL", "SURFACE_FLOOR", "SURFACE_BOARD", "SURFACE_FURNITURE",
]

# what a static ray hit
SURFACE_NONE = 0  # nothing (open sky)
SURFACE_WALL = 1  # venue walls / ceiling
SURFACE_FLOOR = 2
SURFACE_BOARD = 3  # backboards
SURFACE_FURNITURE = 4  # posts, arms, rims, crossbars (capsules)


def dot3(d: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Row-wise dot products (N,) of (N, 3) vectors with one 3-vector, without BLAS (whose threads
    cost more than they save on such thin products)."""
    return d[:, 0] * v[0] + d[:, 1] * v[1] + d[:, 2] * v[2]


def ray_capsule(o: np.ndarray, d: np.ndarray, a: np.ndarray, b: np.ndarray, r: np.ndarray) -> np.ndarray:
    """Distances along rays to capsules, pairwise by row.

    Args:
        o: (N, 3) or (3,) ray origins.
        d: (N, 3) unit ray directions.
        a, b: (N, 3) capsule segment end points.
        r: (N,) capsule radii.

    Returns:
        (N,) float distance to the first hit in front of the origin, ``inf`` where the ray misses.
    """
    ba = b - a
    oa = o - a
    baba = np.einsum("ij,ij->i", ba, ba)
    bard = np.einsum("ij,ij->i", ba, d)
    baoa = np.einsum("ij,ij->i", ba, oa)
    rdoa = np.einsum("ij,ij->i", d, oa)
    oaoa = np.einsum("ij,ij->i", oa, oa)
    A = baba - bard * bard
    B = baba * rdoa - baoa * bard
    C = baba * oaoa - baoa * baoa - r * r * baba
    h = B * B - A * C
    t = np.full(len(r), np.inf)
    with np.errstate(invalid="ignore", divide="ignore"):
        ok = (h >= 0) & (A > 1e-12)
        tb = np.where(ok, (-B - np.sqrt(np.where(ok, h, 0.0))) / np.where(ok, A, 1.0), np.inf)
        y = baoa + tb * bard
        body = ok & (y > 0) & (y < baba) & (tb > 0)
        t[body] = tb[body]
        # caps: the sphere at the end the hit fell beyond (or both when the ray is parallel to the axis)
        rest = ~body & (h >= 0)
        if np.any(rest):
            idx = np.nonzero(rest)[0]
            o_r = o[idx] if o.ndim == 2 else o
            ycap = y[idx]
            use_b = np.where(np.isfinite(ycap), ycap >= baba[idx], False)
            centre = np.where(use_b[:, None], b[idx], a[idx])
            oc = o_r - centre
            dr = d[idx]
            b2 = np.einsum("ij,ij->i", dr, oc)
            c2 = np.einsum("ij,ij->i", oc, oc) - r[idx] ** 2
            h2 = b2 * b2 - c2
            tc = np.where(h2 >= 0, -b2 - np.sqrt(np.maximum(h2, 0.0)), np.inf)
            tc = np.where(tc > 0, tc, np.inf)
            # parallel rays (A ~ 0) may hit the other cap first
            par = A[idx] <= 1e-12
            if np.any(par):
                oc2 = o_r - np.where(use_b[:, None], a[idx], b[idx])
                b3 = np.einsum("ij,ij->i", dr, oc2)
                h3 = b3 * b3 - (np.einsum("ij,ij->i", oc2, oc2) - r[idx] ** 2)
                t3 = np.where(h3 >= 0, -b3 - np.sqrt(np.maximum(h3, 0.0)), np.inf)
                t3 = np.where(t3 > 0, t3, np.inf)
                tc = np.where(par, np.minimum(tc, t3), tc)
            t[idx] = tc
    return t


def ray_capsule_pairs(
    o: np.ndarray, d: np.ndarray, cap: np.ndarray, a: np.ndarray, b: np.ndarray, r: np.ndarray
) -> np.ndarray:
    """Distances along rays from one origin to capsules, for many (ray, capsule) pairs.

    The same maths as ``ray_capsule`` with the per-capsule terms computed once per capsule and the
    square roots only for the pairs whose ray meets the capsule's infinite cylinder.

    Args:
        o: (3,) common ray origin.
        d: (N, 3) unit ray directions, one per pair.
        cap: (N,) capsule index of each pair.
        a, b: (K, 3) capsule end points; r: (K,) radii.

    Returns:
        (N,) distance to the first hit, ``inf`` where the ray misses.
    """
    ba = b - a
    oa = o - a
    ob = o - b
    baba = np.einsum("ij,ij->i", ba, ba)
    baoa = np.einsum("ij,ij->i", ba, oa)
    oaoa = np.einsum("ij,ij->i", oa, oa)
    cc = baba * oaoa - baoa * baoa - r * r * baba
    bac = ba[cap]
    oac = oa[cap]
    bard = np.einsum("ij,ij->i", d, bac)
    rdoa = np.einsum("ij,ij->i", d, oac)
    bb = baba[cap]
    A = bb - bard * bard
    B = bb * rdoa - baoa[cap] * bard
    h = B * B - A * cc[cap]
    t = np.full(len(cap), np.inf)
    idx = np.nonzero(h >= 0)[0]
    if len(idx) == 0:
        return t
    ci = cap[idx]
    Ai, Bi, hi, bardi, rdoai = A[idx], B[idx], h[idx], bard[idx], rdoa[idx]
    with np.errstate(invalid="ignore", divide="ignore"):
        tb = (-Bi - np.sqrt(hi)) / np.where(Ai > 1e-12, Ai, np.nan)
        y = baoa[ci] + tb * bardi
        body = (y > 0) & (y < baba[ci]) & (tb > 0)
        r2 = r[ci] * r[ci]
        ha = rdoai * rdoai - (oaoa[ci] - r2)
        ta = -rdoai - np.sqrt(np.maximum(ha, 0.0))
        ta = np.where((ha >= 0) & (ta > 0), ta, np.inf)
        rdob = np.einsum("ij,ij->i", d[idx], ob[ci])
        hb = rdob * rdob - (np.einsum("ij,ij->i", ob[ci], ob[ci]) - r2)
        tbb = -rdob - np.sqrt(np.maximum(hb, 0.0))
        tbb = np.where((hb >= 0) & (tbb > 0), tbb, np.inf)
    t[idx] = np.where(body, tb, np.minimum(ta, tbb))
    return t


@dataclass
class Furniture:
    """Fixed court furniture as capsules (posts, arms, rims, crossbars) and vertical boards.

    ``boards`` rows are ``x, yc, half_width, z0, z1`` (planes x = const facing along x).
    """

    a: np.ndarray  # (F, 3)
    b: np.ndarray  # (F, 3)
    radius: np.ndarray  # (F,)
    reflectivity: np.ndarray  # (F,)
    color_bgr: np.ndarray  # (F, 3) uint8
    boards: np.ndarray  # (Q, 5)
    board_color_bgr: tuple[int, int, int] = (235, 235, 235)
    board_reflectivity: float = 0.12  # glass-like, weak diffuse return

    def clusters(self) -> list[tuple[np.ndarray, float, np.ndarray]]:
        """Capsules grouped by court end (x < 0, x >= 0): per group a bounding sphere (centre,
        radius) and the capsule indices, for two-level culling."""
        out = []
        mid = 0.5 * (self.a + self.b)
        for side in (mid[:, 0] < 0, mid[:, 0] >= 0):
            idx = np.nonzero(side)[0]
            if len(idx) == 0:
                continue
            ends = np.concatenate([self.a[idx], self.b[idx]])
            c = 0.5 * (ends.min(0) + ends.max(0))
            rad = float(np.max(np.linalg.norm(ends - c, axis=1)) + self.radius[idx].max())
            out.append((c, rad, idx))
        return out


def build_furniture(court: Court) -> Furniture:
    """Capsules and boards for a court's posts and hoops (a rim as a ring of thin capsules, the arm
    from post to backboard, a 1.8 x 1.05 m backboard 1.2 m inside the baseline); crossbars between
    goal posts standing at the same x."""
    a, b, r, refl, col = [], [], [], [], []
    for x, y, z0, z1, rad in court.posts:
        a.append((x, y, z0))
        b.append((x, y, z1))
        r.append(rad)
        refl.append(0.45)
        col.append((60, 60, 60) if court.name == "basketball" else (245, 245, 245))
    boards = []
    for hx, hy, hz, hr in court.hoops:
        sgn = np.sign(hx) if hx != 0 else 1.0
        board_x = sgn * (court.half_length - 1.2)
        boards.append((board_x, hy, 0.9, hz - 0.15, hz - 0.15 + 1.05))
        post_x = sgn * (court.half_length + 1.0)
        a.append((post_x, hy, hz + 0.25))
        b.append((board_x + sgn * 0.05, hy, hz + 0.25))
        r.append(0.08)
        refl.append(0.45)
        col.append((60, 60, 60))
        ang = np.linspace(0, 2 * np.pi, 13)
        ring = np.stack([hx + hr * np.cos(ang), hy + hr * np.sin(ang), np.full(13, hz)], axis=1)
        for i in range(12):
            a.append(tuple(ring[i]))
            b.append(tuple(ring[i + 1]))
            r.append(0.012)
            refl.append(0.6)
            col.append((20, 90, 230))
    # goal crossbars: pairs of posts of the same height at the same x
    posts = list(court.posts)
    for i in range(len(posts)):
        for j in range(i + 1, len(posts)):
            pi, pj = posts[i], posts[j]
            if abs(pi[0] - pj[0]) < 1e-6 and abs(pi[3] - pj[3]) < 1e-6 and court.name != "basketball":
                a.append((pi[0], pi[1], pi[3]))
                b.append((pj[0], pj[1], pj[3]))
                r.append(pi[4])
                refl.append(0.45)
                col.append((245, 245, 245))
    return Furniture(
        np.array(a, float).reshape(-1, 3),
        np.array(b, float).reshape(-1, 3),
        np.array(r, float),
        np.array(refl, float),
        np.array(col, np.uint8).reshape(-1, 3),
        np.array(boards, float).reshape(-1, 5),
    )


@dataclass(frozen=True)
class Venue:
    """The hall or stadium bowl: walls at ``|x| = half_x``, ``|y| = half_y`` up to ``wall_height``, and a
    ceiling at ``ceiling`` (None = open sky: rays leaving upwards return nothing)."""

    half_x: float
    half_y: float
    wall_height: float
    ceiling: float | None
    wall_bgr: tuple[int, int, int]
    ceiling_bgr: tuple[int, int, int] = (70, 70, 75)
    reflectivity: float = 0.4

    def hit(self, o: np.ndarray, d: np.ndarray) -> np.ndarray:
        """Distance (N,) from origins inside the venue to its walls or ceiling along ``d`` (inf: sky)."""
        with np.errstate(divide="ignore", invalid="ignore"):
            tx = np.where(
                d[:, 0] > 0, (self.half_x - o[..., 0]) / d[:, 0], (-self.half_x - o[..., 0]) / d[:, 0]
            )
            ty = np.where(
                d[:, 1] > 0, (self.half_y - o[..., 1]) / d[:, 1], (-self.half_y - o[..., 1]) / d[:, 1]
            )
            tw = np.minimum(
                np.where(np.isfinite(tx) & (tx > 0), tx, np.inf),
                np.where(np.isfinite(ty) & (ty > 0), ty, np.inf),
            )
            zw = o[..., 2] + tw * d[:, 2]
            tw = np.where((zw <= self.wall_height) & (zw >= 0), tw, np.inf)
            if self.ceiling is not None:
                tc = np.where(d[:, 2] > 0, (self.ceiling - o[..., 2]) / d[:, 2], np.inf)
                tw = np.minimum(tw, tc)
        return tw


def venue_for(court: Court) -> Venue:
    """The default venue: an indoor hall for basketball, an open stadium bowl for football."""
    if court.name == "basketball":
        return Venue(court.half_length + 8.0, court.half_width + 6.5, 9.0, 9.0, (150, 140, 128))
    return Venue(court.half_length + 14.0, court.half_width + 14.0, 12.0, None, (95, 80, 70))


class FloorTexture:
    """A top-down image of the floor (surface colour and painted lines) covering the venue floor.

    ``sample(xy)`` gives the BGR colour and reflectivity of floor points; ``remap_maps`` turns floor
    points seen by a camera into ``cv2.remap`` maps.
    """

    def __init__(self, court: Court, venue: Venue, max_pixels: int = 3072):
        self.court = court
        self.half = np.array([venue.half_x, venue.half_y])
        self.m_per_px = max(0.01, 2 * float(self.half.max()) / max_pixels)
        w = int(np.ceil(2 * self.half[0] / self.m_per_px))
        h = int(np.ceil(2 * self.half[1] / self.m_per_px))
        img = np.empty((h, w, 3), np.uint8)
        xs = (np.arange(w) + 0.5) * self.m_per_px - self.half[0]
        ys = (np.arange(h) + 0.5) * self.m_per_px - self.half[1]
        inside = (np.abs(xs)[None, :] <= court.half_length) & (np.abs(ys)[:, None] <= court.half_width)
        if court.name == "football":
            stripe = (np.floor((xs + court.half_length) / 5.25).astype(int) % 2 == 0)[None, :]
            img[:] = (40, 105, 45)
            img[inside & stripe] = (52, 128, 58)
            img[inside & ~stripe] = (44, 116, 50)
            self.surface_reflectivity = 0.18
        else:
            img[:] = (70, 95, 140)  # darker run-off floor
            img[inside] = (110, 165, 214)  # maple
            key = np.zeros_like(inside)
            for sgn in (-1, 1):
                kx = (sgn * xs[None, :] >= court.half_length - 5.8) & (np.abs(ys)[:, None] <= 2.45)
                key |= kx & inside
            img[key] = (60, 70, 150)  # painted key
            self.surface_reflectivity = 0.12  # varnished maple: weak diffuse return (paper's floor)
        lines = np.zeros((h, w), np.uint8)
        thick = max(1, int(round(court.line_width / self.m_per_px)))
        for poly in court.lines:
            pix = np.round((poly + self.half) / self.m_per_px * 16).astype(np.int32)
            cv2.polylines(lines, [pix.reshape(-1, 1, 2)], False, 255, thick, cv2.LINE_AA, shift=4)
        alpha = (lines.astype(np.float32) / 255.0)[..., None]
        self.image = (img * (1 - alpha) + np.array([235, 235, 235], np.float32) * alpha).astype(np.uint8)
        self.lines = lines
        self.line_reflectivity = 0.3 if court.name == "basketball" else 0.6

    def pixel(self, xy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Texture coordinates (u, v) float32 of floor points (..., 2)."""
        uv = (xy + self.half) / self.m_per_px - 0.5
        return uv[..., 0].astype(np.float32), uv[..., 1].astype(np.float32)

    def reflectivity(self, xy: np.ndarray) -> np.ndarray:
        """Diffuse reflectivity (N,) of floor points (paint lines are brighter)."""
        u, v = self.pixel(xy)
        ui = np.clip(np.round(u).astype(int), 0, self.lines.shape[1] - 1)
        vi = np.clip(np.round(v).astype(int), 0, self.lines.shape[0] - 1)
        a = self.lines[vi, ui].astype(np.float64) / 255.0
        return self.surface_reflectivity * (1 - a) + self.line_reflectivity * a


def ray_capsule_one(o: np.ndarray, d: np.ndarray, a: np.ndarray, b: np.ndarray, r: float) -> np.ndarray:
    """Distances (M,) along rays ``o + t d`` (d: (M, 3) unit) to one capsule ``a``-``b`` of radius ``r``
    (``inf`` where missed); the same maths as ``ray_capsule`` with the capsule terms hoisted."""
    ba = b - a
    oa = o - a
    ob = o - b
    baba = float(ba @ ba)
    baoa = float(ba @ oa)
    bard = dot3(d, ba)
    rdoa = dot3(d, oa)
    A = baba - bard * bard
    B = baba * rdoa - baoa * bard
    C = baba * float(oa @ oa) - baoa * baoa - r * r * baba
    h = B * B - A * C
    hit = h >= 0
    t = np.full(len(d), np.inf)
    if not np.any(hit):
        return t
    with np.errstate(invalid="ignore", divide="ignore"):
        sq = np.sqrt(np.where(hit, h, 0.0))
        tb = (-B - sq) / np.where(A > 1e-12, A, np.nan)
        y = baoa + tb * bard
        body = hit & (y > 0) & (y < baba) & (tb > 0)
        ha = rdoa * rdoa - (float(oa @ oa) - r * r)
        ta = np.where(ha >= 0, -rdoa - np.sqrt(np.maximum(ha, 0.0)), np.inf)
        rdob = dot3(d, ob)
        hb = rdob * rdob - (float(ob @ ob) - r * r)
        tbb = np.where(hb >= 0, -rdob - np.sqrt(np.maximum(hb, 0.0)), np.inf)
        caps = np.minimum(np.where(ta > 0, ta, np.inf), np.where(tbb > 0, tbb, np.inf))
    t = np.where(body, tb, np.where(hit, caps, np.inf))
    return t


@dataclass
class StaticHits:
    """What rays hit in the fixed scene: distance, surface kind and (furniture) capsule index."""

    t: np.ndarray  # (N,) distance, inf = nothing
    surface: np.ndarray  # (N,) int8 SURFACE_*
    index: np.ndarray  # (N,) int32 furniture capsule index (SURFACE_FURNITURE) else -1
    cos_incidence: np.ndarray  # (N,) |cos| between the ray and the surface normal


def cast_static(o: np.ndarray, d: np.ndarray, venue: Venue, furniture: Furniture) -> StaticHits:
    """Cast rays from one origin ``o`` (3,) along ``d`` (N, 3) against walls, floor, boards and
    furniture capsules (each culled by its bounding sphere); compiled when numba is installed."""
    from perception.sim import kernels

    if not kernels.HAVE_NUMBA:
        return cast_static_numpy(o, d, venue, furniture)
    o = np.ascontiguousarray(o, dtype=np.float64)
    d = np.ascontiguousarray(d, dtype=np.float64)
    n = len(d)
    cl = furniture.clusters()
    cl_u = np.zeros((len(cl), 3))
    cl_cos = np.zeros(len(cl))
    for c, (centre, radius, _) in enumerate(cl):
        v = centre - o
        dist = float(np.linalg.norm(v))
        cl_u[c] = v / max(dist, 1e-9)
        cl_cos[c] = -2.0 if dist <= radius else np.cos(np.arcsin(radius / dist))
    cl_start = np.cumsum([0] + [len(m) for _, _, m in cl]).astype(np.int64)
    cl_order = (np.concatenate([m for _, _, m in cl]) if cl else np.zeros(0)).astype(np.int64)
    t = np.empty(n)
    surface = np.empty(n, np.int8)
    index = np.empty(n, np.int32)
    cosi = np.empty(n)
    kernels.static_cast(
        o,
        d,
        float(venue.half_x),
        float(venue.half_y),
        float(venue.wall_height),
        -1.0 if venue.ceiling is None else float(venue.ceiling),
        np.ascontiguousarray(furniture.boards, dtype=np.float64).reshape(-1, 5),
        furniture.a,
        furniture.b,
        furniture.radius,
        cl_u,
        cl_cos,
        cl_start,
        cl_order,
        t,
        surface,
        index,
        cosi,
    )
    return StaticHits(t, surface, index, cosi)


def cast_static_numpy(o: np.ndarray, d: np.ndarray, venue: Venue, furniture: Furniture) -> StaticHits:
    """The numpy reference of ``cast_static``."""
    n = len(d)
    t = venue.hit(o, d)
    surface = np.where(np.isfinite(t), SURFACE_WALL, SURFACE_NONE).astype(np.int8)
    index = np.full(n, -1, np.int32)
    cosi = np.ones(n)
    with np.errstate(divide="ignore", invalid="ignore"):
        tf = np.where(d[:, 2] < -1e-9, -o[2] / d[:, 2], np.inf)
    m = tf < t
    t[m] = tf[m]
    surface[m] = SURFACE_FLOOR
    cosi[m] = -d[m, 2]
    for x0, yc, hw, z0, z1 in furniture.boards:
        with np.errstate(divide="ignore", invalid="ignore"):
            tb = (x0 - o[0]) / d[:, 0]
        ok = np.isfinite(tb) & (tb > 0) & (tb < t)
        if not np.any(ok):
            continue
        idx = np.nonzero(ok)[0]
        p = o + tb[idx, None] * d[idx]
        inb = (np.abs(p[:, 1] - yc) <= hw) & (p[:, 2] >= z0) & (p[:, 2] <= z1)
        idx = idx[inb]
        t[idx] = tb[idx]
        surface[idx] = SURFACE_BOARD
        cosi[idx] = np.abs(d[idx, 0])
    for centre, radius, members in furniture.clusters():
        group = _cone(o, d, np.arange(n), centre, radius)
        if len(group) == 0:
            continue
        for i in members:
            a, b, r = furniture.a[i], furniture.b[i], float(furniture.radius[i])
            cand = _cone(o, d, group, 0.5 * (a + b), 0.5 * float(np.linalg.norm(b - a)) + r)
            if len(cand) == 0:
                continue
            _hit_capsule(o, d, cand, a, b, r, i, t, surface, index, cosi)
    return StaticHits(t, surface, index, cosi)


def _cone(o: np.ndarray, d: np.ndarray, rays: np.ndarray, centre: np.ndarray, radius: float) -> np.ndarray:
    """The rays (indices into d) that can hit a sphere: inside its cone seen from o."""
    v = centre - o
    dist = float(np.linalg.norm(v))
    if dist <= radius:
        return rays
    return rays[dot3(d[rays], v / dist) > np.cos(np.arcsin(radius / dist))]


def _hit_capsule(o, d, cand, a, b, r, i, t, surface, index, cosi) -> None:
    """Intersect candidate rays with furniture capsule i, updating the nearest hits in place."""
    tc = ray_capsule_one(o, d[cand], a, b, r)
    closer = tc < t[cand]
    idx = cand[closer]
    tc = tc[closer]
    t[idx] = tc
    surface[idx] = SURFACE_FURNITURE
    index[idx] = i
    p = o + tc[:, None] * d[idx]
    ab = b - a
    s = np.clip(dot3(p - a, ab) / max(float(ab @ ab), 1e-12), 0.0, 1.0)
    nrm = p - (a + s[:, None] * ab)
    nrm /= np.maximum(np.linalg.norm(nrm, axis=1, keepdims=True), 1e-12)
    cosi[idx] = np.abs(np.einsum("ij,ij->i", nrm, d[idx]))
