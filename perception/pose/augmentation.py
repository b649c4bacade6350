"""Generic input augmentation of the 2D-pose input for PointVoxel training (no target-domain knowledge).

- **view dropout**: with probability ``p`` a sample keeps only a random 2 .. (n - 1) of the ``n`` views
  that detected it (the others become "not seen", all zeros); samples seen by fewer than 3 views are left
  alone. A model trained only on 4-view samples fails on players that fewer cameras see.
- **joint dropout**: every detected 2D joint goes missing (x = y = confidence = 0) with probability ``p``.

Both only remove information; neither adds a noise model of its own.

    aug = PoseAugmentation(view_dropout=0.5, joint_dropout=0.05)
    pose2d = aug.apply(pose2d, rng)        # (B, V, 15, 3) -> a new array
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from perception.errors import ConfigError

__all__ = ["PoseAugmentation", "drop_views"]


def drop_views(pose2d: np.ndarray, keep: np.ndarray) -> np.ndarray:
    """A copy of ``pose2d`` (B, V, 15, 3) with the views where ``keep`` (B, V) is False zeroed."""
    out = np.array(pose2d, copy=True)
    out[~np.asarray(keep, bool)] = 0.0
    return out


@dataclass
class PoseAugmentation:
    """Random removal of views and joints from 2D-pose inputs (see the module docstring)."""

    view_dropout: float = 0.0  # probability that a sample loses some of its views (keeps >= 2)
    joint_dropout: float = 0.0  # probability per detected joint of going missing

    def validate(self, where: str = "--") -> None:
        """Raises ConfigError naming the first probability outside [0, 1]."""
        for name in ("view_dropout", "joint_dropout"):
            p = getattr(self, name)
            if not 0.0 <= p <= 1.0:
                raise ConfigError(f"{where}{name.replace('_', '-')}", f"must be in [0, 1], got {p}")

    @property
    def active(self) -> bool:
        return self.view_dropout > 0 or self.joint_dropout > 0

    def view_mask(self, pose2d: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """(B, V) bool: the views each sample keeps (every view a sample was not seen in stays False)."""
        seen = (np.asarray(pose2d)[..., 2] > 0).any(-1)  # (B, V)
        keep = seen.copy()
        for b in np.nonzero(rng.random(len(seen)) < self.view_dropout)[0]:
            views = np.nonzero(seen[b])[0]
            if len(views) < 3:
                continue
            k = int(rng.integers(2, len(views)))  # 2 .. n - 1 views kept
            keep[b] = False
            keep[b, rng.choice(views, k, replace=False)] = True
        return keep

    def apply(self, pose2d: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """An augmented copy of ``pose2d`` (B, V, 15, 3).

        Args:
            pose2d: per sample and view, 15 joints x, y, confidence (confidence 0: missing).
            rng: the random stream.

        Returns:
            A new float32 array of the same shape.
        """
        out = np.array(pose2d, np.float32, copy=True)
        if self.view_dropout > 0:
            out = drop_views(out, self.view_mask(out, rng))
        if self.joint_dropout > 0:
            out[rng.random(out.shape[:3]) < self.joint_dropout] = 0.0
        return out
