"""The shared 15-joint skeleton (Panoptic body-15 order) and COCO-17 conversion."""

from __future__ import annotations

import numpy as np

__all__ = [
    "JOINT_NAMES",
    "NUM_JOINTS",
    "BONES",
    "SYMMETRIC_BONES",
    "FLIP_PAIRS",
    "coco17_to_body15",
]

JOINT_NAMES: tuple[str, ...] = (
    "neck",
    "nose",
    "mid_hip",
    "l_shoulder",
    "l_elbow",
    "l_wrist",
    "l_hip",
    "l_knee",
    "l_ankle",
    "r_shoulder",
    "r_elbow",
    "r_wrist",
    "r_hip",
    "r_knee",
    "r_ankle",
)
NUM_JOINTS = len(JOINT_NAMES)
J = {name: i for i, name in enumerate(JOINT_NAMES)}

# (parent, child) pairs: a tree rooted at mid_hip.
BONES: tuple[tuple[int, int], ...] = (
    (J["mid_hip"], J["neck"]),
    (J["neck"], J["nose"]),
    (J["neck"], J["l_shoulder"]),
    (J["l_shoulder"], J["l_elbow"]),
    (J["l_elbow"], J["l_wrist"]),
    (J["mid_hip"], J["l_hip"]),
    (J["l_hip"], J["l_knee"]),
    (J["l_knee"], J["l_ankle"]),
    (J["neck"], J["r_shoulder"]),
    (J["r_shoulder"], J["r_elbow"]),
    (J["r_elbow"], J["r_wrist"]),
    (J["mid_hip"], J["r_hip"]),
    (J["r_hip"], J["r_knee"]),
    (J["r_knee"], J["r_ankle"]),
)

# Pairs of bone indices (into BONES) that should have equal length: left vs right.
SYMMETRIC_BONES: tuple[tuple[int, int], ...] = ((2, 8), (3, 9), (4, 10), (5, 11), (6, 12), (7, 13))

# Joint index pairs swapped by a left/right flip.
FLIP_PAIRS: tuple[tuple[int, int], ...] = tuple((J["l_" + n], J["r_" + n]) for n in
                                                ("shoulder", "elbow", "wrist", "hip", "knee", "ankle"))

# COCO-17 order: nose, l_eye, r_eye, l_ear, r_ear, l_sho, r_sho, l_elb, r_elb, l_wri, r_wri,
# l_hip, r_hip, l_knee, r_knee, l_ank, r_ank.
_COCO_TO_BODY15 = {
    "nose": 0, "l_shoulder": 5, "l_elbow": 7, "l_wrist": 9, "l_hip": 11, "l_knee": 13, "l_ankle": 15,
    "r_shoulder": 6, "r_elbow": 8, "r_wrist": 10, "r_hip": 12, "r_knee": 14, "r_ankle": 16,
}


def coco17_to_body15(coco: np.ndarray) -> np.ndarray:
    """Convert COCO-17 keypoints (..., 17, D) to body-15 (..., 15, D).

    Neck is the midpoint of the shoulders, mid-hip the midpoint of the hips (all D columns,
    so a confidence column becomes the mean confidence).
    """
    coco = np.asarray(coco, dtype=np.float64)
    if coco.shape[-2] != 17:
        raise ValueError(f"expected 17 COCO keypoints on axis -2, got shape {coco.shape}")
    out = np.zeros(coco.shape[:-2] + (NUM_JOINTS, coco.shape[-1]))
    for name, ci in _COCO_TO_BODY15.items():
        out[..., J[name], :] = coco[..., ci, :]
    out[..., J["neck"], :] = 0.5 * (coco[..., 5, :] + coco[..., 6, :])
    out[..., J["mid_hip"], :] = 0.5 * (coco[..., 11, :] + coco[..., 12, :])
    return out
