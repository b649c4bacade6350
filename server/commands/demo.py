"""``courtside demo``: a simulated game -> server -> dashboard in one command, printing the URLs.

Runs on embedded defaults with no arguments: a simulated 10-player basketball game (``perception.sim``:
LiDAR point clouds, camera images, simulated 2D poses) through the perception loop (``perception.pipeline``:
geometric detection, tracking, pose, stats) -- published as fast as the CPU manages, a few frames per second
on a 2-core machine -- on ws://127.0.0.1:8765/, and the Streamlit dashboard (``dashboard/app.py``) on
http://127.0.0.1:8501/ reading that stream (env ``COURTSIDE_STREAM_URL``; the dashboard listens on
``--host`` too, and gets ``--token``). A port already in use is one line naming it (exit status 2). ``--ground-truth`` streams the
simulated ground truth at the full 10 Hz instead (no perception).
"""

from __future__ import annotations

import argparse
import asyncio
import os
import shutil
import socket
import subprocess
import sys
from pathlib import Path

from perception.argtypes import int_in, port_number
from perception.device import add_device_arguments
from server.commands.common import add_server_arguments, print_result, run_server
from server.source import SIM_BACKENDS, SimulatedSource

__all__ = ["add_arguments", "run", "DASHBOARD_APP", "port_clash"]

DASHBOARD_APP = Path(__file__).resolve().parents[2] / "dashboard" / "app.py"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--players", type=int_in(1, 64), default=10, help="simulated players, 1..64 (default 10)")
    parser.add_argument("--seed", type=int, default=1, help="simulation seed (default 1)")
    parser.add_argument("--sim-backend", choices=SIM_BACKENDS, default="auto", help="simulated game backend")
    parser.add_argument("--ground-truth", action="store_true",
                        help="stream the simulated ground truth at the full 10 Hz instead of running the perception "
                             "loop (detection, tracking, pose, stats), which runs at a few frames/s on a 2-core CPU")
    parser.add_argument("--pose", default="fast", choices=["none", "triangulation", "fast", "full"],
                        help="pose stage of the perception loop (default fast: the PointVoxel fast variant)")
    parser.add_argument("--config", default=None, metavar="FILE",
                        help="YAML config of the perception loop (sections detection, tracking, pose, analytics); "
                             "default: the built-in defaults")
    parser.add_argument("--team-sheet", default=None, metavar="FILE",
                        help="a team-sheet YAML (docs/FORMAT.md section 5): names, numbers, teams and kit colours "
                             "into the roster, officials out of the stats, its head count as the roster size")
    parser.add_argument("--no-dashboard", action="store_true", help="do not start the Streamlit dashboard")
    parser.add_argument("--dashboard-port", type=port_number, default=8501, help="dashboard port (default 8501)")
    parser.add_argument("--record", default=None, metavar="FILE", help="also record the stream to FILE")
    add_device_arguments(parser)
    add_server_arguments(parser)


def port_clash(host: str, port: int) -> str | None:
    """Why ``host:port`` cannot be listened on (another server holds it, or the address is not this
    machine's), or None when it can (port 0: any free port)."""
    if not port:
        return None
    try:
        infos = socket.getaddrinfo(host, port, type=socket.SOCK_STREAM)
    except OSError as exc:
        return f"cannot resolve {host!r}: {exc.strerror or exc}"
    family, _, _, _, addr = infos[0]
    with socket.socket(family, socket.SOCK_STREAM) as s:
        s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)  # as the servers do: TIME_WAIT is no clash
        try:
            s.bind(addr)
        except OSError as exc:
            return exc.strerror or str(exc)
    return None


def _start_dashboard(url: str, port: int, host: str = "127.0.0.1", token: str | None = None,
                     units: str = "kmh") -> subprocess.Popen | None:
    if not DASHBOARD_APP.exists():
        print(f"courtside: no dashboard yet ({DASHBOARD_APP} is missing); streaming only", file=sys.stderr)
        return None
    streamlit = shutil.which("streamlit")
    cmd = [streamlit] if streamlit else [sys.executable, "-m", "streamlit"]
    cmd += ["run", str(DASHBOARD_APP), "--server.address", host, "--server.port", str(port), "--server.headless",
            "true", "--browser.gatherUsageStats", "false", "--", "--stream", url]
    root = str(DASHBOARD_APP.parents[1])  # the app imports this checkout's packages, installed or not
    env = dict(os.environ, COURTSIDE_STREAM_URL=url, COURTSIDE_UNITS=units,  # one unit: overlay, dashboard
               PYTHONPATH=os.pathsep.join(p for p in (root, os.environ.get("PYTHONPATH", "")) if p))
    if token:
        env["COURTSIDE_TOKEN"] = token  # the dashboard passes it on to the stream and /stats.json
    return subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)


def _demo_source(args: argparse.Namespace):
    """The demo's game: the simulated sensors through perception (default) or the ground truth, with the team
    sheet; ``--config``'s analytics section drives the stream's own stats engine too."""
    from perception.config import load_config
    from server.teamsheet import load_sheet, with_roster_size, with_team_sheet

    sheet = load_sheet(args.team_sheet)
    if not args.ground_truth:
        from perception.device import apply
        from perception.pipeline import PipelineOptions
        from server.source import PerceptionSource

        config = with_roster_size(load_config(args.config) if args.config else None, sheet)
        device = apply(args, config.pose.threads if config is not None else None)
        options = PipelineOptions(pose=None if args.pose == "none" else args.pose, device=str(device))
        print("courtside demo: building the simulator and the perception loop (with no numba cache yet its "
              "kernels compile here, minutes on 2 cores; `courtside warmup` does it ahead) ...", file=sys.stderr,
              flush=True)
        source = PerceptionSource(players=args.players, seed=args.seed, game_id="demo", pipeline_options=options,
                                  config=config, sim_process=True)
    else:
        source = SimulatedSource(players=args.players, seed=args.seed, backend=args.sim_backend, game_id="demo",
                                 loop=True)
    source = with_team_sheet(source, sheet)
    if args.config:
        source.info.analytics = load_config(args.config).analytics
    return source


def run(args: argparse.Namespace) -> int:
    clashes = [(name, port) for name, port in (("--port", args.port), ("--dashboard-port", args.dashboard_port))
               if not (name == "--dashboard-port" and args.no_dashboard)]
    for name, port in clashes:
        why = port_clash(args.host, port)
        if why is not None:
            print(f"courtside demo: cannot listen on {args.host}:{port} ({name}): {why}; stop the other server "
                  f"or choose another {name}", file=sys.stderr)
            return 2
    source = _demo_source(args)
    dash: list[subprocess.Popen] = []

    def ready(server) -> None:
        http = server.url.replace("ws", "http", 1).rstrip("/")
        lines = [f"  stream     {server.url}", f"  viewer     {http}/  (3D, WebXR)", f"  health     {http}/healthz",
                 f"  metrics    {http}/metrics"]
        lines += [f"  {path[1:]:<10} {http}{path}" for path in sorted(server.routes)
                  if path not in ("/", "/3d", "/viewer", "/healthz", "/metrics") and not path.startswith("/static/")]
        if not args.no_dashboard:
            proc = _start_dashboard(server.url, args.dashboard_port, server.host, args.token, args.units)
            if proc is not None:
                dash.append(proc)
                lines.append(f"  dashboard  http://{server.host}:{args.dashboard_port}/")
        print("courtside demo is running (Ctrl-C to stop):\n" + "\n".join(lines), file=sys.stderr, flush=True)

    recorder = None
    if args.record:
        from server.hub import Hub
        from server.recorder import Recorder

        recorder = Recorder(args.record, Hub(source.info).hello, {"source": source.info.description})
    try:
        result = asyncio.run(run_server(source, args, recorder=recorder, on_ready=ready))
    finally:
        for proc in dash:
            proc.terminate()
            try:
                proc.wait(5)
            except subprocess.TimeoutExpired:
                proc.kill()
    print_result(result, args.json)
    return 0
