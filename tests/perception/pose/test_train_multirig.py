"""Supervised training on sequences of several rig layouts (a preset and a random rig), tiny networks."""

import json

import numpy as np
import pytest

from perception.cli import main
from perception.pose.samples import group_by_rig, load_samples, rig_key
from perception.tools.pose.train import _batch_plan


def _simulate(out, rig: str, seed: int):
    from perception.io.sequence import SequenceWriter
    from perception.sim import SimConfig, Simulator

    sim = Simulator(SimConfig(rig=rig, players=3, seconds=0.4, rate_hz=5, seed=seed, image_scale=0.1,
                              render_images=False))
    with SequenceWriter(out, sim.rig) as w:
        for frame, gt in sim.frames():
            w.write(frame, gt)
    return out


@pytest.fixture(scope="module")
def seqs(tmp_path_factory):
    base = tmp_path_factory.mktemp("multirig")
    return (_simulate(base / "corner", "basketball-4", 3), _simulate(base / "random", "random:4:3", 4),
            _simulate(base / "corner2", "basketball-4", 5))


def test_group_by_rig_keeps_layouts_apart(seqs):
    sets = [load_samples(d, progress=False) for d in seqs]
    assert rig_key(sets[0].rig) == rig_key(sets[2].rig) != rig_key(sets[1].rig)
    groups = group_by_rig(sets)
    assert [len(g.rig.cameras) for g in groups] == [4, 3]
    assert len(groups[0]) == len(sets[0]) + len(sets[2]) and len(groups[1]) == len(sets[1])


def test_batch_plan_draws_each_batch_from_one_group():
    plan = _batch_plan([10, 7], 3, np.random.default_rng(0))
    assert len(plan) == 3 + 2
    for g, idx in plan:
        assert len(idx) == 3 and idx.max() < (10, 7)[g] and len(set(idx.tolist())) == 3
    assert {g for g, _ in plan} == {0, 1}
    # shuffled across groups but reproducible
    again = _batch_plan([10, 7], 3, np.random.default_rng(0))
    assert all(a[0] == b[0] and np.array_equal(a[1], b[1]) for a, b in zip(plan, again, strict=True))


def test_train_on_two_layouts_and_validate_each(seqs, tmp_path, capsys):
    ck = tmp_path / "multi.pt"
    corner, rnd, corner2 = (str(s) for s in seqs)
    args = ["train", "pose", "--data", corner, rnd, corner2, "--val", corner, rnd, "--out", str(ck), "--variant",
            "fast", "--resolution", "8", "--channels", "4", "4", "8", "8", "--epochs", "1", "--batch-size", "2",
            "--view-dropout", "0.5", "--fresh", "--json"]
    assert main(args) == 0
    res = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert res["rig_layouts"] == 2
    assert set(res["val_by_dir"]) == {corner, rnd}
    n = {d: len(load_samples(d, progress=False)) for d in (corner, rnd)}
    weighted = sum(res["val_by_dir"][d] * n[d] for d in n) / sum(n.values())
    assert res["val_mpjpe_mm"] == pytest.approx(weighted, abs=0.01)
    groups = group_by_rig([load_samples(d, progress=False) for d in (corner, rnd, corner2)])
    assert res["steps"] == sum(len(g) // 2 for g in groups)  # one epoch = every layout's full batches
    # unsupervised adaptation refuses mixed layouts
    assert main(["train", "pose", "--mode", "unsup", "--init", str(ck), "--data", corner, rnd,
                 "--out", str(tmp_path / "u.pt"), "--epochs", "1"]) == 1
