"""Losses of PointVoxel: supervised L1, and the unsupervised L2D + gated L3D + skeleton prior.

Units: 3D terms in millimetres, 2D terms in pixels of the full 2048-px-wide camera (the paper's image
size; a camera rendered at scale s has its pixel errors divided by s), so that the paper's weights
``w = (0.02, 1, 10)`` keep their meaning (L2D in px, L3D in mm). ``prior_loss`` returns millimetres;
the trainer multiplies it by 1e-3 (metres) unless ``--prior-units mm`` (measured: mm made it dominate).

- ``l1_loss``: mean |pred - gt| over joints and axes (mm).
- ``reprojection_loss`` (L2D): confidence-weighted mean L1 distance between the projected 3D joints and the
  pseudo 2D labels of every view (missing joints have confidence 0).
- gated L3D: ``1[H < lambda] * L1(pred, pseudo)`` with H the maximum joint entropy of the sample's previous
  prediction (the pseudo label), see ``perception.pose.train``.
- ``prior_loss``: length (every bone in [l_min, l_max]) + symmetry (|left - right| per bone pair) + angle
  (nose in front of the body: ``f = (mid_hip - neck) x (l_shoulder - neck)``, penalty
  ``relu(-(nose - neck) . f_hat)``; knees bend forward: ``relu(-(knee - mid(hip, ankle)) . f_hat - margin)``),
  with weights 1, 1, 1.
"""

from __future__ import annotations

import torch

from perception.pose.backprojection import CameraTensors, project_points
from perception.pose.config import PriorConfig
from perception.skeleton import BONES, JOINT_NAMES, SYMMETRIC_BONES

__all__ = ["l1_loss", "reprojection_loss", "prior_loss", "forward_direction"]

_J = {n: i for i, n in enumerate(JOINT_NAMES)}
_PAPER_WIDTH = 2048.0


def l1_loss(pred_m: torch.Tensor, target_m: torch.Tensor, weight: torch.Tensor | None = None) -> torch.Tensor:
    """Mean L1 (mm) between (B, 15, 3) joints in metres; ``weight`` (B,) selects / weighs samples."""
    err = (pred_m - target_m).abs().mean(dim=(1, 2)) * 1000.0
    if weight is None:
        return err.mean()
    return (err * weight).sum() / weight.sum().clamp(min=1.0)


def reprojection_loss(joints_m: torch.Tensor, pose2d: torch.Tensor, cams: CameraTensors) -> torch.Tensor:
    """L2D: confidence-weighted mean pixel distance (paper-size pixels) of projected joints to 2D labels.

    Args:
        joints_m: (B, 15, 3) court-frame joints.
        pose2d: (B, V, 15, 3) pseudo 2D labels x, y, confidence.
        cams: the V cameras.
    """
    uv, _ = project_points(cams, joints_m)  # (B, V, 15, 2)
    scale = (_PAPER_WIDTH / cams.size[:, 0])[None, :, None]
    d = (uv - pose2d[..., :2]).norm(dim=-1) * scale
    w = pose2d[..., 2]
    return (d * w).sum() / w.sum().clamp(min=1e-6)


def forward_direction(joints: torch.Tensor) -> torch.Tensor:
    """Unit forward vectors (B, 3): (mid_hip - neck) x (l_shoulder - neck), normalised."""
    neck = joints[:, _J["neck"]]
    f = torch.cross(joints[:, _J["mid_hip"]] - neck, joints[:, _J["l_shoulder"]] - neck, dim=-1)
    return f / f.norm(dim=-1, keepdim=True).clamp(min=1e-6)


def prior_loss(joints_m: torch.Tensor, cfg: PriorConfig | None = None, per_sample: bool = False) -> torch.Tensor:
    """Skeleton prior (mm): length + symmetry + angle terms, weighted by ``cfg``.

    Args:
        joints_m: (B, 15, 3) joints in metres.
        cfg: bone range, weights, knee margin.
        per_sample: return (B,) instead of the mean.
    """
    cfg = cfg or PriorConfig()
    parent = torch.tensor([b[0] for b in BONES])
    child = torch.tensor([b[1] for b in BONES])
    length = (joints_m[:, child] - joints_m[:, parent]).norm(dim=-1)  # (B, 14)
    l_term = (torch.relu(cfg.l_min_m - length) + torch.relu(length - cfg.l_max_m)).sum(-1)
    left = torch.tensor([a for a, _ in SYMMETRIC_BONES])
    right = torch.tensor([b for _, b in SYMMETRIC_BONES])
    s_term = (length[:, left] - length[:, right]).abs().sum(-1)
    f = forward_direction(joints_m)
    neck = joints_m[:, _J["neck"]]
    a_term = torch.relu(-((joints_m[:, _J["nose"]] - neck) * f).sum(-1))
    for side in ("l", "r"):
        hip, knee, ankle = (joints_m[:, _J[f"{side}_{n}"]] for n in ("hip", "knee", "ankle"))
        bend = ((knee - 0.5 * (hip + ankle)) * f).sum(-1)
        a_term = a_term + torch.relu(-bend - cfg.knee_margin_m)
    total = 1000.0 * (cfg.w_length * l_term + cfg.w_symmetry * s_term + cfg.w_angle * a_term)
    return total if per_sample else total.mean()
