"""The live LiDAR path on simulated time (``perception.tools.live.replay``): faults alone, no CPU starvation."""

from __future__ import annotations

import numpy as np

from perception.tools.live.replay import replay_windows
from perception.types import LidarNode, Rig


def _clouds(n_frames: int, seed: int = 0):
    rng = np.random.default_rng(seed)
    out = []
    for i in range(n_frames):
        out.append({nid: np.c_[rng.uniform(-10, 10, (3000 + 100 * i, 3)), rng.uniform(0, 1, 3000 + 100 * i)]
                    .astype(np.float32) for nid in ("node0", "node1")})
    return out


RIG = Rig("r", "basketball", (LidarNode("node0", np.eye(3), np.zeros(3), units=3),
                              LidarNode("node1", np.eye(3), np.zeros(3), units=1)), ())


def test_clean_replay_gives_back_every_point_in_its_window():
    clouds = _clouds(6)
    windows, counts = replay_windows(RIG, clouds, 6, "clean")
    assert [w.index - windows[0].index for w in windows[:6]] == list(range(6))
    for k, w in enumerate(windows[:6]):
        ref = clouds[k]["node1"]  # one unit: its points in order (mm and 1/255 quantisation)
        np.testing.assert_allclose(w.clouds["node1"][:, :3], ref[:, :3], atol=6e-4)
        np.testing.assert_allclose(w.clouds["node1"][:, 3], ref[:, 3], atol=2.5e-3)
        # three units sending at once: the same points, interleaved unit by unit
        order = np.lexsort(np.round(w.clouds["node0"][:, :3] * 1000).T)
        ref_order = np.lexsort(np.round(clouds[k]["node0"][:, :3] * 1000).T)
        np.testing.assert_allclose(w.clouds["node0"][order, :3], clouds[k]["node0"][ref_order, :3], atol=6e-4)
    assert counts["duplicates_dropped"] == 0 and counts["lost_packets_estimated"] == 0


def test_loss_reorder_duplicates_lose_only_the_lost_packets():
    clouds = _clouds(6)
    windows, counts = replay_windows(RIG, clouds, 6, "net")
    got = sum(len(w.clouds.get(n, ())) for w in windows[:6] for n in ("node0", "node1"))
    ref = sum(len(c) for f in clouds for c in f.values())
    assert 0.9 * ref < got < 0.99 * ref  # 5 % of the packets lost, nothing counted twice
    for k, w in enumerate(windows[:6]):
        for nid, c in clouds[k].items():
            assert len(w.clouds[nid]) <= len(c)  # no point of another window, no duplicate
            ref_set = {tuple(p) for p in np.round(c[:, :3].astype(np.float64) * 1000).astype(np.int64).tolist()}
            live = np.round(w.clouds[nid][:, :3].astype(np.float64) * 1000).astype(np.int64)
            assert all(tuple(p) in ref_set for p in live.tolist())
    assert counts["duplicates_dropped"] > 0 and counts["lost_packets_estimated"] > 0
