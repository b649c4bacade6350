"""Frames per second of the 3D web viewer in headless Chromium (WebGL through SwiftShader, no GPU).

    python scripts/bench_viewer.py --players 22 --seconds 10 --runs 3 --json

Starts ``courtside serve`` (simulated walkers) on 127.0.0.1, opens ``/`` in headless Chromium with the flags of
tests/browser/test_viewer3d_browser.py, waits until every player is drawn, then counts the page's rendered
frames (requestAnimationFrame callbacks that drew the scene) over ``--seconds`` in windows of 2 s, ``--runs``
times in the same browser: per run the mean, min and max, the browser's CPU time per frame (from /proc) and the
load average; overall the median of the runs. ``--ceiling`` measures, instead of the viewer, a page whose
only work is clearing a WebGL canvas of the same size every frame: what the browser itself allows here.
Prints progress to stderr and one summary line (or JSON) to stdout. Needs Debian chromium + chromium-driver
and selenium.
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
sys.path.insert(0, str(REPO))  # the repository (tests.browser.helpers, perception) without PYTHONPATH
sys.path.insert(0, str(REPO / "tests" / "browser"))
CEILING = ("data:text/html,<body style='margin:0'><canvas id=c></canvas><script>c.width=innerWidth;"
           "c.height=innerHeight;const g=c.getContext('webgl2',{antialias:false,alpha:false});"
           "window.courtside={renders:0};(function f(){g.clearColor(Math.random(),0,0,1);"
           "g.clear(g.COLOR_BUFFER_BIT|g.DEPTH_BUFFER_BIT);courtside.renders++;requestAnimationFrame(f)})()</script>")


def _parse(argv: list[str] | None) -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--players", type=int, default=22, help="simulated players on court (default 22)")
    p.add_argument("--seconds", type=float, default=10.0, help="measuring time of each run after warm-up (default 10)")
    p.add_argument("--runs", type=int, default=1, help="measuring runs in the same browser (default 1)")
    p.add_argument("--size", default="960,640", help="browser window WIDTH,HEIGHT (default 960,640)")
    p.add_argument("--mode", default="orbit", choices=["orbit", "broadcast", "follow", "eye"], help="camera mode")
    p.add_argument("--quality", choices=["performance", "quality"],
                   help="the page's quality setting (default: the page's own choice, performance on software WebGL)")
    p.add_argument("--no-aa", action="store_true", help="force antialiasing off (?aa=0)")
    p.add_argument("--gpu-compositing", action="store_true",
                   help="composite the page through SwiftShader too (the tests' flags before 2026-12-23)")
    p.add_argument("--ceiling", action="store_true", help="measure a page that only clears a WebGL canvas")
    p.add_argument("--json", action="store_true", help="print the result as JSON")
    args = p.parse_args(argv)
    if args.players < 1 or args.seconds <= 0 or args.runs < 1:
        p.error("--players and --runs must be >= 1 and --seconds > 0")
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


def _measure(drv, tag: str, seconds: float) -> dict:
    """One run: rendered frames per second in 2 s windows, browser CPU ms per frame, load average."""
    windows, cpu_ms, left = [], [], seconds
    while left > 1e-6:
        step = min(2.0, left)
        c0 = _cpu_seconds(tag)
        r0, t0 = drv.execute_script("return [courtside.renders, performance.now()]")
        time.sleep(step)
        r1, t1 = drv.execute_script("return [courtside.renders, performance.now()]")
        c1 = _cpu_seconds(tag)
        windows.append((r1 - r0) / (t1 - t0) * 1000)
        cpu_ms.append((c1 - c0) * 1000 / max(r1 - r0, 1))
        left -= step
        print(f"bench_viewer: {windows[-1]:.1f} frames/s, {cpu_ms[-1]:.0f} ms of browser CPU per frame",
              file=sys.stderr, flush=True)
    return {"fps_mean": round(statistics.fmean(windows), 1), "fps_min": round(min(windows), 1),
            "fps_max": round(max(windows), 1), "cpu_ms_per_frame": round(statistics.median(cpu_ms), 1),
            "load_average_1m": round(os.getloadavg()[0], 2)}


def _browser(args: argparse.Namespace, flags: tuple[str, ...], profile: Path):
    from selenium import webdriver
    from selenium.webdriver.chrome.options import Options
    from selenium.webdriver.chrome.service import Service
    opts = Options()
    opts.binary_location = shutil.which("chromium")
    chosen = [f for f in flags if not f.startswith("--window-size")
              and not (args.gpu_compositing and f == "--disable-gpu-compositing")]
    for flag in (*chosen, f"--window-size={args.size}", f"--user-data-dir={profile}"):
        opts.add_argument(flag)
    return webdriver.Chrome(service=Service(shutil.which("chromedriver")), options=opts), chosen


def _page_state(drv, ceiling: bool) -> dict:
    if ceiling:
        return {"page": "ceiling (WebGL clear only)"}
    drawn, aa, software, quality = drv.execute_script(
        "return [courtside.players.length, courtside.renderer.getContext().getContextAttributes().antialias,"
        " courtside.software, courtside.quality]")
    return {"page": "viewer", "drawn": drawn, "antialias": aa, "software_gl": software, "quality": quality}


def main(argv: list[str] | None = None) -> int:
    args = _parse(argv)
    try:
        from helpers import stop
        from test_viewer3d_browser import FLAGS, TOKEN, _open, _start
    except ImportError as exc:
        print(f"bench_viewer: needs selenium ({exc})", file=sys.stderr)
        return 2
    if not shutil.which("chromium") or not shutil.which("chromedriver"):
        print("bench_viewer: needs chromium and chromedriver (scripts/system-deps.sh)", file=sys.stderr)
        return 2
    tmp = Path(tempfile.mkdtemp(prefix="bench_viewer_"))
    proc, http = _start(["serve", "--players", str(args.players), "--sim-backend", "walkers"], tmp / "serve.log")
    drv, flags = _browser(args, FLAGS, tmp / "profile")
    try:
        query = f"?token={TOKEN}&mode={args.mode}" + ("&aa=0" if args.no_aa else "") + (
            f"&quality={args.quality}" if args.quality else "")
        if args.ceiling:
            drv.get(CEILING)
        else:
            _open(drv, http + "/" + query, args.players)
        time.sleep(2.0)  # warm-up: shaders compiled, buffer filled
        runs = [_measure(drv, str(tmp), args.seconds) for _ in range(args.runs)]
        state = _page_state(drv, args.ceiling)
        version = drv.capabilities.get("browserVersion", "?")
    finally:
        drv.quit()
        stop(proc)
        shutil.rmtree(tmp, ignore_errors=True)
    _report(args, runs, state, version, flags)
    return 0


def _report(args: argparse.Namespace, runs: list[dict], state: dict, version: str, flags: list[str]) -> None:
    result = {"players": args.players, **state, "fps_median": round(statistics.median(r["fps_mean"] for r in runs), 1),
              "cpu_ms_per_frame_median": round(statistics.median(r["cpu_ms_per_frame"] for r in runs), 1), "runs": runs,
              "seconds": args.seconds, "size": args.size, "mode": args.mode, "chromium": version,
              "renderer": "SwiftShader (ANGLE)", "gpu_compositing": args.gpu_compositing, "flags": flags,
              "cpus": os.cpu_count()}
    if args.json:
        print(json.dumps(result))
        return
    loads = ", ".join(str(r["load_average_1m"]) for r in runs)
    print(f"viewer: {result['fps_median']} frames/s (median of {len(runs)} runs: "
          f"{', '.join(str(r['fps_mean']) for r in runs)}) at {args.players} players, {args.size}, "
          f"{result['cpu_ms_per_frame_median']} ms of browser CPU per frame, load {loads} on {result['cpus']} cpus")


if __name__ == "__main__":
    raise SystemExit(main())
