"""Compiled inner loops of the simulator (numba), the same maths as the numpy code they replace.

- ``isect``: one ray against one capsule (the formula in ``perception.sim.scene``);
- ``static_cast``: rays against walls, floor, boards and furniture capsules (``scene.cast_static``);
- ``body_cast``: rays against body capsules, culled per person by bounding cone (the reference of the body part
  of ``scan_kernels.cast_rays``, which ``lidar.MidScanner`` runs);
- ``render_bodies``: the per-capsule rectangle z-buffer of ``render.CameraRenderer``;
- ``rosette_rotated``: one Mid-40's rosette ray directions turned into the node frame (``lidar.MidScanner``),
  bit-identical to ``lidar._rotate(lidar.rosette_directions(...), R)``.

Without numba, or with the environment variable ``COURTSIDE_NO_NUMBA=1``, ``HAVE_NUMBA`` is false and the
callers use their numpy paths; tests check that both agree. Compiled code is cached in ``__pycache__``.
"""

from __future__ import annotations

import math

import numpy as np

from perception.jit import HAVE_NUMBA
from perception.jit import inline_jit as _inline_jit
from perception.jit import jit as _jit

__all__ = ["HAVE_NUMBA", "isect", "static_cast", "body_cast", "render_bodies", "rosette_rotated"]

_INF = np.inf


@_jit
def isect(ox, oy, oz, dx, dy, dz, ax, ay, az, bx, by, bz, r):
    """Distance along the unit ray o + t d to the capsule a-b of radius r (inf: missed)."""
    bax, bay, baz = bx - ax, by - ay, bz - az
    oax, oay, oaz = ox - ax, oy - ay, oz - az
    baba = bax * bax + bay * bay + baz * baz
    bard = bax * dx + bay * dy + baz * dz
    baoa = bax * oax + bay * oay + baz * oaz
    rdoa = dx * oax + dy * oay + dz * oaz
    oaoa = oax * oax + oay * oay + oaz * oaz
    A = baba - bard * bard
    B = baba * rdoa - baoa * bard
    C = baba * oaoa - baoa * baoa - r * r * baba
    h = B * B - A * C
    if h < 0.0:
        return _INF
    if A > 1e-12:
        t = (-B - math.sqrt(h)) / A
        y = baoa + t * bard
        if y > 0.0 and y < baba and t > 0.0:
            return t
    best = _INF
    ha = rdoa * rdoa - (oaoa - r * r)
    if ha >= 0.0:
        tc = -rdoa - math.sqrt(ha)
        if tc > 0.0 and tc < best:
            best = tc
    obx, oby, obz = ox - bx, oy - by, oz - bz
    rdob = dx * obx + dy * oby + dz * obz
    hb = rdob * rdob - (obx * obx + oby * oby + obz * obz - r * r)
    if hb >= 0.0:
        tc = -rdob - math.sqrt(hb)
        if tc > 0.0 and tc < best:
            best = tc
    return best


@_jit
def _capsule_cos(px, py, pz, dx, dy, dz, ax, ay, az, bx, by, bz):
    """|cos| between the ray and the capsule surface normal at p."""
    abx, aby, abz = bx - ax, by - ay, bz - az
    ab2 = abx * abx + aby * aby + abz * abz
    s = ((px - ax) * abx + (py - ay) * aby + (pz - az) * abz) / max(ab2, 1e-12)
    s = min(max(s, 0.0), 1.0)
    nx, ny, nz = px - (ax + s * abx), py - (ay + s * aby), pz - (az + s * abz)
    nn = max(math.sqrt(nx * nx + ny * ny + nz * nz), 1e-12)
    return abs((nx * dx + ny * dy + nz * dz) / nn)


@_inline_jit
def room_hit(ox, oy, oz, dx, dy, dz, half_x, half_y, wall_h, ceiling, boards):
    """The first hit of one ray on the room's fixed surfaces: (t, surface, cosine) with surface 0 nothing,
    1 walls or ceiling (ceiling < 0: open sky), 2 floor, 3 boards (rows: x, centre y, half length, z0, z1)."""
    tx = _INF
    if dx > 0.0:
        tx = (half_x - ox) / dx
    elif dx < 0.0:
        tx = (-half_x - ox) / dx
    ty = _INF
    if dy > 0.0:
        ty = (half_y - oy) / dy
    elif dy < 0.0:
        ty = (-half_y - oy) / dy
    t = min(tx if tx > 0.0 else _INF, ty if ty > 0.0 else _INF)
    if t < _INF:
        zw = oz + t * dz
        if zw > wall_h or zw < 0.0:
            t = _INF
    if ceiling >= 0.0 and dz > 0.0:
        t = min(t, (ceiling - oz) / dz)
    surf = 1 if t < _INF else 0
    cosi = 1.0
    if dz < -1e-9:
        tf = -oz / dz
        if tf < t:
            t, surf, cosi = tf, 2, -dz
    for q in range(boards.shape[0]):
        if dx == 0.0:
            continue
        tb = (boards[q, 0] - ox) / dx
        if tb > 0.0 and tb < t:
            py, pz = oy + tb * dy, oz + tb * dz
            if abs(py - boards[q, 1]) <= boards[q, 2] and pz >= boards[q, 3] and pz <= boards[q, 4]:
                t, surf, cosi = tb, 3, abs(dx)
    return t, surf, cosi


@_jit
def static_cast(
    o,
    d,
    half_x,
    half_y,
    wall_h,
    ceiling,
    boards,
    fa,
    fb,
    fr,
    cl_u,
    cl_cos,
    cl_start,
    cl_order,
    t_out,
    surf_out,
    idx_out,
    cos_out,
):
    """``scene.cast_static`` for rays d (N, 3) from o; ceiling < 0 means open sky; clusters of furniture
    capsules (unit direction cl_u, cone cosine cl_cos, members cl_order[cl_start[c]:cl_start[c + 1]])."""
    ox, oy, oz = o[0], o[1], o[2]
    for i in range(d.shape[0]):
        dx, dy, dz = d[i, 0], d[i, 1], d[i, 2]
        t, surf, cosi = room_hit(ox, oy, oz, dx, dy, dz, half_x, half_y, wall_h, ceiling, boards)
        idx = -1
        for c in range(cl_u.shape[0]):
            if dx * cl_u[c, 0] + dy * cl_u[c, 1] + dz * cl_u[c, 2] <= cl_cos[c]:
                continue
            for m in range(cl_start[c], cl_start[c + 1]):
                k = cl_order[m]
                tc = isect(
                    ox, oy, oz, dx, dy, dz, fa[k, 0], fa[k, 1], fa[k, 2], fb[k, 0], fb[k, 1], fb[k, 2], fr[k]
                )
                if tc < t:
                    t, surf, idx = tc, 4, k
                    cosi = _capsule_cos(
                        ox + tc * dx,
                        oy + tc * dy,
                        oz + tc * dz,
                        dx,
                        dy,
                        dz,
                        fa[k, 0],
                        fa[k, 1],
                        fa[k, 2],
                        fb[k, 0],
                        fb[k, 1],
                        fb[k, 2],
                    )
        t_out[i] = t
        surf_out[i] = surf
        idx_out[i] = idx
        cos_out[i] = cosi


@_jit
def body_cast(o, d, t, hit, cos_out, p_u, p_cos, p_start, p_order, a, b, r):
    """Rays d (N, 3) from o against body capsules grouped per person (unit direction p_u, cone cosine
    p_cos, members p_order[p_start[p]:p_start[p + 1]]); updates t, hit (capsule index) and cos_out
    where a body is nearer than t."""
    ox, oy, oz = o[0], o[1], o[2]
    for i in range(d.shape[0]):
        dx, dy, dz = d[i, 0], d[i, 1], d[i, 2]
        best = t[i]
        kbest = -1
        for p in range(p_u.shape[0]):
            if dx * p_u[p, 0] + dy * p_u[p, 1] + dz * p_u[p, 2] <= p_cos[p]:
                continue
            for m in range(p_start[p], p_start[p + 1]):
                k = p_order[m]
                tc = isect(ox, oy, oz, dx, dy, dz, a[k, 0], a[k, 1], a[k, 2], b[k, 0], b[k, 1], b[k, 2], r[k])
                if tc < best:
                    best = tc
                    kbest = k
        if kbest >= 0:
            t[i] = best
            hit[i] = kbest
            cos_out[i] = _capsule_cos(
                ox + best * dx,
                oy + best * dy,
                oz + best * dz,
                dx,
                dy,
                dz,
                a[kbest, 0],
                a[kbest, 1],
                a[kbest, 2],
                b[kbest, 0],
                b[kbest, 1],
                b[kbest, 2],
            )


@_jit
def render_bodies(
    rays,
    o,
    rects,
    order,
    pidx,
    a,
    b,
    r,
    color,
    light,
    depth,
    capbuf,
    stamp,
    image,
    ids,
    owner,
    sil,
    boxes,
    visible,
):
    """The capsule z-buffer of one camera.

    Capsules are visited in ``order`` (grouped by person index ``pidx``); every hit pixel counts once
    in its person's silhouette (``sil``, ``boxes`` x0, y0, x1, y1) and wins the pixel if nearer than
    ``depth``; a second pass shades the winners into ``image`` and writes ``ids`` and ``visible``.
    """
    ox, oy, oz = o[0], o[1], o[2]
    for m in range(order.shape[0]):
        k = order[m]
        p = pidx[k]
        for y in range(rects[k, 1], rects[k, 3]):
            for x in range(rects[k, 0], rects[k, 2]):
                t = isect(
                    ox,
                    oy,
                    oz,
                    rays[y, x, 0],
                    rays[y, x, 1],
                    rays[y, x, 2],
                    a[k, 0],
                    a[k, 1],
                    a[k, 2],
                    b[k, 0],
                    b[k, 1],
                    b[k, 2],
                    r[k],
                )
                if t == _INF:
                    continue
                if stamp[y, x] != p:
                    stamp[y, x] = p
                    sil[p] += 1
                    boxes[p, 0] = min(boxes[p, 0], x)
                    boxes[p, 1] = min(boxes[p, 1], y)
                    boxes[p, 2] = max(boxes[p, 2], x + 1)
                    boxes[p, 3] = max(boxes[p, 3], y + 1)
                if t < depth[y, x]:
                    depth[y, x] = t
                    capbuf[y, x] = k
    for m in range(order.shape[0]):
        k = order[m]
        p = pidx[k]
        abx, aby, abz = b[k, 0] - a[k, 0], b[k, 1] - a[k, 1], b[k, 2] - a[k, 2]
        ab2 = max(abx * abx + aby * aby + abz * abz, 1e-12)
        for y in range(rects[k, 1], rects[k, 3]):
            for x in range(rects[k, 0], rects[k, 2]):
                if capbuf[y, x] != k or stamp[y, x] == -2:
                    continue
                stamp[y, x] = -2  # shaded
                t = depth[y, x]
                dx, dy, dz = rays[y, x, 0], rays[y, x, 1], rays[y, x, 2]
                px, py, pz = ox + t * dx, oy + t * dy, oz + t * dz
                s = ((px - a[k, 0]) * abx + (py - a[k, 1]) * aby + (pz - a[k, 2]) * abz) / ab2
                s = min(max(s, 0.0), 1.0)
                nx = (px - (a[k, 0] + s * abx)) / r[k]
                ny = (py - (a[k, 1] + s * aby)) / r[k]
                nz = (pz - (a[k, 2] + s * abz)) / r[k]
                lam = min(max(nx * light[0] + ny * light[1] + nz * light[2], 0.0), 1.0)
                view = min(max(-(nx * dx + ny * dy + nz * dz), 0.0), 1.0)
                shade = 0.45 + 0.4 * lam + 0.2 * view
                for c in range(3):
                    image[y, x, c] = min(max(color[k, c] * shade, 0.0), 255.0)
                ids[y, x] = owner[k]
                visible[p] += 1


@_jit
def rosette_rotated(n0, count, theta0, half_fov, k_rose, dtheta, R, out):
    """Rays ``n0 .. n0 + count - 1`` of one rosette (out: (count, 3)), each ``R @ d``, in the numpy code's order
    of operations (so the floats are the same)."""
    for i in range(count):
        theta = theta0 + dtheta * float(n0 + i)
        r = half_fov * math.cos(k_rose * theta)
        sr = math.sin(r)
        x = math.cos(r)
        y = sr * math.cos(theta)
        z = sr * math.sin(theta)
        out[i, 0] = x * R[0, 0] + y * R[0, 1] + z * R[0, 2]
        out[i, 1] = x * R[1, 0] + y * R[1, 1] + z * R[1, 2]
        out[i, 2] = x * R[2, 0] + y * R[2, 1] + z * R[2, 2]
