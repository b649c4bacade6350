#!/usr/bin/env bash
# The default test suite: lint, then pytest (slow cases are excluded by pytest's config).
set -euo pipefail
cd "$(dirname "$0")/.."
ruff check .
if [ -x .venv-ab3d/bin/python ] && [ -z "${COURTSIDE_AB3D_PYTHON:-}" ]; then
  export COURTSIDE_AB3D_PYTHON="$PWD/.venv-ab3d/bin/python"
fi
python -m pytest "$@"
