"""2D-pose heatmaps per view and their back-projection into the voxel cube (VoxelPose style).

For one player and one view, the 15 detected 2D joints become Gaussian heatmaps (peak = the joint's
confidence, sigma = ``sigma_m`` metres at the player's depth, in pixels ``sigma_m * fx / depth``),
rendered on an ``S x S`` crop that covers the projection of the cube. Every voxel centre is projected
into the view with the full camera model (pinhole + k1, k2, p1, p2, k3; `perception.geometry.camera`),
the crop is sampled bilinearly there (``grid_sample``, ``align_corners=True``), and the samples are
averaged over the views in which the voxel lands inside the image, then clamped to [0, 1]:

    V_j(x) = clamp( sum_v [x inside v] * H_vj(pi_v(x)) / max(1, sum_v [x inside v]), 0, 1 )

Batched over players (``B``) and views (``V``) in torch.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import torch
import torch.nn.functional as F

from perception.geometry.camera import Camera
from perception.skeleton import NUM_JOINTS

__all__ = ["CameraTensors", "project_points", "backproject_heatmaps", "render_heatmaps"]


class CameraTensors:
    """The calibration of V cameras as float32 tensors (for batched projection)."""

    def __init__(self, cameras: Sequence[Camera]):
        self.cameras = tuple(cameras)
        self.K = torch.tensor(np.stack([c.K for c in cameras]), dtype=torch.float32)  # (V, 3, 3)
        self.R = torch.tensor(np.stack([c.R for c in cameras]), dtype=torch.float32)  # (V, 3, 3)
        self.T = torch.tensor(np.stack([c.T for c in cameras]), dtype=torch.float32)  # (V, 3)
        self.dist = torch.tensor(np.stack([c.dist for c in cameras]), dtype=torch.float32)  # (V, 5)
        self.size = torch.tensor([[c.width, c.height] for c in cameras], dtype=torch.float32)  # (V, 2)

    def __len__(self) -> int:
        return len(self.cameras)


def project_points(cams: CameraTensors, points: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """Project world points into every view with the full distortion model (as ``Camera.project``).

    Args:
        cams: V cameras.
        points: (B, N, 3) world points.

    Returns:
        uv (B, V, N, 2) pixels and depth (B, V, N) (<= 0: behind the camera).
    """
    pc = torch.einsum("vij,bnj->bvni", cams.R, points) + cams.T[None, :, None, :]
    z = pc[..., 2]
    zs = torch.where(z.abs() < 1e-9, torch.full_like(z, 1e-9), z)
    x, y = pc[..., 0] / zs, pc[..., 1] / zs
    d = cams.dist[None, :, None, :]
    k1, k2, p1, p2, k3 = d[..., 0], d[..., 1], d[..., 2], d[..., 3], d[..., 4]
    r2 = x * x + y * y
    radial = 1 + r2 * (k1 + r2 * (k2 + r2 * k3))
    xd = x * radial + 2 * p1 * x * y + p2 * (r2 + 2 * x * x)
    yd = y * radial + p1 * (r2 + 2 * y * y) + 2 * p2 * x * y
    K = cams.K[None, :, None]
    u = K[..., 0, 0] * xd + K[..., 0, 1] * yd + K[..., 0, 2]
    v = K[..., 1, 1] * yd + K[..., 1, 2]
    return torch.stack([u, v], dim=-1), z


def render_heatmaps(pose2d: torch.Tensor, window: torch.Tensor, sigma_px: torch.Tensor, size: int) -> torch.Tensor:
    """Gaussian heatmaps of 2D joints on crops.

    Args:
        pose2d: (M, 15, 3) x, y, confidence (confidence 0 = missing -> an empty heatmap).
        window: (M, 4) crop x0, y0, x1, y1 in image pixels (pixel ``i`` of the crop sits at
            ``x0 + i * (x1 - x0) / (size - 1)``).
        sigma_px: (M,) Gaussian sigma in image pixels.
        size: crop side S.

    Returns:
        (M, 15, S, S) float32 heatmaps, peak = confidence.
    """
    t = torch.linspace(0.0, 1.0, size)
    xs = window[:, 0:1] + t[None] * (window[:, 2:3] - window[:, 0:1])  # (M, S)
    ys = window[:, 1:2] + t[None] * (window[:, 3:4] - window[:, 1:2])
    s2 = (2.0 * sigma_px**2)[:, None, None]
    gx = torch.exp(-((xs[:, None, :] - pose2d[:, :, 0:1]) ** 2) / s2)  # (M, 15, S)
    gy = torch.exp(-((ys[:, None, :] - pose2d[:, :, 1:2]) ** 2) / s2)
    return gy[..., :, None] * gx[..., None, :] * pose2d[:, :, 2, None, None]


def backproject_heatmaps(pose2d: np.ndarray | torch.Tensor, centres: np.ndarray | torch.Tensor, cams: CameraTensors,
                         cube_m: float, resolution: int, sigma_m: float = 0.06, crop_px: int = 48) -> torch.Tensor:
    """Back-project per-view 2D-pose heatmaps into each player's voxel cube.

    Args:
        pose2d: (B, V, 15, 3) per player and view x, y, confidence (a view that does not see the player:
            all zeros).
        centres: (B, 3) cube centres (court frame).
        cams: the V cameras, in the order of ``pose2d``'s view axis.
        cube_m: cube edge (m).
        resolution: R.
        sigma_m: heatmap sigma in metres at the player's depth.
        crop_px: crop side S the heatmaps are rendered at.

    Returns:
        (B, 15, R, R, R) float32 in [0, 1], axis order x, y, z.
    """
    pose2d = torch.as_tensor(pose2d, dtype=torch.float32)
    centres = torch.as_tensor(centres, dtype=torch.float32)
    B, V = pose2d.shape[:2]
    R = resolution
    if B == 0:
        return torch.zeros((0, NUM_JOINTS, R, R, R))
    axis = torch.linspace(-cube_m / 2, cube_m / 2, R)
    grid = torch.stack(torch.meshgrid(axis, axis, axis, indexing="ij"), dim=-1).reshape(1, -1, 3)
    vox = grid + centres[:, None, :]  # (B, R^3, 3)
    uv, depth = project_points(cams, vox)  # (B, V, N, 2), (B, V, N)
    size = cams.size[None, :, None, :]
    inside = (depth > 1e-3) & (uv >= 0).all(-1) & (uv < size).all(-1)
    # crop windows: the projection of the cube's 8 corners, squared
    corners = torch.tensor([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)],
                           dtype=torch.float32) * (cube_m / 2)
    cuv, cdepth = project_points(cams, corners[None] + centres[:, None, :])  # (B, V, 8, 2)
    lo, hi = cuv.min(dim=2).values, cuv.max(dim=2).values
    mid, half = 0.5 * (lo + hi), 0.5 * (hi - lo).max(dim=-1).values.clamp(min=1.0)
    window = torch.cat([mid - half[..., None], mid + half[..., None]], dim=-1)  # (B, V, 4)
    _, cdepth_c = project_points(cams, centres[:, None, :])
    fx = cams.K[:, 0, 0][None, :]
    sigma_px = sigma_m * fx / cdepth_c[..., 0].clamp(min=0.1)  # (B, V)
    heat = render_heatmaps(pose2d.reshape(B * V, NUM_JOINTS, 3), window.reshape(B * V, 4),
                           sigma_px.reshape(B * V), crop_px)  # (BV, 15, S, S)
    w = window.reshape(B, V, 1, 4)
    g = torch.stack([2 * (uv[..., 0] - w[..., 0]) / (w[..., 2] - w[..., 0]) - 1,
                     2 * (uv[..., 1] - w[..., 1]) / (w[..., 3] - w[..., 1]) - 1], dim=-1)  # (B, V, N, 2)
    sampled = F.grid_sample(heat, g.reshape(B * V, 1, -1, 2), mode="bilinear", padding_mode="zeros",
                            align_corners=True)  # (BV, 15, 1, N)
    sampled = sampled.reshape(B, V, NUM_JOINTS, -1)
    ins = inside.to(torch.float32)[:, :, None, :]
    vol = (sampled * ins).sum(dim=1) / ins.sum(dim=1).clamp(min=1.0)
    return vol.clamp(0.0, 1.0).reshape(B, NUM_JOINTS, R, R, R)
