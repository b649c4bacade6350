"""Compile every numba kernel of the package ahead of a live game (``courtside warmup``).

A fresh install has no numba cache (``perception/jit.py``: ``cache=True``, files in each package's
``__pycache__``): the first run compiles each kernel when it is first called, minutes of CPU on a small
machine. ``warm_up`` calls them all once, the way a game does -- a few frames of the demo's simulated game
(the simulator's kernels) through the perception loop (``Pipeline``'s own warm-ups, then its stages on
those frames), the Livox decoder and the live assembler -- so that later runs load them from the cache
(about a second each process). ``dispatchers`` lists the kernels, ``signatures`` what each has compiled or
loaded so far in this process (a test checks that a game's frames add none after ``Pipeline`` is built).
"""

from __future__ import annotations

import importlib
import time
from dataclasses import dataclass, field
from pathlib import Path

__all__ = ["WarmupReport", "dispatchers", "signatures", "cached", "warm_up", "REFERENCE_ONLY"]

ROOT = Path(__file__).resolve().parents[1]  # the perception package
# kernels no game calls on its own: a reference kept for tests, and a helper inlined into its callers
REFERENCE_ONLY = frozenset({"perception.sim.kernels.body_cast", "perception.sim.kernels.room_hit"})


@dataclass
class WarmupReport:
    """What ``warm_up`` did: the kernels found, how many are ready after it (compiled in this process or held
    by numba's cache on disk), its seconds."""

    kernels: int
    ready: int
    seconds: float
    frames: int
    not_ready: list[str] = field(
        default_factory=list
    )  # kernels neither compiled nor cached (REFERENCE_ONLY aside)


def _kernel_modules() -> list[str]:
    """The modules of ``perception`` that make kernels with ``perception.jit`` (found by their source text)."""
    out = []
    for path in sorted(ROOT.rglob("*.py")):
        if path.name != "jit.py" and "perception.jit import" in path.read_text(encoding="utf-8"):
            parts = path.relative_to(ROOT.parent).with_suffix("").parts
            out.append(".".join(parts[:-1] if parts[-1] == "__init__" else parts))
    return out


def dispatchers(extra_modules: tuple[str, ...] = ()) -> dict[str, object]:
    """Every numba dispatcher defined in the kernel modules (and ``extra_modules``), by qualified name; empty
    without numba."""
    from perception.jit import HAVE_NUMBA

    if not HAVE_NUMBA:
        return {}
    from numba.core.dispatcher import Dispatcher

    out: dict[str, object] = {}
    for name in [*_kernel_modules(), *extra_modules]:
        mod = importlib.import_module(name)
        for attr, obj in vars(mod).items():
            if isinstance(obj, Dispatcher) and obj.py_func.__module__ == name:
                out[f"{name}.{attr}"] = obj
    return out


def signatures(kernels: dict[str, object]) -> dict[str, frozenset[str]]:
    """Each kernel's compiled (or cache-loaded) argument types so far in this process."""
    return {k: frozenset(str(s) for s in d.signatures) for k, d in kernels.items()}


def cached(kernel) -> int:
    """How many compiled variants of ``kernel`` numba's cache holds on disk for its current source (0: its
    next process compiles it; a kernel called only from other kernels has its own entry once compiled)."""
    cache = getattr(kernel, "_cache", None)
    cache_file = getattr(cache, "_cache_file", None)
    if cache_file is None:  # not a caching dispatcher
        return 0
    return len(cache_file._load_index())


def _game_frames(frames: int, rig: str, players: int):
    """The demo's simulated game (images, 2D poses), its first ``frames`` sensor frames, and the simulator."""
    from perception.sim import SimConfig, Simulator

    sim = Simulator(
        SimConfig(
            rig=rig,
            players=players,
            seconds=max(1.0, frames / 5),
            seed=1,
            image_scale=0.25,
            render_images=True,
            pose2d=True,
        )
    )
    out = []
    for frame, _gt in sim.frames():
        out.append(frame)
        if len(out) >= frames:
            break
    return sim, out


def _warm_livox_types() -> None:
    """The decoder's loops of the other point data types (``warm_livox`` does type 0), read-only and writable."""
    import numpy as np

    from perception.io.livox.kernels import CARTESIAN
    from perception.io.livox.packets import decode_packets, encode_packet, packet_records

    for data_type in sorted(set(CARTESIAN) - {0}):
        data = encode_packet(data_type, np.zeros(0, packet_records(data_type)), 0)
        for buffer in (data, np.frombuffer(data, np.uint8).copy()):
            decode_packets(buffer, np.zeros(1, np.int64), np.array([len(data)]))


def warm_up(
    frames: int = 3,
    rig: str = "basketball-4",
    players: int = 10,
    say=None,
    extra_modules: tuple[str, ...] = (),
) -> WarmupReport:
    """Call every kernel once (compiling those the cache lacks); ``say(text)`` gets a line per step;
    ``extra_modules``: more modules whose kernels the caller warmed itself, counted in the report."""
    from perception.io.livox.packets import warm_up as warm_livox
    from perception.live.assembler import FrameAssembler
    from perception.pipeline import Pipeline, PipelineOptions

    say = say or (lambda _text: None)
    t0 = time.perf_counter()
    say(f"simulating {frames} frames of a {rig} game (the simulator's kernels)")
    sim, game = _game_frames(frames, rig, players)
    say("building the perception loop (its stages' kernels and networks)")
    pipe = Pipeline(sim.rig, sim.court, options=PipelineOptions(pose="fast"))
    say(f"running the {len(game)} frames through it")
    for _out in pipe.run(game):
        pass
    say("the Livox decoder and the live frame assembler")
    warm_livox()
    _warm_livox_types()
    FrameAssembler({}, [], [])
    kernels = dispatchers(extra_modules)
    ready = {k for k, d in kernels.items() if d.signatures or cached(d)}
    missing = sorted(set(kernels) - ready - REFERENCE_ONLY)
    return WarmupReport(
        kernels=len(kernels),
        ready=len(ready),
        seconds=round(time.perf_counter() - t0, 3),
        frames=len(game),
        not_ready=missing,
    )
