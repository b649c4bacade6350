"""Per-frame wall and CPU time of one pipeline run, with what else happened in each frame.

    python scripts/pipeline_frames.py /tmp/pipeline_ab_soccer-16_22_20_11.pkl [--overlap] [--threads 1] --json

Runs this tree's pipeline on ``scripts/pipeline_ab.py``'s pickled frames (threads set by
``perception.device.set_threads``, as the command line does after numpy is loaded) and reports per frame the
wall ms, the process CPU ms and the stage timings, plus the events that may make one frame slow: numba
dispatches compiled or loaded from the cache (over 2 ms), garbage collections (over 1 ms) and calls of the
``--watch`` methods (``module:Class:method``, over 5 ms of the calling thread's CPU), each with its frame.
"""

from __future__ import annotations

import argparse
import gc
import importlib
import json
import pickle
import sys
import time
from pathlib import Path


def _watch(events: list, frame: list, spec: str) -> None:
    """Record calls of ``module:Class:method`` costing over 5 ms of the calling thread's CPU."""
    modname, cls, meth = spec.split(":")
    owner = getattr(importlib.import_module(modname), cls)
    real = getattr(owner, meth)

    def watched(*a, **k):
        w, c = time.perf_counter(), time.thread_time()
        out = real(*a, **k)
        if time.thread_time() - c > 0.005:
            events.append([frame[0], meth, round(1000 * (time.perf_counter() - w), 1),
                           round(1000 * (time.thread_time() - c), 1)])
        return out

    setattr(owner, meth, watched)


def _hooks(events: list, frame: list) -> None:
    """numba compiles / cache loads and garbage collections into ``events`` with the frame they fell in."""
    from numba.core.dispatcher import Dispatcher

    real = Dispatcher.compile

    def compile_logged(self, sig):
        t = time.perf_counter()
        out = real(self, sig)
        if time.perf_counter() - t > 0.002:
            events.append([frame[0], "numba", self.py_func.__qualname__, round(1000 * (time.perf_counter() - t), 1)])
        return out

    Dispatcher.compile = compile_logged
    start = [0.0]

    def collected(phase, info):
        if phase == "start":
            start[0] = time.perf_counter()
        elif time.perf_counter() - start[0] > 0.001:
            events.append([frame[0], f"gc{info['generation']}", info["collected"],
                           round(1000 * (time.perf_counter() - start[0]), 1)])

    gc.callbacks.append(collected)


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("frames", help="scripts/pipeline_ab.py's frames pickle")
    p.add_argument("--overlap", action="store_true", help="pose in a worker thread (PipelineOptions.overlap)")
    p.add_argument("--threads", type=int, default=1)
    p.add_argument("--watch", action="append", default=[], help="module:Class:method to time (repeatable)")
    p.add_argument("--json", action="store_true")
    args = p.parse_args()
    if not Path(args.frames).is_file() or args.threads < 1 or any(s.count(":") != 2 for s in args.watch):
        print("pipeline_frames: FRAMES must be a pickle file, --threads at least 1, --watch module:Class:method",
              file=sys.stderr)
        return 2
    from perception.device import set_threads
    from perception.pipeline import Pipeline, PipelineOptions

    set_threads(args.threads)
    events: list = []
    frame = [-1]
    _hooks(events, frame)
    for spec in args.watch:
        _watch(events, frame, spec)
    data = pickle.loads(Path(args.frames).read_bytes())
    pipe = Pipeline(data["rig"], data["court"], options=PipelineOptions(pose="fast", pose_process=False,
                                                                        overlap=args.overlap))
    rows, frame[0] = [], 0
    w, c = time.perf_counter(), time.process_time()
    for k, out in enumerate(pipe.run(f for f, _g in data["pairs"])):
        w1, c1 = time.perf_counter(), time.process_time()
        rows.append({"frame": k, "wall_ms": round(1000 * (w1 - w), 1), "cpu_ms": round(1000 * (c1 - c), 1),
                     "stages_ms": {s: round(v, 1) for s, v in out.timings_ms.items()}})
        w, c, frame[0] = w1, c1, k + 1
    pipe.close()
    result = {"frames": rows, "events": events}
    print(json.dumps(result) if args.json else "\n".join(
        [f"{r['frame']:3d} {r['wall_ms']:8.1f} ms wall {r['cpu_ms']:8.1f} ms CPU" for r in rows] + [str(e) for e in events]))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
