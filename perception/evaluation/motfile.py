"""MOTChallenge text files (``frame, id, x, y, w, h, conf, ...``) as evaluation input.

Used to check our metric path against TrackEval's published references (the TUD files inside the
``motmetrics`` package, MOT15 mode: gt rows with a zero ``conf`` column are dropped, nothing else).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from perception.errors import SensorFileError
from perception.evaluation.hota import SequenceData

__all__ = ["read_mot", "box_iou_xywh", "mot_sequence"]


def read_mot(path: str | Path) -> np.ndarray:
    """Read a MOT text file into an (N, >=7) float64 array.

    Raises:
        SensorFileError: naming the file when it is missing or a row is malformed.
    """
    p = Path(path)
    try:
        text = p.read_text()
    except OSError as exc:
        raise SensorFileError(p, f"cannot read: {exc.strerror or exc}") from None
    rows = []
    for i, line in enumerate(text.splitlines(), 1):
        line = line.strip()
        if not line:
            continue
        try:
            vals = [float(v) for v in line.replace(" ", "").split(",")]
        except ValueError:
            raise SensorFileError(p, f"line {i}: not comma-separated numbers") from None
        if len(vals) < 7:
            raise SensorFileError(p, f"line {i}: expected >= 7 columns, got {len(vals)}")
        rows.append(vals[:10] + [-1.0] * (10 - min(10, len(vals))))
    return np.array(rows, dtype=np.float64).reshape(-1, 10)


def box_iou_xywh(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Pairwise IoU of (N, 4) and (M, 4) boxes given as x, y, w, h (TrackEval's formula)."""
    a = np.asarray(a, dtype=np.float64).reshape(-1, 4)
    b = np.asarray(b, dtype=np.float64).reshape(-1, 4)
    a0, a1 = a[:, None, :2], a[:, None, :2] + a[:, None, 2:]
    b0, b1 = b[None, :, :2], b[None, :, :2] + b[None, :, 2:]
    wh = np.clip(np.minimum(a1, b1) - np.maximum(a0, b0), 0, None)
    inter = wh[..., 0] * wh[..., 1]
    union = (a[:, 2] * a[:, 3])[:, None] + (b[:, 2] * b[:, 3])[None] - inter
    with np.errstate(divide="ignore", invalid="ignore"):
        iou = np.where(union > np.finfo(float).eps, inter / union, 0.0)
    return np.clip(iou, 0.0, 1.0)


def mot_sequence(name: str, gt_path: str | Path, tracker_path: str | Path) -> SequenceData:
    """A SequenceData from a gt and a tracker MOT file (2D box IoU similarity, MOT15 rules).

    Raises:
        SensorFileError: from ``read_mot``.
    """
    gt = read_mot(gt_path)
    tr = read_mot(tracker_path)
    gt = gt[gt[:, 6] != 0]
    last = int(max(gt[:, 0].max(initial=0), tr[:, 0].max(initial=0)))
    seq = SequenceData(name)
    for f in range(1, last + 1):
        g = gt[gt[:, 0] == f]
        k = tr[tr[:, 0] == f]
        seq.append(g[:, 1], k[:, 1], box_iou_xywh(g[:, 2:6], k[:, 2:6]))
    return seq
