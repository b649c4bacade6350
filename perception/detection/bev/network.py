"""The multimodal BEV network: pillar point branch + projected image branch, fused by concatenation in
BEV, a top-down / deconvolution backbone and a centre-based head.

    points -> PillarFeatureNet -> (C_p, NX, NY) --+
    views  -> ResNetLite -> grid_sample to BEV --+--> concat -> BevBackbone -> CenterHead
              (M x C_i) + X-Y coordinate maps ---+

Without the image branch (``image_branch: false``) the X-Y maps are still concatenated. The grid is the
config's ``x_range`` x ``y_range`` at ``voxel_m``; its size is rounded up to a multiple of 4 (the
backbone's two stride-2 stages).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch
from torch import nn

from perception.detection.bev.backbone import BevBackbone
from perception.detection.bev.head import CenterHead
from perception.detection.bev.image_branch import ImageToBev, projection_grids
from perception.detection.bev.pillars import PillarFeatureNet
from perception.detection.config import BevConfig
from perception.geometry.camera import Camera

__all__ = ["BevGridSpec", "BevNet"]


@dataclass(frozen=True)
class BevGridSpec:
    """The network's ground grid."""

    x0: float
    y0: float
    voxel: float
    nx: int
    ny: int

    @staticmethod
    def from_config(cfg: BevConfig) -> BevGridSpec:
        mult = 2 ** (len(cfg.backbone_channels) - 1)
        nx = int(np.ceil((cfg.x_range[1] - cfg.x_range[0]) / cfg.voxel_m / mult)) * mult
        ny = int(np.ceil((cfg.y_range[1] - cfg.y_range[0]) / cfg.voxel_m / mult)) * mult
        return BevGridSpec(float(cfg.x_range[0]), float(cfg.y_range[0]), float(cfg.voxel_m), nx, ny)

    @property
    def x_centres(self) -> np.ndarray:
        return self.x0 + (np.arange(self.nx) + 0.5) * self.voxel

    @property
    def y_centres(self) -> np.ndarray:
        return self.y0 + (np.arange(self.ny) + 0.5) * self.voxel

    @property
    def x1(self) -> float:
        return self.x0 + self.nx * self.voxel

    @property
    def y1(self) -> float:
        return self.y0 + self.ny * self.voxel


class BevNet(nn.Module):
    """The whole network (see the module docstring).

    Args:
        cfg: the shape; cameras: the rig's cameras (projection grids; weights do not depend on them).
    """

    def __init__(self, cfg: BevConfig, cameras: tuple[Camera, ...] = ()):
        super().__init__()
        self.cfg = cfg
        self.grid = BevGridSpec.from_config(cfg)
        g = self.grid
        self.pillars = PillarFeatureNet(cfg.pillar_channels, g.nx, g.ny, g.x0, g.y0, g.voxel)
        cin = cfg.pillar_channels
        if cfg.image_branch:
            self.images = ImageToBev(tuple(cfg.image_width), cfg.image_channels, cfg.max_views)
            cin += self.images.out_channels
        else:
            self.images = None
            cin += 2
        self.backbone = BevBackbone(cin, tuple(cfg.backbone_channels), cfg.up_channels)
        self.head = CenterHead(self.backbone.out_channels)
        gx, gy = np.meshgrid(g.x_centres, g.y_centres, indexing="ij")
        coords = np.stack([gx / max(abs(g.x0), 1.0), gy / max(abs(g.y0), 1.0)]).astype(np.float32)
        self.register_buffer("coords", torch.from_numpy(coords), persistent=False)
        self.set_cameras(cameras)

    def set_cameras(self, cameras: tuple[Camera, ...]) -> None:
        """(Re)compute the projection grids for a rig's cameras."""
        grid, valid = projection_grids(tuple(cameras), self.grid.x_centres, self.grid.y_centres, 0.0,
                                       self.cfg.max_views)
        dev = self.coords.device
        self.register_buffer("proj_grid", torch.from_numpy(grid).to(dev), persistent=False)
        self.register_buffer("proj_valid", torch.from_numpy(valid.astype(np.float32)).to(dev), persistent=False)

    def forward(self, points: torch.Tensor, batch: torch.Tensor, batch_size: int,
                images: torch.Tensor | None = None, view_ok: torch.Tensor | None = None):
        """Args: points (N, 4) x, y, h, intensity; batch (N,) int64; images (B, M, 3, H, W) float [0, 1];
        view_ok (B, M) float. Returns the head's (cls, reg, dir) maps."""
        x = self.pillars(points, batch, batch_size)
        if self.images is not None:
            if images is None:
                raise ValueError("this network has an image branch: pass images")
            valid = self.proj_valid
            if view_ok is not None:  # a missing view contributes nothing
                f = self.images(images, self.proj_grid, valid, self.coords)
                m, c = self.cfg.max_views, self.cfg.image_channels
                mask = view_ok[:, :, None, None, None].expand(-1, -1, c, 1, 1).reshape(batch_size, m * c, 1, 1)
                f = torch.cat([f[:, : m * c] * mask, f[:, m * c:]], dim=1)
            else:
                f = self.images(images, self.proj_grid, valid, self.coords)
            x = torch.cat([x, f], dim=1)
        else:
            x = torch.cat([x, self.coords[None].expand(batch_size, -1, -1, -1)], dim=1)
        return self.head(self.backbone(x))
