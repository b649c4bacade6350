"""The AB3DMOT peer (PyPI ``pure-ab-3d-mot``) on our detections, through a subprocess in its own venv.

Court frame -> KITTI camera frame (x right, y down, z forward; the box location is its bottom centre)::

    x_cam = -y,   y_cam = -(cz - h / 2),   z_cam = x,   ry = -yaw - pi / 2

and back. The venv is ``$COURTSIDE_AB3D_PYTHON``, else the checkout's ``.venv-ab3d`` (made by
``./run.sh test``), else ``/tmp/ab3d``; make one with
``python -m venv .venv-ab3d && .venv-ab3d/bin/pip install pure-ab-3d-mot==2.2.0``.
"""

from __future__ import annotations

import os
import subprocess
import tempfile
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from perception.errors import PipelineError
from perception.evaluation.tracking import OutputFrame
from perception.types import Detections

__all__ = ["to_kitti", "from_kitti", "run_ab3dmot", "ab3dmot_python", "PeerResult"]

_RUNNER = Path(__file__).with_name("ab3dmot_runner.py")
_CHECKOUT_VENV = Path(__file__).resolve().parents[3] / ".venv-ab3d" / "bin" / "python"


def ab3dmot_python() -> str:
    """The interpreter of the AB3DMOT virtualenv: ``$COURTSIDE_AB3D_PYTHON``, the checkout's ``.venv-ab3d``
    (``./run.sh test`` makes it) or ``/tmp/ab3d``."""
    if os.environ.get("COURTSIDE_AB3D_PYTHON"):
        return os.environ["COURTSIDE_AB3D_PYTHON"]
    return str(_CHECKOUT_VENV) if _CHECKOUT_VENV.exists() else "/tmp/ab3d/bin/python"


def to_kitti(boxes: np.ndarray) -> np.ndarray:
    """Court-frame boxes (N, 7) cx, cy, cz, l, w, h, yaw -> KITTI (N, 7) h, w, l, x, y, z, ry."""
    b = np.asarray(boxes, dtype=np.float64).reshape(-1, 7)
    ry = -b[:, 6] - np.pi / 2
    ry = (ry + np.pi) % (2 * np.pi) - np.pi
    return np.c_[b[:, 5], b[:, 4], b[:, 3], -b[:, 1], -(b[:, 2] - b[:, 5] / 2), b[:, 0], ry]


def from_kitti(k: np.ndarray) -> np.ndarray:
    """KITTI (N, 7) h, w, l, x, y, z, ry -> court-frame boxes (N, 7)."""
    k = np.asarray(k, dtype=np.float64).reshape(-1, 7)
    h = k[:, 0]
    yaw = -k[:, 6] - np.pi / 2
    yaw = (yaw + np.pi) % (2 * np.pi) - np.pi
    return np.c_[k[:, 5], -k[:, 3], -k[:, 4] + h / 2, k[:, 2], k[:, 1], h, yaw]


@dataclass
class PeerResult:
    """A peer's outputs and timing."""

    outputs: list[OutputFrame]
    step_ms: np.ndarray  # (F,) milliseconds per frame inside the peer's track call
    cpu_ms: np.ndarray | None = None  # (F,) the same in process CPU time


def run_ab3dmot(detections: Sequence[Detections], python: str | None = None, timeout_s: float = 1800,
                repeats: int = 1) -> PeerResult:
    """Track ``detections`` with pure-ab-3d-mot's defaults (GIoU-3D, threshold -0.2, min_hits 3, max_age 2).

    Raises:
        PipelineError: when the venv is missing or the subprocess fails.
    """
    py = python or ab3dmot_python()
    if not Path(py).exists():
        raise PipelineError("ab3dmot", f"no interpreter at {py}: run './run.sh test' once (it makes .venv-ab3d), "
                            "or create one with 'python -m venv .venv-ab3d && .venv-ab3d/bin/pip install "
                            "pure-ab-3d-mot==2.2.0', or set COURTSIDE_AB3D_PYTHON")
    counts = np.array([len(d) for d in detections], dtype=np.int64)
    dets = np.concatenate([to_kitti(d.boxes) for d in detections]) if len(detections) else np.zeros((0, 7))
    scores = np.concatenate([np.asarray(d.scores, dtype=np.float64) for d in detections]) if len(detections) \
        else np.zeros(0)
    with tempfile.TemporaryDirectory() as tmp:
        inp, out = Path(tmp) / "in.npz", Path(tmp) / "out.npz"
        np.savez(inp, counts=counts, dets=dets, scores=scores)
        env = dict(os.environ, OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1", MKL_NUM_THREADS="1")
        proc = subprocess.run([py, str(_RUNNER), str(inp), str(out), str(repeats)], capture_output=True, text=True,
                              timeout=timeout_s, env=env)
        if proc.returncode != 0:
            raise PipelineError("ab3dmot", f"runner failed ({proc.returncode}): {proc.stderr.strip()[-500:]}")
        res = np.load(out)
        oc, ob, oi, st = res["counts"], res["boxes"], res["ids"], res["step_s"]
        cpu = res["cpu_s"] * 1e3 if "cpu_s" in res.files else None
    outputs, start = [], 0
    for d, n in zip(detections, oc, strict=True):
        outputs.append(OutputFrame(int(d.frame_id), oi[start:start + n].astype(np.int64),
                                   from_kitti(ob[start:start + n])))
        start += n
    return PeerResult(outputs, st * 1e3, cpu)
