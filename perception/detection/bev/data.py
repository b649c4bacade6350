"""Frames -> network inputs and training targets (numpy; torch tensors only in `collate`).

Inputs: the merged cloud (checked, `perception.detection.geometric.check_cloud`), its floor fitted
(`perception.detection.floor`) and points kept inside the grid from ``MIN_HEIGHT_M`` (5 cm) above
the floor up to the top of the config's ``z_range``, as (x, y, height, intensity / 150); the views resized to ``image_size``.

Targets: every cell whose centre is within ``POS_RADIUS_M`` of a ground-truth centre is a regression
cell (the nearest player's), with box targets dx, dy (centre offset from the cell centre, in cells), cz,
log l, log w, log h, sin yaw, cos yaw and the direction bin (yaw in [0, pi) -> 0, else 1; -1 elsewhere).
The score target is either those same cells set to 1 (``sigma_m = 0``: session 1's binary discs) or a
CenterNet heat map (``sigma_m > 0``): ``max_p exp(-d_p^2 / (2 sigma^2))`` over players p, with exactly 1
on each player's nearest cell — one sharp peak per player, so two players 0.5 m apart give two peaks
instead of one merged plateau.
"""

from __future__ import annotations

import logging
import sys
from dataclasses import dataclass

import cv2
import numpy as np
import torch

from perception.detection.bev.network import BevGridSpec
from perception.detection.config import BevConfig
from perception.detection.floor import fit_floor
from perception.detection.geometric import check_cloud
from perception.errors import PipelineError, SensorFileError
from perception.types import Rig, SensorFrame

__all__ = ["Sample", "prepare_points", "prepare_images", "make_targets", "load_samples", "collate",
           "POS_RADIUS_M", "MIN_HEIGHT_M"]

log = logging.getLogger(__name__)

POS_RADIUS_M = 0.2
MIN_HEIGHT_M = 0.05  # points lower than this above the fitted floor are floor


@dataclass
class Sample:
    """One training / inference frame."""

    points: np.ndarray  # (N, 4) float32 x, y, h, intensity
    images: np.ndarray | None  # (M, 3, H, W) uint8 (RGB) or None
    view_ok: np.ndarray  # (M,) float32
    gt_boxes: np.ndarray  # (P, 7) float64 (empty at inference)
    t_cls: np.ndarray | None = None  # (1, NX, NY) float32
    t_reg: np.ndarray | None = None  # (8, NX, NY) float32
    t_dir: np.ndarray | None = None  # (NX, NY) int64, -1 off positives


def prepare_points(frame: SensorFrame, cfg: BevConfig) -> np.ndarray:
    """The frame's points as network input, (N, 4) float32.

    Raises:
        PipelineError: a corrupt cloud or no floor.
    """
    cloud = check_cloud(frame)
    g = BevGridSpec.from_config(cfg)
    if len(cloud) < 50:
        return np.zeros((0, 4), np.float32)
    floor = fit_floor(cloud[:, :3], seed=frame.frame_id)
    h = floor.height(cloud)
    keep = ((h > MIN_HEIGHT_M) & (h < cfg.z_range[1]) & (cloud[:, 0] > g.x0) & (cloud[:, 0] < g.x1)
            & (cloud[:, 1] > g.y0) & (cloud[:, 1] < g.y1))
    out = np.empty((int(keep.sum()), 4), np.float32)
    out[:, :2] = cloud[keep, :2]
    out[:, 2] = h[keep]
    out[:, 3] = np.clip(cloud[keep, 3] / 150.0, 0.0, 2.0)
    return out


def prepare_images(frame: SensorFrame, rig: Rig, cfg: BevConfig) -> tuple[np.ndarray, np.ndarray]:
    """The views in the rig's camera order, resized: ((M, 3, H, W) uint8 RGB, (M,) float32 present)."""
    w, h = cfg.image_size
    m = cfg.max_views
    out = np.zeros((m, 3, h, w), np.uint8)
    ok = np.zeros(m, np.float32)
    for k, cam in enumerate(rig.cameras[:m]):
        img = frame.images.get(cam.camera_id)
        if img is None or img.ndim != 3 or img.shape[2] != 3:
            continue
        small = cv2.resize(img, (w, h), interpolation=cv2.INTER_AREA)
        out[k] = small[:, :, ::-1].transpose(2, 0, 1)
        ok[k] = 1.0
    return out, ok


def make_targets(boxes: np.ndarray, grid: BevGridSpec,
                 sigma_m: float = 0.0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Ground-truth boxes (P, 7) -> (t_cls (1, NX, NY), t_reg (8, NX, NY), t_dir (NX, NY)).

    Args:
        boxes: (P, 7) cx, cy, cz, l, w, h, yaw.
        grid: the network's ground grid.
        sigma_m: 0: binary score targets on the regression cells; > 0: a Gaussian heat map of this
            width (m) with 1 on each player's nearest cell (see the module docstring).

    Returns:
        Score targets in [0, 1], box targets, direction bins (-1 off the regression cells).
    """
    t_cls = np.zeros((1, grid.nx, grid.ny), np.float32)
    t_reg = np.zeros((8, grid.nx, grid.ny), np.float32)
    t_dir = np.full((grid.nx, grid.ny), -1, np.int64)
    best = np.full((grid.nx, grid.ny), np.inf)
    r = int(np.ceil(POS_RADIUS_M / grid.voxel)) + 1
    for b in np.asarray(boxes, dtype=np.float64).reshape(-1, 7):
        win = _window(b, grid, r)
        if win is None:
            continue
        fi, fj, ci, cj = win
        d = np.hypot((ci - fi) * grid.voxel, (cj - fj) * grid.voxel)
        sel = (d <= POS_RADIUS_M) & (d < best[ci, cj])
        if not sel.any():  # a centre between cells: its nearest cell
            sel = d == d.min()
        ci, cj, d = ci[sel], cj[sel], d[sel]
        best[ci, cj] = d
        t_cls[0, ci, cj] = 1.0
        yaw = float(np.arctan2(np.sin(b[6]), np.cos(b[6])))
        t_reg[:, ci, cj] = np.array([fi, fj, b[2], np.log(max(b[3], 0.05)), np.log(max(b[4], 0.05)),
                                    np.log(max(b[5], 0.05)), np.sin(yaw), np.cos(yaw)], np.float32)[:, None]
        t_reg[0, ci, cj] = fi - ci
        t_reg[1, ci, cj] = fj - cj
        t_dir[ci, cj] = int(np.mod(yaw, 2 * np.pi) >= np.pi)
    if sigma_m > 0:
        t_cls = _heatmap(boxes, grid, sigma_m)
    return t_cls, t_reg, t_dir


def _window(b: np.ndarray, grid: BevGridSpec, r: int):
    """A box centre in fractional cell units and the cell indices within ``r`` cells of it (None: off grid)."""
    fi = (b[0] - grid.x0) / grid.voxel - 0.5
    fj = (b[1] - grid.y0) / grid.voxel - 0.5
    i0, j0 = int(round(fi)), int(round(fj))
    ii = np.arange(max(0, i0 - r), min(grid.nx, i0 + r + 1))
    jj = np.arange(max(0, j0 - r), min(grid.ny, j0 + r + 1))
    if ii.size == 0 or jj.size == 0:
        return None
    ci, cj = np.meshgrid(ii, jj, indexing="ij")
    return fi, fj, ci, cj


def _heatmap(boxes: np.ndarray, grid: BevGridSpec, sigma_m: float) -> np.ndarray:
    """(1, NX, NY) CenterNet heat: the max over players of a Gaussian, exactly 1 on each nearest cell."""
    heat = np.zeros((grid.nx, grid.ny), np.float32)
    r = int(np.ceil(3 * sigma_m / grid.voxel))
    for b in np.asarray(boxes, dtype=np.float64).reshape(-1, 7):
        win = _window(b, grid, r)
        if win is None:
            continue
        fi, fj, ci, cj = win
        d2 = ((ci - fi) ** 2 + (cj - fj) ** 2) * grid.voxel ** 2
        g = np.exp(-d2 / (2 * sigma_m ** 2)).astype(np.float32)
        g[np.unravel_index(np.argmin(d2), d2.shape)] = 1.0
        heat[ci, cj] = np.maximum(heat[ci, cj], g)
    return heat[None]


def load_samples(dirs: list[str], cfg: BevConfig, limit: int | None = None,
                 progress: bool = True) -> tuple[list[Sample], list[str], Rig]:
    """Read sequence directories into samples (with targets).

    Returns:
        (samples, the directory each came from, the rig of the first directory).

    Raises:
        SensorFileError: a directory is not a dataset or has no ground truth.
    """
    from perception.io.dataset import open_dataset

    grid = BevGridSpec.from_config(cfg)
    samples, origin, rig = [], [], None
    for d in dirs:
        ds = open_dataset(d)
        if not ds.has_ground_truth:
            raise SensorFileError(d, "has no ground truth; training needs simulator sequences")
        rig = rig or ds.rig
        n = 0
        for frame, gt in ds.iter_frames():
            if limit is not None and n >= limit:
                break
            try:
                pts = prepare_points(frame, cfg)
            except PipelineError as exc:
                log.warning("skipping frame %d of %s: %s", frame.frame_id, d, exc)
                continue
            imgs, ok = prepare_images(frame, ds.rig, cfg) if cfg.image_branch else (None, np.zeros(cfg.max_views))
            boxes = np.asarray(gt.boxes, dtype=np.float64).reshape(-1, 7)
            t_cls, t_reg, t_dir = make_targets(boxes, grid, cfg.heatmap_sigma_m)
            samples.append(Sample(pts, imgs, ok.astype(np.float32), boxes, t_cls, t_reg, t_dir))
            origin.append(str(d))
            n += 1
            if progress and n % 20 == 0:
                print(f"train detector: read {n} frames of {d}", file=sys.stderr, flush=True)
    if rig is None:
        raise SensorFileError(",".join(dirs) or "--data", "no frames read")
    return samples, origin, rig


def collate(samples: list[Sample], device: str | torch.device = "cpu") -> dict:
    """Stack samples into the network's batch inputs (and targets when present)."""
    pts = [torch.from_numpy(s.points) for s in samples]
    batch = torch.cat([torch.full((len(p),), i, dtype=torch.int64) for i, p in enumerate(pts)])
    out = {"points": torch.cat(pts).to(device), "batch": batch.to(device), "batch_size": len(samples)}
    if samples[0].images is not None:
        out["images"] = (torch.from_numpy(np.stack([s.images for s in samples])).float() / 255.0).to(device)
        out["view_ok"] = torch.from_numpy(np.stack([s.view_ok for s in samples])).to(device)
    if samples[0].t_cls is not None:
        out["t_cls"] = torch.from_numpy(np.stack([s.t_cls for s in samples])).to(device)
        out["t_reg"] = torch.from_numpy(np.stack([s.t_reg for s in samples])).to(device)
        out["t_dir"] = torch.from_numpy(np.stack([s.t_dir for s in samples])).to(device)
    return out
