from pathlib import Path

import numpy as np
import pytest

from perception.tools.tracking.peers.ab3dmot import ab3dmot_python, from_kitti, run_ab3dmot, to_kitti
from perception.tools.tracking.simulated_scene import SceneSpec, simulated_scene


def test_kitti_conversion_hand_checked():
    # a player 2 m ahead (court +x) and 1 m to the left (court +y), standing on the floor, facing +x
    k = to_kitti(np.array([[2.0, 1.0, 0.9, 0.6, 0.4, 1.8, 0.0]]))[0]
    h, w, length, x, y, z, ry = k
    assert (h, w, length) == pytest.approx((1.8, 0.4, 0.6))
    assert (x, y, z) == pytest.approx((-1.0, 0.0, 2.0))  # camera: x right, y down (bottom centre at 0), z forward
    assert ry == pytest.approx(-np.pi / 2)
    rng = np.random.default_rng(0)
    b = np.c_[rng.normal(size=(5, 3)), rng.uniform(0.3, 2, (5, 3)), rng.uniform(-np.pi, np.pi, 5)]
    assert np.allclose(from_kitti(to_kitti(b)), b)


@pytest.mark.skipif(not Path(ab3dmot_python()).exists(), reason="no pure-ab-3d-mot virtualenv")
def test_ab3dmot_runs_on_our_detections():
    scene = simulated_scene(SceneSpec(players=3, seconds=2.0, seed=2, false_positives=0.0, miss_rate=0.0,
                                      speed_mps=0.3, exits=0))
    res = run_ab3dmot([d for d, _ in scene])
    assert len(res.outputs) == 20 and len(res.step_ms) == 20
    last = res.outputs[-1]
    assert len(last.ids) == 3  # three confirmed tracks after min_hits
    gt = scene[-1][1].boxes
    d = np.hypot(*(last.boxes[:, None, :2] - gt[None, :, :2]).transpose(2, 0, 1))
    assert np.all(d.min(axis=1) < 0.3)
