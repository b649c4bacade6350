"""MediaPipe Pose on image crops: a standalone worker run in the mediapipe virtualenv (no Courtside imports).

It runs under ``.venv-mediapipe/bin/python -P mediapipe_worker.py`` (mediapipe 0.10.21 pins protobuf < 5
and numpy < 2, so it cannot share Courtside's environment). It uses the legacy ``mp.solutions.pose`` graph
with ``model_complexity=1``: its detector and landmark models (``pose_detection.tflite``,
``pose_landmark_full.tflite``) are inside the wheel, so nothing is downloaded (complexities 0 and 2 and the
Tasks ``PoseLandmarker`` need model files that the wheel does not ship).

Protocol on stdin / stdout, one message at a time, each an 8-byte little-endian length and then that many
bytes of an ``.npz`` archive:

- worker -> client, once at start: ``{"hello": version string}``;
- client -> worker: ``{"crops": (N, S, S, 3) uint8 RGB}``; worker -> client:
  ``{"landmarks": (N, 33, 5) float32 x, y (0..1 in the crop), z, visibility, presence; "found": (N,) bool;
  "ms": (N,) float64 milliseconds of MediaPipe per crop}``, or ``{"error": message}`` for a bad request;
- client -> worker: a zero length: the worker exits.

Anything a library prints goes to stderr (file descriptor 1 is pointed at 2; the protocol uses a copy).
"""

from __future__ import annotations

import io
import os
import struct
import sys
import time

__all__ = ["main"]

_HEADER = struct.Struct("<Q")
_MAX_BYTES = 1 << 31


def _read_exact(fd: int, n: int) -> bytes | None:
    chunks, got = [], 0
    while got < n:
        b = os.read(fd, min(n - got, 1 << 20))
        if not b:
            return None
        chunks.append(b)
        got += len(b)
    return b"".join(chunks)


def _write_message(fd: int, arrays: dict) -> None:
    import numpy as np

    buf = io.BytesIO()
    np.savez(buf, **arrays)
    data = buf.getvalue()
    view = memoryview(_HEADER.pack(len(data)) + data)
    while view:
        n = os.write(fd, view)
        view = view[n:]


def _run_pose(pose, crops):
    import numpy as np

    n = len(crops)
    landmarks = np.zeros((n, 33, 5), np.float32)
    found = np.zeros(n, bool)
    ms = np.zeros(n, np.float64)
    for i in range(n):
        t0 = time.perf_counter()
        res = pose.process(np.ascontiguousarray(crops[i]))
        ms[i] = (time.perf_counter() - t0) * 1e3
        if res.pose_landmarks is None:
            continue
        found[i] = True
        landmarks[i] = [[lm.x, lm.y, lm.z, lm.visibility, lm.presence] for lm in res.pose_landmarks.landmark]
    return {"landmarks": landmarks, "found": found, "ms": ms}


def main() -> int:
    """Serve requests until a zero-length message or the end of stdin."""
    here = os.path.dirname(os.path.abspath(__file__))
    sys.path[:] = [p for p in sys.path if os.path.abspath(p or ".") != here]  # no package-local shadowing
    proto_out = os.dup(1)
    os.dup2(2, 1)  # library prints -> stderr
    sys.stdout = sys.stderr
    import mediapipe as mp
    import numpy as np

    min_conf = float(os.environ.get("COURTSIDE_MEDIAPIPE_MIN_DETECTION", "0.5"))
    pose = mp.solutions.pose.Pose(static_image_mode=True, model_complexity=1, enable_segmentation=False,
                                  min_detection_confidence=min_conf)
    _write_message(proto_out, {"hello": np.array(f"mediapipe {mp.__version__}")})
    stdin = sys.stdin.fileno()
    while True:
        head = _read_exact(stdin, _HEADER.size)
        if head is None:
            return 0
        (length,) = _HEADER.unpack(head)
        if length == 0:
            return 0
        if length > _MAX_BYTES:
            _write_message(proto_out, {"error": np.array(f"message of {length} bytes is too large")})
            return 1
        body = _read_exact(stdin, length)
        if body is None:
            return 1
        try:
            with np.load(io.BytesIO(body), allow_pickle=False) as z:
                crops = z["crops"]
            if crops.ndim != 4 or crops.shape[-1] != 3 or crops.dtype != np.uint8:
                raise ValueError(f"crops must be (N, S, S, 3) uint8, got {crops.shape} {crops.dtype}")
            out = _run_pose(pose, crops)
        except Exception as exc:  # noqa: BLE001 - any bad request is answered, the worker lives on
            _write_message(proto_out, {"error": np.array(f"{type(exc).__name__}: {exc}")})
            continue
        _write_message(proto_out, out)


if __name__ == "__main__":
    sys.exit(main())
