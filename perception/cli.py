"""The `courtside` command line.

Each command lives in its own module exposing ``add_arguments(parser)`` and ``run(args) -> int``;
this file only lists them. ``bench``, ``eval`` and ``train`` are groups whose targets are listed the
same way. A module is imported only when its command is asked for (or for ``--help``).
"""

from __future__ import annotations

import argparse
import importlib
import logging
import sys

from perception.errors import CourtsideError

__all__ = ["main", "COMMANDS", "GROUPS"]

# command -> (module, one-line help)
COMMANDS: dict[str, tuple[str, str]] = {
    "simulate": ("perception.sim.cli", "simulate a game on a rig and write a sequence directory"),
    "dataset": ("perception.tools.io.cli", "inspect a dataset directory (ours or the paper's BasketBall layout)"),
    "view": ("perception.viewer", "draw a frame: camera images with boxes/skeletons and a bird's-eye plot"),
    "serve": ("server.commands.serve", "stream a game (simulated, a sequence directory or a recording) over WebSocket"),
    "replay": ("server.commands.replay", "serve a recording with seek and --speed"),
    "edge": ("server.commands.edge", "an edge server: fan a game out from NATS to its own viewers"),
    "demo": ("server.commands.demo", "simulated game -> server -> dashboard in one command, printing the URLs"),
    "warmup": ("server.commands.warmup", "compile every numba kernel now (a fresh install's first run would, "
               "some on a live game's first frames); scripts/bootstrap.sh runs it once"),
    "stats": ("perception.tools.analytics.cli", "player statistics (distance, speeds, sprints, zones, heatmaps) of a "
              "recording, sequence or provider file"),
    "emulate": ("perception.tools.live.cli_emulate", "emulated Livox units and cameras of a recorded game on loopback "
                "(real SDK 1 packets and MJPEG over HTTP)"),
    "record-raw": ("perception.tools.live.cli_record", "record live sensors (a rig file's live section) to a sequence "
                   "directory and .lvx"),
    "config": ("perception.config_schema", "the configuration reference (--schema: every field's type, default "
               "and doc) or a YAML's effective config"),
    "pose2d": ("perception.tools.pose.cli_pose2d", "run a real 2D-pose estimator (MediaPipe) on a dataset's player "
               "crops; write pose_2d_ped JSON and its agreement with the dataset's own 2D poses"),
}

# group -> target -> (module, one-line help)
GROUPS: dict[str, dict[str, tuple[str, str]]] = {
    "bench": {
        "simulate": ("perception.sim.bench", "simulator frames per second"),
        "pipeline": ("perception.bench_pipeline", "the whole perception loop: per-stage ms and frames/s"),
        "motion": ("perception.sim.bench_motion", "motion source + body animator + capsules, ms per frame"),
        "io": ("perception.tools.io.bench", "sequence write/read frames per second, point-cloud file readers, Livox "
               "packet decoding"),
        "live": ("perception.tools.live.bench", "a recorded game through emulated Livox units and cameras: windows "
                 "assembled, points delivered, CPU, faults"),
        "tracking": ("perception.tools.tracking.cli_bench", "tracker step time vs pure-ab-3d-mot"),
        "stream": ("server.bench", "stream fan-out: added latency, CPU and bytes per frame for N viewers"),
        "fanout": ("server.bench_fanout", "hub fan-out ms per frame: default vs per-viewer 1,000-id filters"),
        "stats": ("perception.tools.analytics.bench", "live stats engine: microseconds per player per frame"),
        "detection": ("perception.tools.detection.bench", "detector milliseconds per frame (geometric, BEV network)"),
        "pose": ("perception.tools.pose.bench", "3D pose milliseconds per player (fast, full, paper-size, triangulation)"),
        "dashboard": ("dashboard.bench", "dashboard refresh milliseconds with N players at 10 Hz, per view"),
        "clock": ("server.bench_clock", "game clock: bytes per Stats, per-period splits µs, command-to-viewer ms"),
    },
    "eval": {
        "tracking": ("perception.tools.tracking.cli_eval", "tracking HOTA/MOTA/IDF1 per ablation and peer"),
        "stats": ("perception.analytics.validation", "player statistics vs Hawk-Eye's own speed and distance"),
        "stats-e2e": ("perception.tools.analytics.e2e", "player statistics after simulated sensors, detection, tracking "
                      "and identities vs the provider's / ground truth"),
        "detection": ("perception.evaluation.detection", "detection precision/recall/AP, close pairs, speed"),
        "pose": ("perception.evaluation.pose", "3D pose MPJPE / PA-MPJPE / PCP per input mode, triangulation, ablation"),
        "panoptic": ("perception.evaluation.pose_panoptic", "3D pose on real CMU Panoptic motion and calibrations "
                     "(projected ground-truth 2D): triangulation and the camera-only checkpoints"),
    },
    "train": {
        "reid": ("perception.tools.tracking.cli_train", "train the appearance CNN on simulator crops"),
        "detector": ("perception.tools.detection.bev_train", "train the multimodal BEV detection network"),
        "pose": ("perception.tools.pose.train", "train PointVoxel 3D pose (supervised, or unsupervised adaptation)"),
        "calibration": ("perception.pose.calibration", "fit a pose checkpoint's per-joint confidence calibration "
                        "on training/validation sequences"),
    },
    "recording": {
        "check": ("server.commands.recording", "report a recording's damaged records and index; --repair rewrites it"),
    },
}

GROUP_HELP = {
    "bench": "measure speed (JSON results for BENCHMARKS.md)",
    "eval": "measure accuracy against ground truth",
    "train": "train a learned model",
    "recording": "check and repair stream recordings",
}


def _load(module: str):
    return importlib.import_module(module)


class _Parser(argparse.ArgumentParser):
    """argparse with a one-line usage error: ``courtside CMD: error: argument --x: why (see --help)``, exit 2."""

    def error(self, message: str):
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def build_parser(argv: list[str] | None = None) -> argparse.ArgumentParser:
    parser = _Parser(prog="courtside", description="Courtside: live 3D players from "
                     "LiDAR + camera nodes around a court.")
    parser.add_argument("-v", "--verbose", action="store_true", help="log debug messages")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    argv = sys.argv[1:] if argv is None else argv
    wanted = next((a for a in argv if not a.startswith("-")), None)
    for name, (module, help_text) in COMMANDS.items():
        p = sub.add_parser(name, help=help_text, description=help_text)
        if wanted == name:
            mod = _load(module)
            mod.add_arguments(p)
            p.set_defaults(_run=mod.run)
    for group, targets in GROUPS.items():
        gp = sub.add_parser(group, help=GROUP_HELP[group], description=GROUP_HELP[group])
        gsub = gp.add_subparsers(dest="target", metavar="TARGET")
        rest = argv[argv.index(group) + 1:] if wanted == group else []
        wanted_target = next((a for a in rest if not a.startswith("-")), None)
        for tname, (module, help_text) in targets.items():
            tp = gsub.add_parser(tname, help=help_text, description=help_text)
            if wanted == group and wanted_target == tname:
                mod = _load(module)
                mod.add_arguments(tp)
                tp.set_defaults(_run=mod.run)
    return parser


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    _default_threads(_threads_arg(argv))  # before the parser imports the command's modules (numba reads it then)
    parser = build_parser(argv)
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.DEBUG if args.verbose else logging.INFO,
                        format="%(asctime)s %(levelname)s %(name)s: %(message)s")
    run = getattr(args, "_run", None)
    if run is None:
        parser.print_help()
        return 2
    try:
        return int(run(args) or 0)
    except CourtsideError as exc:
        return _fail(args, f"courtside: error: {exc}")
    except KeyboardInterrupt:
        print("courtside: interrupted", file=sys.stderr)
        return 130
    except (OSError, ValueError, RecursionError, MemoryError) as exc:  # bad input the command did not name
        return _fail(args, f"courtside: error: {_describe(exc)}")
    except Exception as exc:  # noqa: BLE001 - a bug: one line, the traceback with -v
        return _fail(args, f"courtside: internal error: {type(exc).__name__}: {exc} (run with -v for the traceback)")


def _threads_arg(argv: list[str]) -> int | None:
    """The ``--threads N`` / ``--threads=N`` of the raw arguments (a positive integer), else None; argparse
    still checks the value."""
    for i, arg in enumerate(argv):
        value = arg.partition("=")[2] if arg.startswith("--threads=") else None
        if arg == "--threads" and i + 1 < len(argv):
            value = argv[i + 1]
        if value is not None and value.isdigit() and int(value) > 0:
            return int(value)
    return None


def _default_threads(threads: int | None) -> None:
    """Torch's and the compiled kernels' CPU thread count, set here once for every command before torch and
    numba are imported (building the parser imports the command's modules): ``--threads`` where given, else
    the environment's OMP_NUM_THREADS, else 1 (two threads oversubscribe a shared 2-core CPU, measured in
    docs/bench/pose.md). numba sizes its pool from NUMBA_NUM_THREADS when it is imported and re-reads it at
    every compile, so it is never changed once numba is loaded. Library code sets none; commands with ``--device`` also
    call ``perception.device.apply``."""
    import os

    if threads:
        os.environ["OMP_NUM_THREADS"] = str(threads)
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    if "numba" not in sys.modules:  # once numba is loaded (a second command in one process) its pool stays
        if threads:
            os.environ["NUMBA_NUM_THREADS"] = str(threads)
        os.environ.setdefault("NUMBA_NUM_THREADS", os.environ["OMP_NUM_THREADS"])
    if os.environ.get("NUMBA_NUM_THREADS", "1") != "1":  # idle OpenMP threads sleep, not spin (docs/pose.md)
        os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")


def _describe(exc: BaseException) -> str:
    if isinstance(exc, OSError) and exc.filename:
        return f"{exc.filename}: {exc.strerror or exc}"
    if isinstance(exc, RecursionError):
        return "input nested too deeply"
    return f"{type(exc).__name__}: {exc}"


def _fail(args: argparse.Namespace, line: str) -> int:
    """One line on stderr (and the traceback with -v); exit status 1 (bad input)."""
    if getattr(args, "verbose", False):
        import traceback

        traceback.print_exc()
    print(line.splitlines()[0] if line else line, file=sys.stderr)
    return 1


if __name__ == "__main__":
    sys.exit(main())
