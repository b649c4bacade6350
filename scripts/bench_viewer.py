"""Frames per second of the 3D web viewer in headless Chromium (WebGL through SwiftShader, no GPU).

    python scripts/bench_viewer.py --players 22 --seconds 10 --json

Starts ``courtside serve`` (simulated walkers) on 127.0.0.1, opens ``/`` in headless Chromium with the flags of
tests/browser/test_viewer3d_browser.py, waits until every player is drawn, then counts the page's rendered
frames over ``--seconds`` (in windows of 2 s: mean, min, max). Prints progress to stderr and one summary line
(or JSON) to stdout. Needs Debian chromium + chromium-driver and selenium.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import statistics
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "tests" / "browser"))


def _parse(argv: list[str] | None) -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--players", type=int, default=22, help="simulated players on court (default 22)")
    p.add_argument("--seconds", type=float, default=10.0, help="measuring time after warm-up (default 10)")
    p.add_argument("--size", default="960,640", help="browser window WIDTH,HEIGHT (default 960,640)")
    p.add_argument("--mode", default="orbit", choices=["orbit", "broadcast", "follow", "eye"], help="camera mode")
    p.add_argument("--no-aa", action="store_true", help="force antialiasing off (?aa=0); it is off by default on software WebGL")
    p.add_argument("--json", action="store_true", help="print the result as JSON")
    args = p.parse_args(argv)
    if args.players < 1 or args.seconds <= 0:
        p.error("--players must be >= 1 and --seconds > 0")
    return args


def _cpu_seconds(tag: str) -> float:
    """CPU time (user + system) so far of every process whose command line holds ``tag`` (this run's browser)."""
    total, tick = 0.0, os.sysconf("SC_CLK_TCK")
    for pid in filter(str.isdigit, os.listdir("/proc")):
        try:
            if tag.encode() not in Path(f"/proc/{pid}/cmdline").read_bytes():
                continue
            fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
            total += (int(fields[11]) + int(fields[12])) / tick
        except (OSError, IndexError, ValueError):
            continue
    return total


def main(argv: list[str] | None = None) -> int:
    args = _parse(argv)
    try:
        from helpers import stop as _stop
        from selenium import webdriver
        from selenium.webdriver.chrome.options import Options
        from selenium.webdriver.chrome.service import Service
        from test_viewer3d_browser import FLAGS, TOKEN, _open, _start
    except ImportError as exc:
        print(f"bench_viewer: needs selenium ({exc})", file=sys.stderr)
        return 2
    chromium, driver = shutil.which("chromium"), shutil.which("chromedriver")
    if not chromium or not driver:
        print("bench_viewer: needs chromium and chromedriver (scripts/system-deps.sh)", file=sys.stderr)
        return 2
    tmp = Path(tempfile.mkdtemp(prefix="bench_viewer_"))
    proc, http = _start(["serve", "--players", str(args.players), "--sim-backend", "walkers"], tmp / "serve.log")
    opts = Options()
    opts.binary_location = chromium
    for flag in (*[f for f in FLAGS if not f.startswith("--window-size")], f"--window-size={args.size}",
                 f"--user-data-dir={tmp / 'profile'}"):
        opts.add_argument(flag)
    drv = webdriver.Chrome(service=Service(driver), options=opts)
    try:
        query = f"?token={TOKEN}&mode={args.mode}" + ("&aa=0" if args.no_aa else "")
        _open(drv, http + "/" + query, args.players)
        time.sleep(2.0)  # warm-up: shaders compiled, buffer filled
        windows, cpu_ms, left = [], [], args.seconds
        while left > 1e-6:
            step = min(2.0, left)
            c0 = _cpu_seconds(str(tmp))
            r0, t0 = drv.execute_script("return [courtside.renders, performance.now()]")
            time.sleep(step)
            r1, t1 = drv.execute_script("return [courtside.renders, performance.now()]")
            c1 = _cpu_seconds(str(tmp))
            windows.append((r1 - r0) / (t1 - t0) * 1000)
            cpu_ms.append((c1 - c0) * 1000 / max(r1 - r0, 1))
            left -= step
            print(f"bench_viewer: {windows[-1]:.1f} frames/s, {cpu_ms[-1]:.0f} ms of browser CPU per frame",
                  file=sys.stderr, flush=True)
        drawn, aa, software = drv.execute_script("return [courtside.players.length,"
                                                 " courtside.renderer.getContext().getContextAttributes().antialias,"
                                                 " courtside.software]")
        version = drv.capabilities.get("browserVersion", "?")
    finally:
        drv.quit()
        _stop(proc)
        shutil.rmtree(tmp, ignore_errors=True)
    result = {"players": args.players, "drawn": drawn, "fps_mean": round(statistics.fmean(windows), 1),
              "fps_min": round(min(windows), 1), "fps_max": round(max(windows), 1),
              "cpu_ms_per_frame": round(statistics.median(cpu_ms), 1), "seconds": args.seconds,
              "size": args.size, "mode": args.mode, "antialias": aa, "software_gl": software, "chromium": version,
              "renderer": "SwiftShader (ANGLE)", "load_average_1m": round(os.getloadavg()[0], 2),
              "cpus": os.cpu_count()}
    if args.json:
        print(json.dumps(result))
    else:
        print(f"viewer: {result['fps_mean']} frames/s (min {result['fps_min']}, max {result['fps_max']}) at "
              f"{args.players} players, {args.size}, {result['cpu_ms_per_frame']} ms of browser CPU per frame, "
              f"load {result['load_average_1m']} on {result['cpus']} cpus")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
