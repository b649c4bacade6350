"""Losses of PointVoxel: supervised L1, and the unsupervised L2D + gated L3D + skeleton prior.

Units: 3D terms in millimetres, 2D terms in pixels of the full 2048-px-wide camera (the paper's image
size; a camera rendered at scale s has its pixel errors divided by s), so that the paper's weights
``w = (0.02, 1, 10)`` keep their meaning (L2D in px, L3D in mm). ``prior_loss`` returns millimetres;
the trainer multiplies it by 1e-3 (metres) unless ``--prior-units mm`` (measured: mm made it dominate).

- ``l1_loss``: mean |pred - gt| over joints and axes (mm).
- ``reprojection_loss`` (L2D): confidence-weighted mean L1 distance between the projected 3D joints and the
  pseudo 2D labels of every view (missing joints have confidence 0) — the paper's form (``robust="none"``).
  Robust forms (``UnsupConfig.l2d_robust``), residuals measured against a ``reference`` pose (the teacher's
  or the student's own detached prediction) in units of the person's image height in that view (the span
  of the projected reference joints): ``"huber"`` (quadratic below ``delta``), ``"truncated"`` (a 2D joint
  whose reference residual exceeds ``delta`` gets weight 0: gross errors, flips, borrowed joints); with
  ``view_delta`` > 0 also a whole view whose median joint residual exceeds it gets weight 0.
- gated L3D: ``1[H < lambda] * L1(pred, pseudo)`` with H the maximum joint entropy of the sample's previous
  prediction (the pseudo label), see ``perception.tools.pose.train``.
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

__all__ = ["l1_loss", "reprojection_loss", "prior_loss", "forward_direction", "L2D_FORMS"]

L2D_FORMS = ("none", "huber", "truncated")

_J = {n: i for i, n in enumerate(JOINT_NAMES)}
_PAPER_WIDTH = 2048.0


def l1_loss(pred_m: torch.Tensor, target_m: torch.Tensor, weight: torch.Tensor | None = None) -> torch.Tensor:
    """Mean L1 (mm) between (B, 15, 3) joints in metres; ``weight`` (B,) selects / weighs samples."""
    err = (pred_m - target_m).abs().mean(dim=(1, 2)) * 1000.0
    if weight is None:
        return err.mean()
    return (err * weight).sum() / weight.sum().clamp(min=1.0)


def _reference_residuals(ref_m: torch.Tensor, pose2d: torch.Tensor, cams: CameraTensors
                         ) -> tuple[torch.Tensor, torch.Tensor]:
    """2D residuals (B, V, 15) of a reference pose's projected joints to the 2D labels, in person image
    heights of that view, and those heights (B, V) in pixels: the vertical span of the projected joints
    (at least 1 px)."""
    uv, _ = project_points(cams, ref_m)  # (B, V, 15, 2)
    height = (uv[..., 1].amax(-1) - uv[..., 1].amin(-1)).clamp(min=1.0)  # (B, V)
    return (uv - pose2d[..., :2]).norm(dim=-1) / height[..., None], height


def reprojection_loss(joints_m: torch.Tensor, pose2d: torch.Tensor, cams: CameraTensors, robust: str = "none",
                      delta: float = 0.1, reference: torch.Tensor | None = None,
                      view_delta: float = 0.0) -> torch.Tensor:
    """L2D: confidence-weighted mean pixel distance (paper-size pixels) of projected joints to 2D labels.

    Args:
        joints_m: (B, 15, 3) court-frame joints.
        pose2d: (B, V, 15, 3) pseudo 2D labels x, y, confidence.
        cams: the V cameras.
        robust: ``none`` (the paper's form), ``huber`` or ``truncated`` (see the module docstring).
        delta: the Huber knee / truncation threshold, in person image heights.
        reference: (B, 15, 3) the pose residuals are judged against for ``truncated`` and ``view_delta``
            (default: ``joints_m`` detached).
        view_delta: > 0: views whose median reference residual (in person heights) exceeds it get weight 0.

    Returns:
        The scalar loss (paper-size pixels).

    Raises:
        ValueError: unknown ``robust``.
    """
    if robust not in L2D_FORMS:
        raise ValueError(f"robust must be one of {L2D_FORMS}, got '{robust}'")
    uv, _ = project_points(cams, joints_m)  # (B, V, 15, 2)
    scale = (_PAPER_WIDTH / cams.size[:, 0])[None, :, None]
    d = (uv - pose2d[..., :2]).norm(dim=-1) * scale
    w = pose2d[..., 2]
    if robust == "none" and view_delta <= 0:
        return (d * w).sum() / w.sum().clamp(min=1e-6)
    ref = (joints_m if reference is None else reference).detach()
    with torch.no_grad():
        rel, height = _reference_residuals(ref, pose2d, cams)  # (B, V, 15), (B, V)
        height_px = height[..., None] * scale  # (B, V, 1), paper-size pixels
        if robust == "truncated":
            w = w * (rel <= delta)
        if view_delta > 0:
            big = torch.where(w > 0, rel, torch.full_like(rel, float("nan"))).nanmedian(dim=-1).values  # (B, V)
            w = w * ~(big > view_delta)[..., None]
    if robust == "huber":
        k = delta * height_px  # the knee in paper pixels
        d = torch.where(d <= k, 0.5 * d * d / k, d - 0.5 * k)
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
