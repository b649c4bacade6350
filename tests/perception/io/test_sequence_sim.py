"""Slow: the simulator's real output through the sequence format and the bench command."""

import json

import numpy as np
import pytest

from perception.cli import main
from perception.io.dataset import open_dataset
from perception.io.sequence import SequenceWriter
from perception.sim.simulator import SimConfig, Simulator

pytestmark = pytest.mark.slow


def test_simulated_frames_round_trip(tmp_path):
    sim = Simulator(SimConfig(rig="basketball-4", players=4, seconds=0.3, seed=3, image_scale=0.25))
    data = list(sim.frames())
    out = tmp_path / "sim"
    with SequenceWriter(out, sim.rig, meta={"seed": 3}) as w:
        for frame, gt in data:
            w.write(frame, gt)
    ds = open_dataset(out)
    assert len(ds) == len(data) == 3
    for i, (frame, gt) in enumerate(data):
        got, g = ds.frame(i), ds.ground_truth(i)
        for nid, pts in frame.clouds.items():
            np.testing.assert_array_equal(got.clouds[nid], np.asarray(pts, np.float32)[:, :4])
        np.testing.assert_array_equal(g.player_ids, gt.player_ids)
        np.testing.assert_allclose(g.joints, gt.joints)
        for nid, lab in gt.point_labels.items():
            np.testing.assert_array_equal(g.point_labels[nid], lab)
        assert sorted(got.pose2d) == sorted(frame.pose2d)


def test_bench_io_command(capsys):
    assert main(["bench", "io", "--frames", "2", "--players", "2", "--image-scale", "0.25", "--json"]) == 0
    res = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert res["frames"] == 2 and res["sequence_write_fps"] > 0 and res["read_ms"]["pcd_binary"] > 0
