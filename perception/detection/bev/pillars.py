"""Point branch front end: points -> pillars -> a simple PointNet -> scatter to a BEV pseudo-image.

Each point (x, y, h, intensity) falls in one ground-grid cell (a pillar) of ``voxel_m``. Its 9 input
features are PointPillars': x, y, h, intensity, its offset from the mean of its pillar's points (3) and
from the pillar's centre (2). A shared Linear + BatchNorm + ReLU maps them to C channels and a per-pillar
max (``scatter_reduce(amax)``) gives the pillar's feature, written to its cell of a (C, NX, NY) image.
No cap on points per pillar is needed: the max runs over however many there are.
"""

from __future__ import annotations

import torch
from torch import nn

__all__ = ["PillarFeatureNet"]


class PillarFeatureNet(nn.Module):
    """Points -> (B, C, NX, NY) pseudo-image.

    Args:
        channels: output channels C.
        nx, ny: grid size; x0, y0: grid origin (m); voxel: cell size (m).
    """

    def __init__(self, channels: int, nx: int, ny: int, x0: float, y0: float, voxel: float):
        super().__init__()
        self.nx, self.ny, self.x0, self.y0, self.voxel = nx, ny, x0, y0, voxel
        self.channels = channels
        self.linear = nn.Linear(9, channels, bias=False)
        self.norm = nn.BatchNorm1d(channels)

    def forward(self, points: torch.Tensor, batch: torch.Tensor, batch_size: int) -> torch.Tensor:
        """Args: points (N, 4) x, y, h, intensity (inside the grid); batch (N,) sample index.
        Returns: (batch_size, C, NX, NY)."""
        ix = ((points[:, 0] - self.x0) / self.voxel).long().clamp(0, self.nx - 1)
        iy = ((points[:, 1] - self.y0) / self.voxel).long().clamp(0, self.ny - 1)
        cells = self.nx * self.ny
        flat = batch.long() * cells + ix * self.ny + iy  # (N,) pillar index over the batch
        total = batch_size * cells
        ones = torch.ones_like(points[:, 0])
        cnt = torch.zeros(total, device=points.device).index_add_(0, flat, ones).clamp_min(1.0)
        mean = torch.zeros(total, 3, device=points.device).index_add_(0, flat, points[:, :3]) / cnt[:, None]
        cx = self.x0 + (ix.float() + 0.5) * self.voxel
        cy = self.y0 + (iy.float() + 0.5) * self.voxel
        feats = torch.cat([points, points[:, :3] - mean[flat],
                           torch.stack([points[:, 0] - cx, points[:, 1] - cy], dim=1)], dim=1)
        x = torch.relu(self.norm(self.linear(feats)))
        out = torch.zeros(total, self.channels, device=points.device, dtype=x.dtype)
        out = out.scatter_reduce(0, flat[:, None].expand(-1, self.channels), x, reduce="amax", include_self=True)
        return out.view(batch_size, self.nx, self.ny, self.channels).permute(0, 3, 1, 2).contiguous()
