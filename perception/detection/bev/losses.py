"""SECOND's losses: sigmoid focal classification, smooth-L1 box regression, direction cross-entropy.

    L = L_cls + box_weight * L_box + dir_weight * L_dir

- L_cls, binary score targets (session 1): sum over cells of FL(p_t) = -alpha_t (1 - p_t)^gamma log p_t,
  divided by the number of positive cells (alpha 0.25, gamma 2);
- L_cls, heat-map targets y in [0, 1] (``heatmap=True``; CenterNet's penalty-reduced focal loss):
  -(1 - p)^a log p on the peak cells (y = 1) and -(1 - y)^b p^a log(1 - p) elsewhere, summed and
  divided by the number of peaks (a = 2, b = 4): cells near a centre are penalised little for a high
  score, so the network learns one sharp peak per player;
- L_box = smooth-L1 (beta 1/9) of the 8 box targets on the regression cells (``t_dir >= 0``) / their number;
- L_dir = softmax cross-entropy of the 2 direction bins on the regression cells / their number.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F

__all__ = ["focal_loss", "heatmap_focal_loss", "detection_loss"]


def focal_loss(logits: torch.Tensor, target: torch.Tensor, alpha: float = 0.25, gamma: float = 2.0) -> torch.Tensor:
    """Sigmoid focal loss, summed (RetinaNet / SECOND)."""
    p = torch.sigmoid(logits)
    ce = F.binary_cross_entropy_with_logits(logits, target, reduction="none")
    p_t = p * target + (1 - p) * (1 - target)
    a_t = alpha * target + (1 - alpha) * (1 - target)
    return (a_t * (1 - p_t) ** gamma * ce).sum()


def heatmap_focal_loss(logits: torch.Tensor, target: torch.Tensor, a: float = 2.0,
                       b: float = 4.0) -> tuple[torch.Tensor, torch.Tensor]:
    """CenterNet's penalty-reduced focal loss, summed; returns (loss, number of peak cells)."""
    pos = target >= 1.0 - 1e-6
    logp = F.logsigmoid(logits)
    log1mp = F.logsigmoid(-logits)
    p = torch.sigmoid(logits)
    l_pos = -((1 - p) ** a * logp)[pos].sum()
    l_neg = -(((1 - target) ** b) * p ** a * log1mp)[~pos].sum()
    return l_pos + l_neg, pos.sum()


def detection_loss(cls: torch.Tensor, reg: torch.Tensor, dirs: torch.Tensor, t_cls: torch.Tensor,
                   t_reg: torch.Tensor, t_dir: torch.Tensor, alpha: float = 0.25, gamma: float = 2.0,
                   box_weight: float = 1.0, dir_weight: float = 0.2,
                   heatmap: bool = False) -> tuple[torch.Tensor, dict[str, float]]:
    """The total loss and its parts.

    Args:
        cls (B, 1, NX, NY) logits; reg (B, 8, NX, NY); dirs (B, 2, NX, NY) logits.
        t_cls (B, 1, NX, NY) {0, 1} (or a heat map in [0, 1] with ``heatmap``); t_reg (B, 8, NX, NY);
        t_dir (B, NX, NY) int64 bin (-1 off the regression cells).
        heatmap: use the penalty-reduced focal loss of heat-map targets (see the module docstring).

    Returns:
        (loss, {"cls", "box", "dir"} floats).
    """
    pos = t_dir >= 0
    n_pos = pos.sum().clamp_min(1).float()
    if heatmap:
        l_cls, n_peaks = heatmap_focal_loss(cls, t_cls)
        l_cls = l_cls / n_peaks.clamp_min(1).float()
    else:
        l_cls = focal_loss(cls, t_cls, alpha, gamma) / n_pos
    if pos.any():
        r = reg.permute(0, 2, 3, 1)[pos]
        tr = t_reg.permute(0, 2, 3, 1)[pos]
        l_box = F.smooth_l1_loss(r, tr, beta=1.0 / 9.0, reduction="sum") / n_pos
        d = dirs.permute(0, 2, 3, 1)[pos]
        l_dir = F.cross_entropy(d, t_dir[pos], reduction="sum") / n_pos
    else:
        l_box = reg.sum() * 0.0
        l_dir = dirs.sum() * 0.0
    loss = l_cls + box_weight * l_box + dir_weight * l_dir
    return loss, {"cls": float(l_cls.detach()), "box": float(l_box.detach()), "dir": float(l_dir.detach())}
