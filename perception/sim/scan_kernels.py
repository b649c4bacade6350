"""Compiled LiDAR scan of one node (numba): every ray of its units against the fixed scene and the bodies, then
the returns kept, in two passes, with the maths and the order of operations of ``lidar.MidScanner``'s numpy
code, so the floats are the same.

- ``cast_rays``: per ray the nearest surface (walls, floor, boards, furniture capsules as in
  ``kernels.static_cast``, then the body capsules as in ``kernels.body_cast``), its label, reflectivity
  (the floor's from its texture) and incidence cosine, and whether the return is kept (range by reflectivity,
  grazing angle, the dropout draw); returns the number kept.
- ``write_returns``: the kept rays' noisy points in the node's sensor frame with their intensity
  (float32 ``x, y, z, intensity``) and labels.

Culling (none of it changes a result, only which misses are skipped): the rays are taken in blocks of
``BLOCK`` consecutive rays of a unit (a rosette's neighbours point within a few milliradians of each other);
a block's cone (axis: the mean direction, half-angle: its farthest ray) is tested against every person's and
every furniture capsule's bounding cone, and only the ones it meets are tested for the block's rays: a person
by the cone of its bounding sphere (as ``kernels.body_cast``), then each capsule by the cone of its own
bounding sphere (grown by a relative 1e-6) before it is intersected.
"""

from __future__ import annotations

import math

import numpy as np

from perception.jit import jit as _jit
from perception.sim.kernels import _capsule_cos, isect, room_hit

__all__ = ["BLOCK", "TILE_SHIFT", "cast_rays", "write_returns", "cone_cosines", "range_limit", "line_tiles"]

BLOCK = 32  # rays per culling block
TILE_SHIFT = 4  # floor-line tiles of 16 x 16 texels
_INF = np.inf
_MARGIN = 1e-7  # cosine margin of the block-against-cone test


def cone_cosines(o: np.ndarray, centres: np.ndarray, radii: np.ndarray, grow: float = 0.0
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Cones from ``o`` around spheres: unit directions (K, 3), the cosines of the half-angles (-2: ``o``
    inside the sphere; ``cos(arcsin(radius / distance))``, as ``kernels.static_cast``), and the half-angles'
    sines and cosines for the block test; each radius grown by ``grow`` of itself (plus 1e-9 m when grown)."""
    v = centres - o
    dist = np.linalg.norm(v, axis=1)
    rad = radii * (1.0 + grow) + (1e-9 if grow else 0.0)
    u = v / np.maximum(dist, 1e-9)[:, None]
    sin_a = np.clip(rad / np.maximum(dist, 1e-9), 0.0, 1.0)
    cos = np.where(dist <= rad, -2.0, np.cos(np.arcsin(sin_a)))
    return np.ascontiguousarray(u), cos, sin_a, np.sqrt(1.0 - sin_a * sin_a)


def range_limit(refl) -> np.ndarray:
    """The farthest return (m) for a diffuse reflectivity: ``90 sqrt(refl / 0.1)`` (Livox: 90 m at 10 %), as the
    numpy path computes it."""
    return 90.0 * np.sqrt(np.maximum(np.asarray(refl, np.float64), 1e-6) / 0.1)


def line_tiles(lines: np.ndarray) -> np.ndarray:
    """(ceil(H / 16), ceil(W / 16)) bool: which 16 x 16 tiles of a floor line mask hold a nonzero texel."""
    t = 1 << TILE_SHIFT
    h, w = lines.shape
    pad = np.zeros((-(-h // t) * t, -(-w // t) * t), bool)
    pad[:h, :w] = lines > 0
    return np.ascontiguousarray(pad.reshape(pad.shape[0] // t, t, pad.shape[1] // t, t).any(axis=(1, 3)))


@_jit
def _block_cone(d, i0, i1):
    """Axis (x, y, z) and the cosine and sine of the half-angle of the rays d[i0:i1] (cosine -2: no cone)."""
    sx, sy, sz = 0.0, 0.0, 0.0
    for i in range(i0, i1):
        sx += d[i, 0]
        sy += d[i, 1]
        sz += d[i, 2]
    nrm = math.sqrt(sx * sx + sy * sy + sz * sz)
    if nrm < 1e-9:
        return 0.0, 0.0, 0.0, -2.0, 1.0
    ax, ay, az = sx / nrm, sy / nrm, sz / nrm
    cb = 1.0
    for i in range(i0, i1):
        cb = min(cb, ax * d[i, 0] + ay * d[i, 1] + az * d[i, 2])
    return ax, ay, az, cb, math.sqrt(max(0.0, 1.0 - cb * cb))


@_jit
def _block_candidates(ax, ay, az, cb, sb, idx, u, cos, sin_a, cos_a, out):
    """The entries k of idx (in order) whose cone (u[k], cos[k]; half-angle sine and cosine) a block cone
    (axis, half-angle cosine cb and sine sb) may meet, into out; returns their count."""
    n = 0
    for j in range(idx.shape[0]):
        k = idx[j]
        if cos[k] == -2.0 or cb <= 0.0 or (
            ax * u[k, 0] + ay * u[k, 1] + az * u[k, 2] >= cb * cos_a[k] - sb * sin_a[k] - _MARGIN
        ):
            out[n] = k
            n += 1
    return n


@_jit
def cast_rays(o, d, per_unit, static, bodies, floor, lines, tiles, consts, labels, u01, t, cosi, label, refl, keep):
    """Every ray of one node (d: (units * per_unit, 3) from o): fills t, cosi, label, refl and keep; returns
    the count kept. The per-ray work is one flat loop (a helper taking arrays, called per ray, costs more than
    the ray).

    static: (scene: half_x, half_y, wall height, ceiling or -1; boards, fa, fb, fr, f_order: the furniture
    capsules in ``kernels.static_cast``'s order, f_u, f_cos, f_sin, f_cosa: their grown cones, f_refl, f_lim:
    their reflectivities and range limits);
    bodies: (p_u, p_cos, p_sin, p_cosa: the people's cones, p_start, p_order: their capsules, c_u, c_cos:
    the capsules' grown cones, a, b, r, owner, c_refl, c_lim) (no capsules: empty arrays); floor: half_x, half_y,
    m_per_px, surface and line reflectivity of the floor texture (lines: its line mask, tiles: which 16 x 16
    texel tiles hold a line); consts: wall and board reflectivity, grazing cosine, dropout, the range limits of
    walls, boards and the bare floor; labels: the none, floor and furniture labels; u01: the
    dropout draws.
    """
    scene, boards, fa, fb, fr, f_order, f_u, f_cos, f_sin, f_cosa, f_refl, f_lim = static
    p_u, p_cos, p_sin, p_cosa, p_start, p_order, c_u, c_cos, a, b, r, owner, c_refl, c_lim = bodies
    half_x, half_y, wall_h, ceiling = scene[0], scene[1], scene[2], scene[3]
    ox, oy, oz = o[0], o[1], o[2]
    everyone = np.arange(p_u.shape[0])
    fcand = np.empty(f_order.shape[0], np.int64)
    pcand = np.empty(p_u.shape[0], np.int64)
    kept = 0
    i1 = 0
    while i1 < d.shape[0]:
        i0 = i1
        i1 = min(i0 + BLOCK, (i0 // per_unit + 1) * per_unit)  # a block stays inside one unit
        ax, ay, az, cb, sb = _block_cone(d, i0, i1)
        nf = _block_candidates(ax, ay, az, cb, sb, f_order, f_u, f_cos, f_sin, f_cosa, fcand)
        npc = _block_candidates(ax, ay, az, cb, sb, everyone, p_u, p_cos, p_sin, p_cosa, pcand)
        for i in range(i0, i1):
            dx, dy, dz = d[i, 0], d[i, 1], d[i, 2]
            # walls and ceiling, floor, boards (kernels.room_hit), furniture: kernels.static_cast
            ti, surf, ci = room_hit(ox, oy, oz, dx, dy, dz, half_x, half_y, wall_h, ceiling, boards)
            idx = -1
            for q in range(nf):
                k = fcand[q]
                if dx * f_u[k, 0] + dy * f_u[k, 1] + dz * f_u[k, 2] <= f_cos[k]:
                    continue
                tc = isect(ox, oy, oz, dx, dy, dz, fa[k, 0], fa[k, 1], fa[k, 2], fb[k, 0], fb[k, 1], fb[k, 2], fr[k])
                if tc < ti:
                    ti, surf, idx = tc, 4, k
                    ci = _capsule_cos(ox + tc * dx, oy + tc * dy, oz + tc * dz, dx, dy, dz,
                                      fa[k, 0], fa[k, 1], fa[k, 2], fb[k, 0], fb[k, 1], fb[k, 2])
            # label and reflectivity of the fixed surface (the floor's: scene.FloorTexture.reflectivity)
            lab = labels[0]
            rf = consts[0]
            lim = consts[4]
            if surf == 2:
                lab = labels[1]
                u = np.float32((ox + ti * dx + floor[0]) / floor[2] - 0.5)
                v = np.float32((oy + ti * dy + floor[1]) / floor[2] - 0.5)
                ui = min(max(int(np.rint(np.float64(u))), 0), lines.shape[1] - 1)
                vi = min(max(int(np.rint(np.float64(v))), 0), lines.shape[0] - 1)
                if tiles[vi >> TILE_SHIFT, ui >> TILE_SHIFT]:
                    al = np.float64(lines[vi, ui]) / 255.0
                    rf = floor[3] * (1 - al) + floor[4] * al
                    lim = 90.0 * math.sqrt(max(rf, 1e-6) / 0.1)
                else:  # no line in the tile: the bare surface (the same floats as with al = 0)
                    rf = floor[3]
                    lim = consts[6]
            elif surf == 3:
                lab = labels[2]
                rf = consts[1]
                lim = consts[5]
            elif surf == 4:
                lab = labels[2]
                rf = f_refl[idx]
                lim = f_lim[idx]
            # bodies: kernels.body_cast, over the people the block may see
            best = ti
            kbest = -1
            for j in range(npc):
                p = pcand[j]
                if dx * p_u[p, 0] + dy * p_u[p, 1] + dz * p_u[p, 2] <= p_cos[p]:
                    continue
                for m in range(p_start[p], p_start[p + 1]):
                    k = p_order[m]
                    if dx * c_u[k, 0] + dy * c_u[k, 1] + dz * c_u[k, 2] <= c_cos[k]:
                        continue
                    tc = isect(ox, oy, oz, dx, dy, dz, a[k, 0], a[k, 1], a[k, 2], b[k, 0], b[k, 1], b[k, 2], r[k])
                    if tc < best:
                        best = tc
                        kbest = k
            if kbest >= 0:
                ti = best
                lab = owner[kbest]
                rf = c_refl[kbest]
                lim = c_lim[kbest]
                ci = _capsule_cos(ox + best * dx, oy + best * dy, oz + best * dz, dx, dy, dz, a[kbest, 0],
                                  a[kbest, 1], a[kbest, 2], b[kbest, 0], b[kbest, 1], b[kbest, 2])
            t[i], cosi[i], label[i], refl[i] = ti, ci, lab, rf
            # the numpy path's keep mask: finite, in range for the reflectivity, not grazing, not dropped
            ok = ti < _INF and ti <= lim  # lim: 90 sqrt(max(rf, 1e-6) / 0.1), the range the reflectivity allows
            ok = ok and ci >= consts[2] and u01[i] >= consts[3]
            keep[i] = ok
            kept += 1 if ok else 0
    return kept


@_jit
def write_returns(o, d, t, cosi, label, refl, keep, noise, clip_m, gain, R, cloud, labels_out):
    """The kept rays' points: range ``t`` plus the clipped ``noise`` (one per kept ray, in order), in the
    sensor frame (``R``: sensor to node rotation, applied transposed), intensity
    ``round(150 refl (0.85 + 0.15 cos) gain) / 255`` clipped to 0..255 first; float32 into ``cloud``."""
    ox, oy, oz = o[0], o[1], o[2]
    j = 0
    for i in range(d.shape[0]):
        if not keep[i]:
            continue
        tn = t[i] + min(max(noise[j], -clip_m), clip_m)
        vx = (ox + tn * d[i, 0]) - ox
        vy = (oy + tn * d[i, 1]) - oy
        vz = (oz + tn * d[i, 2]) - oz
        cloud[j, 0] = np.float32(vx * R[0, 0] + vy * R[1, 0] + vz * R[2, 0])
        cloud[j, 1] = np.float32(vx * R[0, 1] + vy * R[1, 1] + vz * R[2, 1])
        cloud[j, 2] = np.float32(vx * R[0, 2] + vy * R[1, 2] + vz * R[2, 2])
        inten = 150.0 * refl[i] * (0.85 + 0.15 * cosi[i]) * gain[j]
        cloud[j, 3] = np.float32(min(max(np.rint(inten), 0.0), 255.0) / 255.0)
        labels_out[j] = label[i]
        j += 1
