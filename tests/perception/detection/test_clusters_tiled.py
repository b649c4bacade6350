"""The tiled peak maps of `segment_people` against the same filters run over the whole BEV grid."""

import numpy as np
import pytest
from scipy import ndimage

from perception.detection.clusters import BevGrid, tiled_peak_maps
from perception.detection.config import GeometricConfig


def _whole_grid(flat, up, grid, cfg):
    """Components of the closed occupied cells and candidate peaks, every filter over the whole grid."""
    size = grid.nx * grid.ny
    occ = np.bincount(flat, minlength=size).reshape(grid.nx, grid.ny) > 0
    r = np.arange(-cfg.close_cells, cfg.close_cells + 1)
    disk = r[:, None] ** 2 + r[None, :] ** 2 <= cfg.close_cells ** 2 + cfg.close_cells
    comp, n = ndimage.label(ndimage.binary_dilation(occ, structure=disk) if cfg.close_cells else occ)
    dens = np.bincount(flat[up], minlength=size).reshape(grid.nx, grid.ny).astype(np.float32)
    smooth = ndimage.gaussian_filter(dens, sigma=cfg.peak_sigma_m / grid.cell, mode="constant")
    win = 2 * int(round(cfg.peak_min_sep_m / grid.cell)) + 1
    near_win = 2 * int(round(0.25 / grid.cell)) + 1
    near = ndimage.uniform_filter(dens, size=near_win, mode="constant") * float(near_win ** 2)
    cand = (smooth == ndimage.maximum_filter(smooth, size=win, mode="constant")) & (smooth > 0) & (
        near >= cfg.peak_min_points - 0.5) & (comp > 0)
    pk = np.flatnonzero(cand.ravel())
    return comp.ravel()[flat], pk, smooth.ravel()[pk], comp.ravel()[pk], n


def _scene(rng, n_people, spread, grid):
    """People as point blobs (some touching, some at the grid's edges, a row of them 0.35-1.6 m apart, so
    that one's smoothed density reaches the next) and a few stray points."""
    row = np.array([-5.0, 3.0]) + np.arange(8)[:, None] * [rng.uniform(0.35, 1.6), rng.uniform(-0.3, 0.3)]
    centres = np.concatenate([row, rng.uniform([grid.x0, grid.y0], [grid.x0 + grid.nx * grid.cell * spread,
                                                                grid.y0 + grid.ny * grid.cell * spread],
                                          (n_people, 2)),
                              [[grid.x0 + 0.05, grid.y0 + 0.05], [grid.x0 + grid.nx * grid.cell - 0.05, grid.y0]]])
    pts = np.concatenate([c + rng.normal(0, rng.uniform(0.08, 0.3), (int(rng.integers(5, 400)), 2))
                          for c in centres] + [rng.uniform([grid.x0, grid.y0], [grid.x0 + grid.nx * grid.cell,
                                                                                grid.y0 + grid.ny * grid.cell], (9, 2))])
    return pts, rng.random(len(pts)) < 0.6


@pytest.mark.parametrize("seed", range(10))
def test_tiled_peak_maps_equal_the_whole_grid(seed):
    rng = np.random.default_rng(seed)
    grid = BevGrid.around(-20.0, 20.0, -12.0, 12.0, 0.1)
    cfg = GeometricConfig(close_cells=int(seed % 3), peak_sigma_m=float(rng.uniform(0.08, 0.3)),
                          peak_min_sep_m=float(rng.uniform(0.2, 0.5)), peak_min_points=int(rng.integers(1, 15)))
    pts, up = _scene(rng, int(rng.integers(1, 40)), [1.0, 0.3, 0.05][seed % 3], grid)
    flat = grid.flat_index(pts)
    got, ref = tiled_peak_maps(flat, up, grid, cfg), _whole_grid(flat, up, grid, cfg)
    assert got[4] == ref[4] and ref[4] > 0
    for g, r in zip(got[:4], ref[:4], strict=True):
        assert g.dtype.kind == r.dtype.kind and np.array_equal(g, r)
    assert len(ref[1]) > 0


def test_tiles_reach_as_far_as_the_filters():
    """Two players at every separation around the filters' reach (a wide Gaussian): a tile cut too tight
    would lose the other's tail of smoothed density at a peak."""
    rng = np.random.default_rng(7)
    grid = BevGrid.around(-6.0, 6.0, -4.0, 4.0, 0.1)
    cfg = GeometricConfig(close_cells=1, peak_sigma_m=0.3, peak_min_sep_m=0.4, peak_min_points=3)
    for d in np.arange(0.3, 2.6, 0.1):
        pts = np.concatenate([rng.normal(0, 0.1, (300, 2)), rng.normal(0, 0.1, (200, 2)) + [d, 0.0]])
        flat = grid.flat_index(pts)
        got, ref = tiled_peak_maps(flat, np.ones(len(pts), bool), grid, cfg), _whole_grid(
            flat, np.ones(len(pts), bool), grid, cfg)
        assert got[4] == ref[4] and all(np.array_equal(g, r) for g, r in zip(got[:4], ref[:4], strict=True)), d


def test_a_grid_full_of_points():
    """Tiles clipped at the grid's edges with no empty cell in them."""
    grid = BevGrid.around(0.0, 0.5, 0.0, 0.3, 0.1)
    pts = np.stack(np.meshgrid(np.arange(5) * 0.1 + 0.05, np.arange(3) * 0.1 + 0.05), axis=-1).reshape(-1, 2)
    pts = np.repeat(pts, 4, axis=0)
    cfg = GeometricConfig(close_cells=0, peak_min_points=1)
    flat = grid.flat_index(pts)
    got, ref = tiled_peak_maps(flat, np.ones(len(pts), bool), grid, cfg), _whole_grid(
        flat, np.ones(len(pts), bool), grid, cfg)
    assert got[4] == ref[4] == 1 and all(np.array_equal(g, r) for g, r in zip(got[:4], ref[:4], strict=True))
