"""Centre-based detection head and its decoding.

Every BEV cell predicts a person-centre score (1 channel), a box (8: dx, dy offsets of the centre from
the cell centre in cells, z centre, log l, log w, log h, sin yaw, cos yaw) and a 2-bin direction
(SECOND's direction classifier: is the heading in [0, pi) or [pi, 2 pi)?).

Why centre-based rather than SSD anchors: people have nearly one size, so SSD's anchor sizes and
rotations add nothing; and anchor IoU matching is brittle for 0.5 m footprints on 0.2 m cells — two
players in contact share anchors. Assigning the cells nearest each centre (the same BEV centre
distance the evaluation uses) and decoding score peaks keeps touching players apart.
"""

from __future__ import annotations

import math

import numpy as np
import torch
import torch.nn.functional as F
from torch import nn

__all__ = ["CenterHead", "decode"]

REG_CHANNELS = 8


class CenterHead(nn.Module):
    """(B, C, NX, NY) -> score logits (B, 1, NX, NY), box (B, 8, NX, NY), direction (B, 2, NX, NY)."""

    def __init__(self, cin: int, mid: int = 32, prior: float = 0.01):
        super().__init__()
        self.shared = nn.Sequential(nn.Conv2d(cin, mid, 3, 1, 1, bias=False), nn.BatchNorm2d(mid), nn.ReLU(True))
        self.cls = nn.Conv2d(mid, 1, 1)
        self.reg = nn.Conv2d(mid, REG_CHANNELS, 1)
        self.dir = nn.Conv2d(mid, 2, 1)
        nn.init.constant_(self.cls.bias, -math.log((1 - prior) / prior))

    def forward(self, x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        y = self.shared(x)
        return self.cls(y), self.reg(y), self.dir(y)


def decode(cls: torch.Tensor, reg: torch.Tensor, dirs: torch.Tensor, x0: float, y0: float, voxel: float,
           threshold: float, nms_radius: float, max_boxes: int = 64) -> list[tuple[np.ndarray, np.ndarray]]:
    """Score peaks -> boxes, per sample.

    Args:
        cls, reg, dirs: head outputs (B, 1 | 8 | 2, NX, NY).
        x0, y0, voxel: the grid.
        threshold: minimum score; nms_radius: of two peaks closer than this, the weaker goes.

    Returns:
        Per sample (boxes (K, 7) float64 cx, cy, cz, l, w, h, yaw; scores (K,)).
    """
    heat = torch.sigmoid(cls)
    peaks = (heat == F.max_pool2d(heat, 3, 1, 1)) & (heat >= threshold)
    out = []
    for b in range(heat.shape[0]):
        idx = torch.nonzero(peaks[b, 0], as_tuple=False)
        if idx.numel() == 0:
            out.append((np.zeros((0, 7)), np.zeros(0)))
            continue
        sc = heat[b, 0, idx[:, 0], idx[:, 1]]
        order = torch.argsort(sc, descending=True)[: 4 * max_boxes]
        idx, sc = idx[order], sc[order]
        r = reg[b][:, idx[:, 0], idx[:, 1]].T.double().cpu().numpy()  # (K, 8)
        d = dirs[b][:, idx[:, 0], idx[:, 1]].T.cpu().numpy()
        ij = idx.cpu().numpy().astype(np.float64)
        cx = x0 + (ij[:, 0] + 0.5 + r[:, 0]) * voxel
        cy = y0 + (ij[:, 1] + 0.5 + r[:, 1]) * voxel
        yaw = np.arctan2(r[:, 6], r[:, 7])
        # direction bin: flip the yaw by pi when it disagrees with the predicted half-turn
        want = np.argmax(d, axis=1)
        have = (np.mod(yaw, 2 * np.pi) >= np.pi).astype(int)
        yaw = np.where(want != have, yaw + np.pi, yaw)
        yaw = np.arctan2(np.sin(yaw), np.cos(yaw))
        boxes = np.stack([cx, cy, r[:, 2], np.exp(np.clip(r[:, 3], -3, 2)), np.exp(np.clip(r[:, 4], -3, 2)),
                          np.exp(np.clip(r[:, 5], -3, 2)), yaw], axis=1)
        scores = sc.double().cpu().numpy()
        keep = []
        for i in range(len(boxes)):
            if all(np.hypot(*(boxes[i, :2] - boxes[j, :2])) >= nms_radius for j in keep):
                keep.append(i)
            if len(keep) >= max_boxes:
                break
        out.append((boxes[keep], scores[keep]))
    return out
