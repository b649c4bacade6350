#!/usr/bin/env bash
# System tools some tests use (installed once; each is skipped when already present).
set -euo pipefail
need=()
if [ ${#need[@]} -gt 0 ]; then
  if [ "$(id -u)" = 0 ]; then
    apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq "${need[@]}" >/dev/null
  else
    echo "courtside: please install: ${need[*]}" >&2
  fi
fi
