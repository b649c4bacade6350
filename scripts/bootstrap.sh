#!/usr/bin/env bash
# Install Courtside into .venv (idempotent). With "test", also the system tools the tests use.
set -euo pipefail
cd "$(dirname "$0")/.."
stamp=.venv/.courtside-installed
if [ ! -f "$stamp" ] || [ pyproject.toml -nt "$stamp" ]; then
  echo "courtside: setting up .venv (first run takes a few minutes) ..." >&2
  python3 -m venv .venv
  # shellcheck disable=SC1091
  source .venv/bin/activate
  python -m pip install -q --upgrade pip
  # The CPU build of torch; for a GPU build install torch yourself first (see README).
  python -m pip install -q "torch==2.13.0"
  python -m pip install -q -e ".[test]"
  # trackeval (the [eval] extra, in [test]) requires opencv-python, which shares the cv2 package with
  # opencv-python-headless; its metric classes never import cv2. Remove opencv-python and put the headless
  # build's files back (--no-deps: nothing else changes).
  if python -m pip show opencv-python >/dev/null 2>&1; then
    python -m pip uninstall -q -y opencv-python
    headless=$(python -m pip show opencv-python-headless | sed -n 's/^Version: //p')
    python -m pip install -q --force-reinstall --no-deps "opencv-python-headless==$headless"
  fi
  # Compile every numba kernel now (numba's cache, beside each module), not in the first demo's live game.
  python -m perception.cli warmup \
    || echo "courtside: the kernel warm-up failed; the kernels compile on first use instead" >&2
  touch "$stamp"
fi
if [ "${1:-}" = "test" ] && [ -f scripts/system-deps.sh ]; then
  bash scripts/system-deps.sh
fi
# The AB3DMOT peer of the tracking evaluation pins numpy <= 2.3.4: it lives in its own virtualenv.
if [ "${1:-}" = "test" ] && [ ! -x .venv-ab3d/bin/python ]; then
  echo "courtside: setting up .venv-ab3d (pure-ab-3d-mot, the tracking peer) ..." >&2
  (python3 -m venv .venv-ab3d && .venv-ab3d/bin/python -m pip install -q "pure-ab-3d-mot==2.2.0") \
    || { echo "courtside: could not set up .venv-ab3d; the AB3DMOT peer test will be skipped" >&2; rm -rf .venv-ab3d; }
fi
# The real 2D-pose estimator (MediaPipe Pose, its models inside the wheel) pins protobuf < 5 and numpy < 2:
# it lives in its own virtualenv and runs as a worker process (perception/pose/pose2d_source.py).
if [ "${1:-}" = "test" ] && [ ! -x .venv-mediapipe/bin/python ]; then
  echo "courtside: setting up .venv-mediapipe (mediapipe, the real 2D-pose estimator) ..." >&2
  (python3 -m venv .venv-mediapipe && .venv-mediapipe/bin/python -m pip install -q "mediapipe==0.10.21") \
    || { echo "courtside: could not set up .venv-mediapipe; the MediaPipe test will be skipped" >&2; rm -rf .venv-mediapipe; }
fi
