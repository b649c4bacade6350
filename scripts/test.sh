#!/usr/bin/env bash
# The default test suite: lint, then pytest (slow cases are excluded by pytest's config).
set -euo pipefail
cd "$(dirname "$0")/.."
ruff check .
python -m pytest "$@"
