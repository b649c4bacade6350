"""No live game compiles a kernel: the Pipeline's warm-ups cover every kernel its frames call, and ``courtside
warmup`` leaves every kernel compiled or in numba's cache (perception/tools/warmup.py)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from perception.jit import HAVE_NUMBA

REPO = Path(__file__).resolve().parents[2]
pytestmark = pytest.mark.skipif(not HAVE_NUMBA, reason="numba is not in use")

# In a fresh process (a pytest process has compiled variants from other tests): the demo's game, the Pipeline
# built, then its frames; prints the kernels those frames gave a variant they did not have yet.
_FRAMES_SCRIPT = """
import json, sys
from perception.device import set_threads
set_threads(1)
from perception.pipeline import Pipeline, PipelineOptions
from perception.tools.warmup import _game_frames, dispatchers, signatures
sim, frames = _game_frames(4, sys.argv[1], int(sys.argv[2]))
pipe = Pipeline(sim.rig, sim.court, options=PipelineOptions(pose="fast"))
kernels = dispatchers()
before = signatures(kernels)
outs = list(pipe.run(frames))
after = signatures(kernels)
print(json.dumps({"frames": len(outs), "tracks": sum(len(o.tracks.tracks) for o in outs),
                  "new": {k: sorted(after[k] - before[k]) for k in kernels if after[k] - before[k]}}))
"""


def _run(args: list[str], timeout: float = 280) -> subprocess.CompletedProcess:
    env = dict(os.environ, PYTHONPATH=str(REPO), OMP_NUM_THREADS="1", NUMBA_NUM_THREADS="1")
    return subprocess.run(
        [sys.executable, *args], cwd=REPO, env=env, capture_output=True, text=True, timeout=timeout
    )


def test_a_games_frames_compile_no_kernel_after_the_pipeline_is_built():
    proc = _run(["-c", _FRAMES_SCRIPT, "basketball-4", "10"])
    assert proc.returncode == 0, proc.stderr[-2000:]
    out = json.loads(proc.stdout.strip().splitlines()[-1])
    assert out["frames"] == 4 and out["tracks"] > 0  # the stages ran on players
    assert out["new"] == {}, f"kernels compiled inside the game's frames (warm them up too): {out['new']}"


def test_warmup_command_leaves_every_kernel_ready():
    proc = _run(["-m", "perception.cli", "warmup", "--frames", "1", "--json"])
    assert proc.returncode == 0, proc.stderr[-2000:]
    report = json.loads(proc.stdout)
    from perception.tools.warmup import REFERENCE_ONLY, cached, dispatchers

    kernels = dispatchers(("server.sendloop",))
    assert report["kernels"] == len(kernels) and report["frames"] == 1
    assert report["not_ready"] == [] and report["ready"] >= len(kernels) - len(REFERENCE_ONLY)
    assert "courtside warmup: simulating" in proc.stderr  # a line per step
    # numba's cache on disk holds each kernel now: the next process loads it instead of compiling it
    assert all(cached(d) for name, d in kernels.items() if name not in REFERENCE_ONLY)


def test_warmup_rejects_a_bad_frame_count_in_one_line():
    proc = _run(["-m", "perception.cli", "warmup", "--frames", "0"], timeout=60)
    assert proc.returncode == 2
    assert proc.stderr.strip().count("\n") == 0 and "--frames" in proc.stderr
