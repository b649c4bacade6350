"""Per-camera 2D boxes of 3D detections and their validity (is the view of a player hidden?).

Each 3D box's 8 corners are projected with the full distortion model; the 2D box is their bounding
rectangle clipped to the image. A view of box i is *invalid* when the box is behind the camera, falls
outside the image, or a nearer box j (smaller camera distance) overlaps it with 2D IoU above
``occlusion_iou`` (``measure="iou"``, the issue's definition), or covers more than that fraction of
box i's 2D area (``measure="cover"``: IoU underrates a small far player mostly hidden behind a big near
one — 58 % hidden can be an IoU of 0.25).
"""

from __future__ import annotations

import numpy as np

from perception.geometry.camera import Camera

__all__ = ["project_boxes", "iou2d_matrix", "cover_matrix"]


def _corners(boxes: np.ndarray) -> np.ndarray:
    """(N, 7) boxes -> (N, 8, 3) corners."""
    c, s = np.cos(boxes[:, 6]), np.sin(boxes[:, 6])
    sx = np.array([-1, 1, 1, -1, -1, 1, 1, -1]) * 0.5
    sy = np.array([-1, -1, 1, 1, -1, -1, 1, 1]) * 0.5
    sz = np.array([-1, -1, -1, -1, 1, 1, 1, 1]) * 0.5
    lx = sx[None] * boxes[:, 3:4]
    ly = sy[None] * boxes[:, 4:5]
    x = boxes[:, 0:1] + c[:, None] * lx - s[:, None] * ly
    y = boxes[:, 1:2] + s[:, None] * lx + c[:, None] * ly
    z = boxes[:, 2:3] + sz[None] * boxes[:, 5:6]
    return np.stack([x, y, z], axis=2)


def _boxes(a: np.ndarray) -> np.ndarray:
    """Boxes as float64 (..., N, 4); a flat array is read as (N, 4)."""
    a = np.asarray(a, dtype=np.float64)
    return a.reshape(-1, 4) if a.ndim < 2 else a


def _intersections(a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Pairwise intersection areas (..., N, M) of boxes (..., N, 4) x (..., M, 4), and the boxes' areas."""
    ix = np.clip(np.minimum(a[..., :, None, 2], b[..., None, :, 2]) - np.maximum(a[..., :, None, 0], b[..., None, :, 0]),
                 0, None)
    iy = np.clip(np.minimum(a[..., :, None, 3], b[..., None, :, 3]) - np.maximum(a[..., :, None, 1], b[..., None, :, 1]),
                 0, None)
    area_a = np.clip(a[..., 2] - a[..., 0], 0, None) * np.clip(a[..., 3] - a[..., 1], 0, None)
    area_b = np.clip(b[..., 2] - b[..., 0], 0, None) * np.clip(b[..., 3] - b[..., 1], 0, None)
    return ix * iy, area_a, area_b


def iou2d_matrix(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Pairwise IoU of axis-aligned boxes (..., N, 4) x (..., M, 4) given as x0, y0, x1, y1 -> (..., N, M)
    (leading axes, e.g. cameras, broadcast)."""
    inter, area_a, area_b = _intersections(_boxes(a), _boxes(b))
    union = area_a[..., :, None] + area_b[..., None, :] - inter
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(union > 0, inter / union, 0.0)


def cover_matrix(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Fraction of each box of ``a`` (..., N, 4) covered by each box of ``b`` (..., M, 4) -> (..., N, M)."""
    inter, area_a, _ = _intersections(_boxes(a), _boxes(b))
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(area_a[..., :, None] > 0, inter / area_a[..., :, None], 0.0)


def project_boxes(boxes: np.ndarray, cameras: tuple[Camera, ...], occlusion_iou: float = 0.3,
                  measure: str = "iou") -> tuple[np.ndarray, np.ndarray]:
    """Project 3D boxes into every camera and flag the unhidden views.

    Args:
        boxes: (N, 7) court-frame boxes.
        cameras: the rig's cameras (their order is the column order of the outputs).
        occlusion_iou: overlap with a nearer box above which a view is hidden.
        measure: "iou" (2D IoU) or "cover" (fraction of the farther box covered).

    Returns:
        boxes2d (N, C, 4) float64 x0, y0, x1, y1 clipped to each image, and valid (N, C) bool.
    """
    boxes = np.asarray(boxes, dtype=np.float64).reshape(-1, 7)
    n, c = boxes.shape[0], len(cameras)
    out = np.zeros((n, c, 4))
    valid = np.zeros((n, c), bool)
    if n == 0 or c == 0:
        return out, valid
    corners = _corners(boxes).reshape(-1, 3)
    clipped = np.zeros((c, n, 4))
    front = np.zeros((c, n), bool)
    for k, cam in enumerate(cameras):
        uv, depth = cam.project(corners, return_depth=True)
        uv = uv.reshape(n, 8, 2)
        front[k] = np.all(depth.reshape(n, 8) > 0.1, axis=1)
        clipped[k, :, :2] = uv.min(axis=1)
        clipped[k, :, 2:] = uv.max(axis=1)
    size = np.array([[cam.width, cam.height, cam.width, cam.height] for cam in cameras], np.float64)
    clipped = np.clip(clipped, 0, size[:, None, :])  # every camera's boxes at once, as one camera's
    area = (clipped[..., 2] - clipped[..., 0]) * (clipped[..., 3] - clipped[..., 1])
    inside = front & (area > 1.0)
    centres = np.stack([cam.center for cam in cameras])
    dist = np.linalg.norm(boxes[None, :, :3] - centres[:, None, :], axis=2)
    overlap = iou2d_matrix(clipped, clipped) if measure == "iou" else cover_matrix(clipped, clipped)
    nearer = dist[:, None, :] < dist[:, :, None]  # [k, i, j]: in camera k, j is nearer than i
    hidden = np.any((overlap > occlusion_iou) & nearer & inside[:, None, :], axis=2)
    out = np.where(front[..., None], clipped, 0.0).transpose(1, 0, 2)
    return np.ascontiguousarray(out), np.ascontiguousarray((inside & ~hidden).T)
