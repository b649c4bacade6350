#!/usr/bin/env bash
# A fresh install's first demo, two revisions alternating: each run unpacks REV with `git archive` into a new
# directory (no __pycache__: no numba cache, as a fresh clone), runs `courtside warmup` first where asked (as
# scripts/bootstrap.sh does), then a demo of SECONDS without the dashboard; every stderr line time-stamped.
#   scripts/fresh_demo_ab.sh OLD_REV NEW_REV OUT_DIR [SECONDS]   (old without warmup, new with; old, new, new, old)
# Reads: OUT_DIR/NAME.log (first column: Unix time; START / WARMED / END with the load), NAME.json (the demo's).
set -u
if [ $# -lt 3 ]; then
  echo "usage: scripts/fresh_demo_ab.sh OLD_REV NEW_REV OUT_DIR [SECONDS]" >&2
  exit 2
fi
repo=$(cd "$(dirname "$0")/.." && pwd)
old=$1 new=$2 out=$3 seconds=${4:-60}
mkdir -p "$out"
stamp() { while IFS= read -r l; do echo "$(date +%s.%N) $l"; done; }
one() {  # name rev warmup(0|1)
  local name=$1 rev=$2 warm=$3 dir=$out/$1
  rm -rf "$dir" && mkdir -p "$dir" && git -C "$repo" archive "$rev" | tar -x -C "$dir" || exit 2
  cd "$dir" || exit 2
  echo "$(date +%s.%N) START load $(cut -d' ' -f1 /proc/loadavg)" > "$out/$name.log"
  if [ "$warm" = 1 ]; then
    PYTHONPATH=$dir nice -n 10 python -m perception.cli warmup --json > "$out/$name.warmup.json" 2> >(stamp >> "$out/$name.log")
    echo "$(date +%s.%N) WARMED load $(cut -d' ' -f1 /proc/loadavg)" >> "$out/$name.log"
  fi
  (PYTHONPATH=$dir nice -n 10 python -m perception.cli demo --seconds "$seconds" --no-dashboard --json --port 0 2>&1 \
    > "$out/$name.json" | stamp) >> "$out/$name.log"
  echo "$(date +%s.%N) END load $(cut -d' ' -f1 /proc/loadavg)" >> "$out/$name.log"
}
one old1 "$old" 0
one new1 "$new" 1
one new2 "$new" 1
one old2 "$old" 0
