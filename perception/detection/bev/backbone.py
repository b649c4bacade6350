"""The BEV 2D backbone: a top-down path of strided conv blocks and deconvolution up-sampling of every
scale back to the input resolution, concatenated (SECOND / PointPillars' RPN)."""

from __future__ import annotations

import torch
from torch import nn

__all__ = ["BevBackbone"]


def _block(cin: int, cout: int, stride: int, layers: int = 2) -> nn.Sequential:
    mods: list[nn.Module] = [nn.Conv2d(cin, cout, 3, stride, 1, bias=False), nn.BatchNorm2d(cout), nn.ReLU(True)]
    for _ in range(layers - 1):
        mods += [nn.Conv2d(cout, cout, 3, 1, 1, bias=False), nn.BatchNorm2d(cout), nn.ReLU(True)]
    return nn.Sequential(*mods)


class BevBackbone(nn.Module):
    """(B, Cin, NX, NY) -> (B, len(channels) * up, NX, NY); NX and NY must divide by 2^(scales-1).

    Args:
        cin: input channels; channels: per scale (strides 1, 2, 4, ...); up: channels of each up-sampled map.
    """

    def __init__(self, cin: int, channels: tuple[int, ...], up: int):
        super().__init__()
        self.blocks = nn.ModuleList()
        self.ups = nn.ModuleList()
        prev = cin
        for k, c in enumerate(channels):
            self.blocks.append(_block(prev, c, 1 if k == 0 else 2))
            s = 2 ** k
            deconv = nn.Conv2d(c, up, 1, bias=False) if s == 1 else nn.ConvTranspose2d(c, up, s, s, bias=False)
            self.ups.append(nn.Sequential(deconv, nn.BatchNorm2d(up), nn.ReLU(True)))
            prev = c
        self.out_channels = up * len(channels)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        outs = []
        for block, up in zip(self.blocks, self.ups, strict=True):
            x = block(x)
            outs.append(up(x))
        return torch.cat(outs, dim=1)
