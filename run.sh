#!/usr/bin/env bash
# Courtside on a fresh machine: sets up .venv (and the test tools) on first use, then runs.
#   ./run.sh demo [ARGS]   simulated game -> perception -> server -> dashboard
#   ./run.sh test [ARGS]   the default test suite (pytest)
#   ./run.sh ARGS          any other `courtside` command
set -euo pipefail
cd "$(dirname "$0")"
bash scripts/bootstrap.sh "${1:-}"
# shellcheck disable=SC1091
source .venv/bin/activate
case "${1:-}" in
  test) shift; exec bash scripts/test.sh "$@" ;;
  "") exec courtside --help ;;
  *) exec courtside "$@" ;;
esac
