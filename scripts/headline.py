"""Run the headline benchmarks with the shipped defaults and record them for BENCHMARKS.md.

    python scripts/headline.py --list                 # the rows and their commands
    python scripts/headline.py --run                  # run every row (long: about half an hour on 2 cores)
    python scripts/headline.py --run --only pose_ms   # one row
    python scripts/make_benchmarks.py                 # then rebuild BENCHMARKS.md

Each row is one `courtside ... --json` command and the place of its figure in the JSON it prints. Results go to
docs/bench/headline.json with the date, the machine and its load, so the table says where each figure came from.
"""

from __future__ import annotations

import argparse
import datetime as dt
import json
import math
import os
import platform
import shlex
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "docs" / "bench" / "headline.json"


@dataclass(frozen=True)
class Headline:
    """One headline figure: the command that measures it and where the figure sits in its JSON."""

    key: str
    figure: str
    goal: str
    command: str
    path: str
    unit: str
    digits: int = 1
    setup: str = ""  # a command run first (e.g. simulating the test sequence), its output not read


SIM = "courtside simulate --no-images --image-scale 0.25 --rate-hz 5 --players 10 --seconds 20"
TMP = "/tmp/courtside-headline"
POSE_ID = f"courtside eval pose {TMP}/pose_gait14 --max-samples 800 --json"
POSE_KINDS = f"courtside eval pose {TMP}/pose_kinds51 --max-samples 800 --json"
SETUP_ID = f"{SIM} --seed 14 --out {TMP}/pose_gait14"
SETUP_KINDS = f"{SIM} --seed 51 --body-motion poses:layup,rebound,fall,sitting@0.8 --out {TMP}/pose_kinds51"
DETECT = "courtside eval detection --sim-seeds 31,32,33 --sim-seconds 10 --sim-spectators 4 --json"
TRACK = ("courtside eval tracking " + " ".join(f"sim:basketball-4:10:procedural:30:{s}" for s in range(71, 76))
         + " --detector geometric --ablation full --json")
STATS = "courtside eval stats --json"
STREAM = "courtside bench stream --clients 1000 --json"

HEADLINES: tuple[Headline, ...] = (
    Headline("pipeline_bb4", "perception loop, basketball-4, 10 players (geometric detector, appearance, fast pose; both cores)",
             "≥ 20 frames/s", "courtside bench pipeline --json", "frames_per_s", "frames/s"),
    Headline("pipeline_soccer16", "perception loop, soccer-16, 22 players + 3 officials (both cores)",
             "≥ 10 frames/s", "courtside bench pipeline --rig soccer-16 --players 22 --frames 20 --json",
             "frames_per_s", "frames/s"),
    Headline("detection_recall", "detection recall at 0.5 m, unseen simulator seeds 31-33 with spectators",
             "≥ 0.97", DETECT, "recall/0.5", "", 4),
    Headline("detection_precision", "detection precision at 0.5 m, the same runs", "≥ 0.97", DETECT,
             "precision/0.5", "", 4),
    Headline("tracking_hota", "tracking HOTA, basketball-4, unseen seeds 71-75, geometric detector", "≥ 75",
             TRACK, "rows[method=full]/HOTA", "", 2),
    Headline("pose_mpjpe_id", "fast pose MPJPE, gait motion (seed 14, not trained on), simulated 2D",
             "≤ 30 mm", POSE_ID, "rows[row=fast]/mpjpe_mm", "mm", 1, SETUP_ID),
    Headline("pose_mpjpe_kinds", "fast pose MPJPE, held-out motion kinds (lay-up, rebound, fall, sitting; seed 51)",
             "≤ 35 mm", POSE_KINDS, "rows[row=fast]/mpjpe_mm", "mm", 1, SETUP_KINDS),
    Headline("pose_mpjpe_heatmaps", "camera-only pose (heatmaps.pt), held-out motion kinds, seed 51", "≤ 50 mm",
             POSE_KINDS, "rows[row=heatmaps]/mpjpe_mm", "mm", 1, SETUP_KINDS),
    Headline("pose_mpjpe_points", "LiDAR-only pose (points.pt), gait motion, seed 14 (not trained on)", "≤ 70 mm", POSE_ID,
             "rows[row=points]/mpjpe_mm", "mm", 1, SETUP_ID),
    Headline("pose_ms", "fast pose network, one core", "≤ 10 ms per player",
             "courtside bench pose --json", "rows[estimator=fast]/ms_per_player", "ms/player", 2),
    Headline("stats_distance", "distance error after 5 cm position noise, Hawk-Eye minute 1, worst person",
             "≤ 1 %", STATS, "files[0]/noisy/summary/players_and_referee/max_abs_distance_err_pct", "%", 2),
    Headline("stats_top_speed", "top-speed error after 5 cm position noise, Hawk-Eye minute 1, worst person",
             "≤ 0.2 m/s", STATS, "files[0]/noisy/summary/players_and_referee/max_abs_top_err_mps", "m/s", 3),
    Headline("stream_p99", "stream: added latency p99 at 1,000 viewers, 10 Hz", "≤ 20 ms", STREAM,
             "results[mode=shared]/added_ms_p99", "ms"),
    Headline("stream_cpu", "stream: server CPU at 1,000 viewers, 10 Hz", "≤ 0.10 cores", STREAM,
             "results[mode=shared]/server_cpu", "cores", 3),
    Headline("livox_decode", "Livox SDK 1 packet decoding (Cartesian), one core", "≥ 2 M points/s",
             "courtside bench io --json", "livox_decode_type0_mpts_s", "M points/s"),
    Headline("dashboard_p95", "dashboard refresh p95, 22 players, 10 min of history", "≤ 300 ms",
             "courtside bench dashboard --json", "refresh_ms/p95", "ms", 0),
)


def lookup(data, path: str):
    """The value at a `/`-separated path; `name[k=v]` picks the first list item whose field k equals v,
    `name[i]` the i-th item."""
    value = data
    for part in path.split("/"):
        name, _, sel = part.partition("[")
        if name:
            value = value[name]
        if sel:
            sel = sel.rstrip("]")
            if "=" in sel:
                k, v = sel.split("=", 1)
                value = next(item for item in value if str(item.get(k)) == v)
            else:
                value = value[int(sel)]
    return value


def machine() -> str:
    """This machine in one line: cores, CPU model, memory, accelerator."""
    model = platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    mem = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES") / 2**30
    return f"{os.cpu_count()}-core {model}, {mem:.0f} GiB, CPU only"


def _courtside(command: str) -> subprocess.CompletedProcess:
    """Run a `courtside ...` command line with this checkout's code."""
    return subprocess.run([sys.executable, "-m", "perception.cli", *shlex.split(command)[1:]],
                          cwd=ROOT, capture_output=True, text=True)


def _commit() -> str:
    proc = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, capture_output=True, text=True)
    return proc.stdout.strip() or "?"


def run_row(row: Headline, memo: dict) -> dict:
    """Run one row's command (once per setup + command in a run) and return its record."""
    load = os.getloadavg()[0]
    if (row.setup, row.command) not in memo:
        if row.setup:
            _courtside(row.setup)
        t0 = time.monotonic()
        memo[row.setup, row.command] = (_courtside(row.command), time.monotonic() - t0)
    proc, wall = memo[row.setup, row.command]
    record = {"command": row.command, "setup": row.setup, "date": dt.date.today().isoformat(),
              "machine": machine(), "commit": _commit(), "load_avg_1min_before": round(load, 2),
              "wall_s": round(wall, 1)}
    if proc.returncode != 0:
        tail = (proc.stderr.strip().splitlines() or ["(no output)"])[-1]
        return {**record, "value": None, "error": f"exit {proc.returncode}: {tail}"}
    try:
        value = float(lookup(json.loads(proc.stdout), row.path))
    except (ValueError, KeyError, IndexError, StopIteration, TypeError) as exc:
        return {**record, "value": None, "error": f"no figure at {row.path}: {exc!r}"}
    return {**record, "value": round(value, 6) if math.isfinite(value) else None}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--run", action="store_true", help="run the rows and record them in docs/bench/headline.json")
    ap.add_argument("--only", default="", help="comma list of row keys (default: all)")
    ap.add_argument("--list", action="store_true", help="print the rows and their commands")
    ap.add_argument("--json", action="store_true", help="print the records as JSON")
    args = ap.parse_args(argv)
    keys = [k for k in args.only.split(",") if k]
    unknown = [k for k in keys if k not in {h.key for h in HEADLINES}]
    if unknown:
        print(f"headline: --only: unknown row {unknown[0]!r}", file=sys.stderr)
        return 2
    rows = [h for h in HEADLINES if not keys or h.key in keys]
    if args.list or not args.run:
        for h in rows:
            print(f"{h.key:22s} {h.command}")
        return 0
    results = json.loads(RESULTS.read_text()) if RESULTS.exists() else {}
    memo: dict = {}
    for i, row in enumerate(rows, 1):
        print(f"headline [{i}/{len(rows)}] {row.key}: {row.command}", file=sys.stderr, flush=True)
        results[row.key] = run_row(row, memo)
        print(f"headline [{i}/{len(rows)}] {row.key}: {results[row.key].get('value')} {row.unit}", file=sys.stderr)
        RESULTS.write_text(json.dumps(results, indent=1, sort_keys=True) + "\n")
    if args.json:
        print(json.dumps({k: results[k] for k in (r.key for r in rows)}, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
