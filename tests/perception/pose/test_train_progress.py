"""Long commands in a log (stderr not a terminal): `train pose` and `train calibration` write plain progress
lines, never a flood, and ``--json`` on stdout stays one valid JSON document."""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[3]


@pytest.fixture(scope="module")
def seq_dir(tmp_path_factory):
    from perception.io.sequence import SequenceWriter
    from perception.sim import SimConfig, Simulator

    out = tmp_path_factory.mktemp("progress_seq") / "seq"
    sim = Simulator(SimConfig(players=3, seconds=0.4, rate_hz=5, seed=5, image_scale=0.1, render_images=False))
    with SequenceWriter(out, sim.rig) as w:
        for frame, gt in sim.frames():
            w.write(frame, gt)
    return out


def _progress_lines(err: str, desc: str) -> list[str]:
    return [ln for ln in err.splitlines() if re.match(rf"{re.escape(desc)}: \d+/\d+ \w+ \(\d+ %\), elapsed ", ln)]


def test_train_pose_and_calibration_write_progress_lines_to_a_log(seq_dir, tmp_path, capsys):
    ck = tmp_path / "tiny.pt"
    env = {k: v for k, v in os.environ.items() if not k.startswith("COURTSIDE_PROGRESS")}
    env["PYTHONPATH"] = str(ROOT) + os.pathsep + env.get("PYTHONPATH", "")
    cmd = [sys.executable, "-m", "perception.cli", "train", "pose", "--data", str(seq_dir), "--val", str(seq_dir),
           "--out", str(ck), "--variant", "fast", "--resolution", "8", "--channels", "4", "4", "8", "8",
           "--epochs", "3", "--batch-size", "2", "--threads", "1", "--json"]
    res = subprocess.run(cmd, cwd=ROOT, env=env, capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stderr[-2000:]
    summary = json.loads(res.stdout)  # stdout is the result only
    lines = _progress_lines(res.stderr, "train pose")
    # a run shorter than the 30 s interval: one line, at the end, with the step count, elapsed time and loss
    assert len(lines) == 1, res.stderr
    n = summary["steps"]
    assert re.fullmatch(rf"train pose: {n}/{n} step \(100 %\), elapsed 00:\d\d, [\d.e+]+ step/s, "
                        r"epoch 3\.00 loss [\d.]+ \(done\)", lines[0]), lines[0]

    from perception.cli import main

    os.environ.pop("COURTSIDE_PROGRESS", None)
    assert main(["train", "calibration", "--model", str(ck), "--data", str(seq_dir), "--json"]) == 0
    out, err = capsys.readouterr()
    res = json.loads(out)
    cal = _progress_lines(err, "train calibration: estimate")
    assert len(cal) == 1 and f"{res['samples']}/{res['samples']} player (100 %)" in cal[0] and "(done)" in cal[0]
    assert json.loads(Path(res["out"]).read_text())["checkpoint"] == "tiny.pt"


def test_calibration_estimates_in_chunks_exactly_as_in_one_call(seq_dir):
    import numpy as np

    from perception.pose.calibration import _estimate
    from perception.pose.config import PoseConfig
    from perception.pose.estimator import PoseEstimator
    from perception.pose.model import WEIGHTS_DIR, PoseModel
    from perception.pose.samples import load_samples

    cfg = PoseConfig()
    cfg.batch_size = 2
    data = load_samples(seq_dir, cfg, progress=False)
    est = PoseEstimator(cfg, data.rig, PoseModel.load(WEIGHTS_DIR / "fast.pt"))
    points = [data.player_points(i) for i in range(len(data))]
    assert len(points) > 2  # several chunks of one batch
    whole = est.estimate(points, data.centres, data.pose2d, data.boxes)
    for a, b in zip(whole, _estimate(est, points, data, batches=1), strict=True):
        np.testing.assert_array_equal(a, b)
