"""`courtside bench pipeline`: the whole perception loop's speed on simulated frames.

The frames are simulated first (not timed), then detection + tracking + pose + stats run on them one by one
(with ``--pose-process``: pose in a child process one frame behind, ``PipelineOptions.pose_process``; with
``--overlap``: in a worker thread, ``PipelineOptions.overlap`` — by default (``auto``) whenever the process may
use two or more cores); the result is per-stage milliseconds (mean,
p50, p99) and end-to-end frames per second.

Beside frames/s the JSON says what the run's wall clock was made of, so a slow run can be told from slow code:
per thread the CPU ms a frame (``thread_cpu_ms``) and the ms a frame it was ready to run but waited for a core
(``thread_wait_ms``: other processes had it; Linux's schedstat), the frame-to-frame intervals (``frame_ms``),
and the machine's own speed just before and after the timed frames (``machine_ref_ms``: thread-CPU ms of a
fixed pure-Python loop, `perception.timing.machine_ref_ms`; on the project's 2-core VM it reads ~17 in its fast
phase and ~30 in its slow one, where the same code's frames cost ~1.5x the CPU), and the CPU ms a frame the
hypervisor gave to other guests while ours were ready (``steal_ms``, `perception.timing.steal_s`).
"""

from __future__ import annotations

import argparse
import json
import os
import time

from perception.argtypes import int_in, positive_float, positive_int
from perception.progress import progress
from perception.timing import machine_ref_ms, steal_s, thread_wait_s

__all__ = ["add_arguments", "run"]


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--rig", default="basketball-4", help="rig preset or YAML file (default basketball-4)")
    p.add_argument("--players", type=positive_int, default=10, help="players on the court (default 10)")
    p.add_argument("--frames", type=positive_int, default=50, help="frames to time (default 50)")
    p.add_argument("--warmup", type=int_in(0, 100_000), default=5, help="untimed frames first (default 5)")
    p.add_argument("--seed", type=int, default=11, help="simulator seed (default 11)")
    p.add_argument("--image-scale", type=positive_float, default=0.5, help="camera image scale (default 0.5)")
    p.add_argument("--detector", default="geometric", help="geometric | bev (default geometric)")
    p.add_argument("--pose", default="fast", help="none | triangulation | fast | full (default fast)")
    p.add_argument("--no-appearance", action="store_true", help="track on geometry only")
    p.add_argument("--pose-process", action="store_true",
                   help="run pose in a child process, one frame behind detection + tracking (uses a second core)")
    p.add_argument("--overlap", nargs="?", const="on", default="auto", choices=("auto", "on", "off"),
                   help="run pose in a worker thread, one frame behind detection + tracking (uses a second core): "
                        "on, off, or auto (default: on when this process may use two or more cores and pose "
                        "runs in-process; a bare --overlap means on)")
    p.add_argument("--no-balance", action="store_true",
                   help="with --overlap: the pose thread back-projects every player's heatmaps (by default the "
                        "detection thread takes a share that evens out the two threads' CPU)")
    p.add_argument("--switch-ms", type=float, default=None,
                   help="with --overlap: the interpreter's thread switch interval during the run, ms, e.g. 0.5 "
                        "(default PipelineOptions.overlap_switch_ms, 0: Python's own, 5)")
    from perception.device import add_device_arguments

    add_device_arguments(p, threads_default=1)  # 1: on a 2-core CPU two threads contend with the other stages
    p.add_argument("--json", action="store_true", help="print the result as JSON")


def run(args: argparse.Namespace) -> int:
    from perception.device import apply
    from perception.pipeline import Pipeline, PipelineOptions
    from perception.sim import SimConfig, Simulator

    device = apply(args)
    if args.switch_ms is not None and not args.switch_ms >= 0:
        raise SystemExit(f"bench pipeline: --switch-ms must be >= 0, got {args.switch_ms}")
    n = args.frames + args.warmup
    sim = Simulator(SimConfig(rig=args.rig, players=args.players, seconds=n / 10.0 + 0.05, seed=args.seed,
                              image_scale=args.image_scale, render_images=True, pose2d=True))
    frames = []
    for frame, _gt in progress(sim.frames(), total=n, desc="simulating", unit="frame"):
        frames.append(frame)
        if len(frames) >= n:
            break
    pose = None if args.pose == "none" else args.pose
    overlap = resolve_overlap(args.overlap, pose, args.pose_process)
    switch = {} if args.switch_ms is None else {"overlap_switch_ms": args.switch_ms}
    pipe = Pipeline(sim.rig, sim.court, options=PipelineOptions(detector=args.detector, pose=pose,
                                                                appearance=not args.no_appearance,
                                                                device=str(device), pose_process=args.pose_process,
                                                                overlap=overlap,
                                                                overlap_balance=not args.no_balance, **switch))
    ref_before = machine_ref_ms()
    steal_before = steal_s()
    wall, threads_cpu, threads_wait, intervals = _timed_run(pipe, frames, args.warmup)
    steal_after = steal_s()
    ref_after = machine_ref_ms()
    timed = max(1, len(frames) - args.warmup)
    result = {
        "rig": args.rig, "players": args.players, "frames": len(frames) - args.warmup,
        "detector": args.detector, "pose": args.pose, "appearance": not args.no_appearance,
        "device": str(device), "threads": args.threads, "pose_process": args.pose_process,
        "overlap": overlap, "overlap_mode": args.overlap, "overlap_balance": overlap and not args.no_balance,
        "switch_ms": pipe.options.overlap_switch_ms if overlap else None,
        "load_avg_1m": round(os.getloadavg()[0], 2),
        "frames_per_s": (len(frames) - args.warmup) / wall if wall > 0 else 0.0,
        # CPU ms a timed frame of the calling thread and (with --overlap) of the pose thread
        "thread_cpu_ms": {k: round(1000 * v / timed, 1) for k, v in threads_cpu.items()},
        # ms a timed frame each thread was runnable but waited for a core (absent where the OS has no schedstat)
        "thread_wait_ms": {k: round(1000 * v / timed, 1) for k, v in threads_wait.items()},
        "frame_ms": _interval_summary(intervals),
        "machine_ref_ms": {"before": round(ref_before, 2), "after": round(ref_after, 2)},
        # CPU ms a timed frame the hypervisor gave to others while the VM's CPUs were ready (None: not Linux)
        "steal_ms": _per_frame(steal_before, steal_after, timed),
        "stages_ms": pipe.timers.summary(),
    }
    if args.json:
        print(json.dumps(result, indent=2))
    else:
        st = " ".join(f"{k}={v['mean_ms']:.1f}ms" for k, v in result["stages_ms"].items())
        print(f"pipeline: {result['frames_per_s']:.1f} frames/s ({st})")
    return 0


def _per_frame(before: float | None, after: float | None, frames: int) -> float | None:
    """Ms a frame between two readings of a seconds counter (None when either is missing)."""
    if before is None or after is None:
        return None
    return round(1000.0 * max(0.0, after - before) / max(1, frames), 1)


def resolve_overlap(mode: str, pose: str | None, pose_process: bool) -> bool:
    """Whether the overlapped loop runs: ``on`` / ``off`` as asked; ``auto`` when there is a pose stage in this
    process and the process may use two or more cores (measured faster on the 2-core VM when quiet:
    docs/bench/issues.md, "the lead's quiet-machine figures, session 15")."""
    if mode != "auto":
        return mode == "on"
    return pose is not None and not pose_process and usable_cores() >= 2


def usable_cores() -> int:
    """The cores this process may run on (its CPU affinity where the OS reports it)."""
    try:
        return len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        return os.cpu_count() or 1


def _timed_run(pipe, frames: list, warmup: int) -> tuple[float, dict[str, float], dict[str, float], list[float]]:
    """Seconds the frames after the first ``warmup`` took (the pipeline's timers restarted after them); the CPU
    seconds and the run-queue wait seconds of the calling thread and the overlapped loop's pose thread in that
    time; and the seconds between consecutive outputs of the timed frames."""
    bar = progress(total=len(frames), desc="perception", unit="frame")
    t0 = time.perf_counter()
    cpu0 = cpu1 = _thread_cpu()
    wait0 = wait1 = _thread_wait()
    stamps: list[float] = []
    for k, _out in enumerate(pipe.run(frames)):  # with pose_process the child starts on the first frame
        bar.update(1)
        if k + 1 == warmup:
            pipe.timers = type(pipe.timers)()
            t0 = time.perf_counter()
            cpu0, wait0 = _thread_cpu(), _thread_wait()
        if k + 1 >= warmup:
            stamps.append(time.perf_counter())
        cpu1, wait1 = _thread_cpu(), _thread_wait()  # while the pose thread is alive (it ends with the run)
    bar.close()
    wall = time.perf_counter() - t0
    return (wall, {k: v - cpu0[k] for k, v in cpu1.items() if k in cpu0},
            {k: v - wait0[k] for k, v in wait1.items() if k in wait0}, [b - a for a, b in zip(stamps, stamps[1:], strict=False)])


def _interval_summary(intervals: list[float]) -> dict[str, float]:
    """p50, p90 and max ms of the frame-to-frame intervals (empty: none timed)."""
    if not intervals:
        return {}
    import numpy as np

    ms = 1000 * np.asarray(intervals)
    return {"p50": round(float(np.percentile(ms, 50)), 1), "p90": round(float(np.percentile(ms, 90)), 1),
            "max": round(float(ms.max()), 1)}


def _pose_thread():
    """The overlapped loop's pose thread while it runs, else None."""
    import threading

    for t in threading.enumerate():
        if t.name.startswith("courtside-pose") and t.ident is not None:
            return t
    return None


def _thread_cpu() -> dict[str, float]:
    """CPU seconds so far of this thread and of the overlapped loop's pose thread (when it runs)."""
    out = {"caller": time.thread_time()}
    t = _pose_thread()
    if t is not None:
        out["pose_thread"] = time.clock_gettime(time.pthread_getcpuclockid(t.ident))
    return out


def _thread_wait() -> dict[str, float]:
    """Run-queue wait seconds so far of this thread and of the pose thread (those the OS reports)."""
    import threading

    out = {}
    for name, t in (("caller", threading.current_thread()), ("pose_thread", _pose_thread())):
        s = thread_wait_s(t.native_id) if t is not None and t.native_id is not None else None
        if s is not None:
            out[name] = s
    return out
