"""Image branch: a ResNet-18-style CNN (own definition, random init) shared over the M views, and the
projection of each view's feature map onto the BEV ground grid through its calibration.

CNN: a 7x7 stride-2 stem and a max-pool, then four stages of two BasicBlocks each (3x3 convs with an
identity / 1x1 shortcut), strides 1, 2, 2, 2 — ResNet-18's layout, with widths from the config (the small
config: 16, 24, 32, 48 instead of 64 ... 512). The stride-8 map of stage 2 and the up-sampled stride-32
map of stage 4 are concatenated and reduced (1x1) to ``image_channels``.

Projection (flat floor): the centre of every BEV cell, at height ``plane_z`` above the floor, is
projected into each camera with the full distortion model; the feature map is sampled there
bilinearly (``grid_sample``) and zeroed where the point is behind the camera or outside the image. The
sampling grids depend only on the rig, so they are computed once (`projection_grids`). The M maps are
concatenated with the X-Y coordinate maps: M x C + 2 channels.
"""

from __future__ import annotations

import numpy as np
import torch
import torch.nn.functional as F
from torch import nn

from perception.geometry.camera import Camera

__all__ = ["BasicBlock", "ResNetLite", "projection_grids", "ImageToBev"]


class BasicBlock(nn.Module):
    """ResNet's basic block: conv-bn-relu-conv-bn + shortcut, relu."""

    def __init__(self, cin: int, cout: int, stride: int):
        super().__init__()
        self.conv1 = nn.Conv2d(cin, cout, 3, stride, 1, bias=False)
        self.bn1 = nn.BatchNorm2d(cout)
        self.conv2 = nn.Conv2d(cout, cout, 3, 1, 1, bias=False)
        self.bn2 = nn.BatchNorm2d(cout)
        self.short = (nn.Sequential(nn.Conv2d(cin, cout, 1, stride, bias=False), nn.BatchNorm2d(cout))
                      if stride != 1 or cin != cout else nn.Identity())

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        y = torch.relu(self.bn1(self.conv1(x)))
        return torch.relu(self.bn2(self.conv2(y)) + self.short(x))


class ResNetLite(nn.Module):
    """ResNet-18 layout (2 BasicBlocks x 4 stages) with configurable widths; (B, 3, H, W) ->
    (B, out_channels, H/8, W/8)."""

    def __init__(self, widths: tuple[int, ...] = (16, 24, 32, 48), out_channels: int = 16):
        super().__init__()
        w = list(widths)
        self.stem = nn.Sequential(nn.Conv2d(3, w[0], 7, 2, 3, bias=False), nn.BatchNorm2d(w[0]), nn.ReLU(True),
                                  nn.MaxPool2d(3, 2, 1))
        stages, prev = [], w[0]
        for k, c in enumerate(w):
            stride = 1 if k == 0 else 2
            stages.append(nn.Sequential(BasicBlock(prev, c, stride), BasicBlock(c, c, 1)))
            prev = c
        self.stages = nn.ModuleList(stages)
        self.reduce = nn.Sequential(nn.Conv2d(w[1] + w[-1], out_channels, 1, bias=False),
                                    nn.BatchNorm2d(out_channels), nn.ReLU(True))
        self.out_channels = out_channels

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        x = self.stem(x)
        feats = []
        for stage in self.stages:
            x = stage(x)
            feats.append(x)
        mid = feats[1]
        top = F.interpolate(feats[-1], size=mid.shape[-2:], mode="bilinear", align_corners=False)
        return self.reduce(torch.cat([mid, top], dim=1))


def projection_grids(cameras: tuple[Camera, ...], x_centres: np.ndarray, y_centres: np.ndarray,
                     plane_z: float = 0.0, max_views: int = 4) -> tuple[np.ndarray, np.ndarray]:
    """Where each BEV cell centre lands in each view.

    Args:
        cameras: the rig's cameras (the first ``max_views`` are used; missing views stay invalid).
        x_centres: (NX,) cell centres along x; y_centres: (NY,) along y.
        plane_z: height of the projected plane (the floor: 0).
        max_views: M.

    Returns:
        grid (M, NX, NY, 2) float32 in grid_sample's [-1, 1] (x = column, y = row) and valid (M, NX, NY) bool.
    """
    nx, ny = len(x_centres), len(y_centres)
    gx, gy = np.meshgrid(x_centres, y_centres, indexing="ij")
    pts = np.stack([gx.ravel(), gy.ravel(), np.full(gx.size, plane_z)], axis=1)
    grid = np.zeros((max_views, nx, ny, 2), np.float32)
    valid = np.zeros((max_views, nx, ny), bool)
    for k, cam in enumerate(cameras[:max_views]):
        uv, depth = cam.project(pts, return_depth=True)
        ok = cam.in_image(uv, depth)
        g = np.stack([uv[:, 0] / cam.width * 2 - 1, uv[:, 1] / cam.height * 2 - 1], axis=1)
        g[~ok] = -2.0
        grid[k] = g.reshape(nx, ny, 2)
        valid[k] = ok.reshape(nx, ny)
    return grid, valid


class ImageToBev(nn.Module):
    """Views (B, M, 3, H, W) -> BEV image features (B, M * C + 2, NX, NY)."""

    def __init__(self, widths: tuple[int, ...], channels: int, views: int):
        super().__init__()
        self.cnn = ResNetLite(widths, channels)
        self.views = views
        self.channels = channels
        self.out_channels = views * channels + 2

    def forward(self, images: torch.Tensor, grid: torch.Tensor, valid: torch.Tensor,
                coords: torch.Tensor) -> torch.Tensor:
        """Args: images (B, M, 3, H, W) float in [0, 1]; grid (M, NX, NY, 2); valid (M, NX, NY) float;
        coords (2, NX, NY). Returns (B, M * C + 2, NX, NY)."""
        b, m = images.shape[:2]
        f = self.cnn(images.flatten(0, 1))  # (B*M, C, h, w)
        g = grid[None].expand(b, -1, -1, -1, -1).reshape(b * m, *grid.shape[1:])
        # grid_sample wants (N, H_out, W_out, 2) with x = column: our grid is (NX, NY) -> output (NX, NY)
        bev = F.grid_sample(f, g, mode="bilinear", padding_mode="zeros", align_corners=False)
        bev = bev * valid[None].expand(b, -1, -1, -1).reshape(b * m, 1, *valid.shape[1:])
        bev = bev.view(b, m * self.channels, *bev.shape[-2:])
        return torch.cat([bev, coords[None].expand(b, -1, -1, -1)], dim=1)
