"""Bird's-eye clustering of what stands on the floor, and splitting of touching players.

Points (already above the floor) are binned into a BEV grid of ``cell_m`` cells. Occupied cells, closed
by ``close_cells``, form connected components (``scipy.ndimage.label``): everything that touches is one
component. Each component is then split into people at the peaks of the smoothed density of its
upper-body points (heights above ``upper_min_m``): heads and torsos of players in contact are separate
peaks even when their arms, shoulders or legs touch. A peak must be the maximum within
``peak_min_sep_m``, at least ``peak_rel`` of its component's strongest peak and carry at least
``peak_min_points`` upper-body points nearby; every point of the component goes to its nearest peak
(a Voronoi split in BEV), refined by a few k-means steps. No Python loop runs over points.

The grid's filters (closing, labelling, smoothing, local maxima) run on tiles: boxes around groups of
occupied cells, grown by the filters' reach, so that every cell outside them is empty with nothing within
reach; the result, components numbered as over the whole grid included, is the whole grid's
(``tiled_peak_maps``; a football pitch's grid is ~900k cells, its players' tiles a few percent of it).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from perception.detection.config import GeometricConfig

__all__ = ["BevGrid", "Segmentation", "segment_people"]


@dataclass(frozen=True)
class BevGrid:
    """An axis-aligned ground grid: cell (i, j) covers x0 + i*cell .. x0 + (i+1)*cell (same for y)."""

    x0: float
    y0: float
    cell: float
    nx: int
    ny: int

    @staticmethod
    def around(xmin: float, xmax: float, ymin: float, ymax: float, cell: float) -> BevGrid:
        nx = max(1, int(np.ceil((xmax - xmin) / cell)))
        ny = max(1, int(np.ceil((ymax - ymin) / cell)))
        return BevGrid(float(xmin), float(ymin), float(cell), nx, ny)

    def flat_index(self, xy: np.ndarray) -> np.ndarray:
        """(N, 2) points -> (N,) int64 flat cell index (points are clipped into the grid)."""
        ix = np.clip(((xy[:, 0] - self.x0) / self.cell).astype(np.int64), 0, self.nx - 1)
        iy = np.clip(((xy[:, 1] - self.y0) / self.cell).astype(np.int64), 0, self.ny - 1)
        return ix * self.ny + iy

    def cell_centers(self, flat: np.ndarray) -> np.ndarray:
        """(K,) flat indices -> (K, 2) cell centres."""
        ix, iy = np.divmod(np.asarray(flat, dtype=np.int64), self.ny)
        return np.stack([self.x0 + (ix + 0.5) * self.cell, self.y0 + (iy + 0.5) * self.cell], axis=1)


@dataclass
class Segmentation:
    """The result of `segment_people`."""

    person: np.ndarray  # (N,) int64 person index per point, -1 = in no person
    peaks: np.ndarray  # (P, 2) float64 BEV centre per person (refined peak)
    component: np.ndarray  # (P,) int64 connected component each person came from
    n_components: int  # components found (before splitting)


def _disk(radius: int) -> np.ndarray:
    r = np.arange(-radius, radius + 1)
    return (r[:, None] ** 2 + r[None, :] ** 2) <= radius * radius + radius  # a "round" square


def _assign(xy: np.ndarray, point_comp: np.ndarray, pxy: np.ndarray, pcomp: np.ndarray, n_comp: int,
            refine_iterations: int) -> tuple[np.ndarray, np.ndarray]:
    """Person index per point and the people's centres: the nearest centre of the same component, refined
    k-means style (the peaks sit on the densest side of a body; the means of the assigned points move to the
    bodies' middles)."""
    n_pk = len(pxy)
    per_comp = np.bincount(pcomp, minlength=n_comp + 1)
    first = np.full(n_comp + 1, -1, np.int64)
    first[pcomp[::-1]] = np.arange(n_pk - 1, -1, -1)  # a peak of each component
    person = np.where(per_comp[point_comp] == 1, first[point_comp], -1)
    multi = np.flatnonzero(per_comp[point_comp] > 1)  # only these need a nearest-centre search
    centres = pxy.copy()
    if multi.size:
        mxy = xy[multi]
        same = point_comp[multi][:, None] == pcomp[None, :]
        for _ in range(1 + max(0, refine_iterations)):
            dist = np.linalg.norm(mxy[:, None, :] - centres[None, :, :], axis=2)
            dist[~same] = np.inf
            person[multi] = np.argmin(dist, axis=1)
            cnt = np.bincount(person[multi], minlength=n_pk).astype(np.float64)
            has = cnt > 0
            for k in (0, 1):
                sums = np.bincount(person[multi], weights=mxy[:, k], minlength=n_pk)
                centres[has, k] = sums[has] / cnt[has]
    return person, centres


def _peak_maps(count: np.ndarray, dens: np.ndarray, cell: float, cfg: GeometricConfig
               ) -> tuple[np.ndarray, int, np.ndarray, np.ndarray]:
    """Components (labels, count) of the closed occupied cells of a grid of point ``count``s, and the
    smoothed upper-body density ``dens`` with its candidate peaks (bool)."""
    occ = count > 0
    if cfg.close_cells > 0:
        occ = ndimage.binary_dilation(occ, structure=_disk(cfg.close_cells))
    comp, n_comp = ndimage.label(occ)
    smooth = ndimage.gaussian_filter(dens, sigma=cfg.peak_sigma_m / cell, mode="constant")
    win = 2 * int(round(cfg.peak_min_sep_m / cell)) + 1
    local_max = smooth == ndimage.maximum_filter(smooth, size=win, mode="constant")
    near_win = 2 * int(round(0.25 / cell)) + 1
    near = ndimage.uniform_filter(dens, size=near_win, mode="constant") * float(near_win * near_win)
    return comp, n_comp, smooth, local_max & (smooth > 0) & (near >= cfg.peak_min_points - 0.5) & (comp > 0)


def _reach_cells(cell: float, cfg: GeometricConfig) -> int:
    """How far (cells) a point reaches into `_peak_maps`' outputs (Gaussian truncated at 4 sigma, then the
    peak window), plus one."""
    gauss = int(4.0 * cfg.peak_sigma_m / cell + 0.5)
    return max(gauss + int(round(cfg.peak_min_sep_m / cell)), int(round(0.25 / cell)), cfg.close_cells) + 1


def _tiles(ix: np.ndarray, iy: np.ndarray, grid: BevGrid, k: int) -> tuple[np.ndarray, np.ndarray]:
    """Disjoint boxes (T, 4) x0, x1, y0, y1 of the grid, each holding a group of occupied cells and every
    cell within ``k`` of them, and each cell's box (by coarse blocks of ``k`` cells, then merged)."""
    bx, by = ix // k, iy // k
    coarse = np.zeros((bx.max() + 1, by.max() + 1), bool)
    coarse[bx, by] = True
    eight = np.ones((3, 3), bool)
    lab, n = ndimage.label(ndimage.binary_dilation(coarse, structure=eight), structure=eight)
    group = lab[bx, by] - 1
    boxes = [[max(ix[m].min() - k, 0), min(ix[m].max() + k + 1, grid.nx), max(iy[m].min() - k, 0),
              min(iy[m].max() + k + 1, grid.ny)] for m in (group == g for g in range(n))]
    owner = list(range(n))
    merged = True
    while merged:
        merged = False
        for i in range(len(boxes)):
            for j in range(i + 1, len(boxes)):
                a, b = boxes[i], boxes[j]
                if a[0] < b[1] and b[0] < a[1] and a[2] < b[3] and b[2] < a[3]:
                    boxes[i] = [min(a[0], b[0]), max(a[1], b[1]), min(a[2], b[2]), max(a[3], b[3])]
                    del boxes[j]
                    owner = [i if o == j else o - (o > j) for o in owner]
                    merged = True
                    break
            if merged:
                break
    return np.array(boxes, dtype=np.int64), np.array(owner, dtype=np.int64)[group]


def tiled_peak_maps(flat: np.ndarray, up: np.ndarray, grid: BevGrid, cfg: GeometricConfig
                    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, int]:
    """`_peak_maps` of the whole grid computed on tiles around the occupied cells only (the rest of the grid
    is empty and far from every point, so it holds no component and no peak): each point's component
    (1..n), the candidate peaks' flat cells (ascending), their smoothed density and component, and n.
    Components are numbered as ``ndimage.label`` numbers them on the whole grid (by first cell in raster
    order).

    The tiles are laid side by side along x in one mosaic (one empty column between two), so that each
    filter runs once a frame: a tile's occupied cells are further than every filter's reach from its edges,
    so no filter carries anything from one tile into another, and the mosaic numbers components tile by
    tile, in each tile in its raster order, as the tiles one at a time would."""
    cells, inv = np.unique(flat, return_inverse=True)
    ix, iy = np.divmod(cells, grid.ny)
    boxes, cell_tile = _tiles(ix, iy, grid, _reach_cells(grid.cell, cfg))
    width, height = boxes[:, 1] - boxes[:, 0], boxes[:, 3] - boxes[:, 2]
    xo = np.r_[0, np.cumsum(width + 1)[:-1]]  # each tile's first mosaic column
    H = int(height.max())
    t = cell_tile[inv]
    loc = (flat // grid.ny - boxes[t, 0] + xo[t]) * H + (flat % grid.ny - boxes[t, 2])
    size = int(xo[-1] + width[-1]) * H
    count = np.bincount(loc, minlength=size).reshape(-1, H)
    dens = np.bincount(loc[up], minlength=size).reshape(-1, H).astype(np.float32)
    comp, n_comp, smooth, cand = _peak_maps(count, dens, grid.cell, cfg)
    comp, smooth = comp.ravel(), smooth.ravel()
    labels, first = np.unique(comp, return_index=True)
    order = np.argsort(_global_cells(first[labels > 0], xo, boxes, H, grid.ny), kind="stable")
    rank = np.zeros(n_comp + 1, np.int64)  # mosaic label -> raster rank on the whole grid
    rank[order + 1] = np.arange(1, n_comp + 1)
    c = np.flatnonzero(cand.ravel())
    pk, val, pcomp = _global_cells(c, xo, boxes, H, grid.ny), smooth[c], comp[c]
    by_cell = np.argsort(pk, kind="stable")
    return rank[comp[loc]], pk[by_cell], val[by_cell], rank[pcomp[by_cell]], n_comp


def _global_cells(f: np.ndarray, xo: np.ndarray, boxes: np.ndarray, H: int, ny: int) -> np.ndarray:
    """Flat cells of the whole grid of flat cells ``f`` of `tiled_peak_maps`' mosaic."""
    mx, my = np.divmod(f, H)
    t = np.searchsorted(xo, mx, side="right") - 1
    return (mx - xo[t] + boxes[t, 0]) * ny + my + boxes[t, 2]


def segment_people(xy: np.ndarray, height: np.ndarray, grid: BevGrid, cfg: GeometricConfig) -> Segmentation:
    """Cluster above-floor points into people.

    Args:
        xy: (N, 2) BEV positions (court frame) of points above the floor.
        height: (N,) height of each point above the floor (m).
        grid: the BEV grid covering the points.
        cfg: thresholds (cell, closing, peaks).

    Returns:
        A `Segmentation` (person index per point, peak positions).
    """
    n = xy.shape[0]
    if n == 0:
        return Segmentation(np.full(0, -1, np.int64), np.zeros((0, 2)), np.zeros(0, np.int64), 0)
    flat = grid.flat_index(xy)
    point_comp, pk, val, pcomp, n_comp = tiled_peak_maps(flat, height >= cfg.upper_min_m, grid, cfg)
    if pk.size == 0:
        return Segmentation(np.full(n, -1, np.int64), np.zeros((0, 2)), np.zeros(0, np.int64), n_comp)
    # relative strength within each component
    best = np.zeros(n_comp + 1, np.float32)
    np.maximum.at(best, pcomp, val)
    keep = val >= cfg.peak_rel * best[pcomp]
    pk, val, pcomp = pk[keep], val[keep], pcomp[keep]
    # non-maximum suppression over plateaus / near duplicates (few peaks: a small dense matrix)
    order = np.argsort(-val, kind="stable")
    pk, val, pcomp = pk[order], val[order], pcomp[order]
    pxy = grid.cell_centers(pk)
    d = np.linalg.norm(pxy[:, None, :] - pxy[None, :, :], axis=2)
    alive = np.ones(pk.size, bool)
    for i in range(pk.size):
        if alive[i]:
            alive[(d[i] < cfg.peak_min_sep_m) & (np.arange(pk.size) > i)] = False
    pxy, pcomp = pxy[alive], pcomp[alive]
    person, pxy = _assign(xy, point_comp, pxy, pcomp, n_comp, cfg.refine_iterations)
    return Segmentation(person, pxy, pcomp.astype(np.int64), n_comp)
