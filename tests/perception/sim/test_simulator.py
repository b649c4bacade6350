"""The Simulator: determinism, ground truth, configuration."""

from __future__ import annotations

import numpy as np
import pytest

from perception.errors import ConfigError
from perception.geometry.boxes import box_corners
from perception.sim import SimConfig, Simulator
from perception.sim.simulator import T0_US


def _run(**kw):
    sim = Simulator(SimConfig(**{"players": 6, "seconds": 0.3, "image_scale": 0.15, **kw}))
    return sim, list(sim.frames())


def test_same_seed_same_sequence_other_seed_differs():
    _, a = _run(seed=11)
    _, b = _run(seed=11)
    _, c = _run(seed=12)
    assert len(a) == 3
    for (fa, ga), (fb, gb) in zip(a, b, strict=True):
        for k in fa.clouds:
            np.testing.assert_array_equal(fa.clouds[k], fb.clouds[k])
            np.testing.assert_array_equal(ga.point_labels[k], gb.point_labels[k])
        for k in fa.images:
            np.testing.assert_array_equal(fa.images[k], fb.images[k])
            np.testing.assert_array_equal(fa.pose2d[k], fb.pose2d[k])
        np.testing.assert_array_equal(ga.joints, gb.joints)
        np.testing.assert_array_equal(ga.boxes, gb.boxes)
    assert not np.array_equal(a[-1][1].joints, c[-1][1].joints)


def test_ground_truth_is_consistent(short_game):
    sim, frames = short_game
    for i, (frame, gt, _) in enumerate(frames):
        assert frame.frame_id == gt.frame_id == i
        assert frame.t_capture_us == gt.t_capture_us == T0_US + i * 100_000
        P = len(gt.player_ids)
        assert P == 10 and gt.joints.shape == (P, 15, 3) and gt.boxes.shape == (P, 7)
        assert gt.teams is not None and set(gt.teams.tolist()) <= {0, 1, 2}
        np.testing.assert_array_equal(gt.on_court, sim.court.contains(gt.boxes[:, :2]) | gt.on_court)
        for k in range(P):
            box = gt.boxes[k]
            c, s = np.cos(box[6]), np.sin(box[6])
            rel = gt.joints[k, :, :2] - box[:2]
            local = np.stack([rel[:, 0] * c + rel[:, 1] * s, -rel[:, 0] * s + rel[:, 1] * c], axis=1)
            assert np.all(np.abs(local[:, 0]) <= box[3] / 2 + 1e-9)
            assert np.all(np.abs(local[:, 1]) <= box[4] / 2 + 1e-9)
            assert np.all(np.abs(gt.joints[k, :, 2] - box[2]) <= box[5] / 2 + 1e-9)
            assert 1.4 <= box[5] <= 2.6 and box[3] <= 1.6 and box[4] <= 1.6  # a person, not a van
            assert box_corners(box)[:, 2].min() >= -1e-9
        assert set(gt.point_labels) == {n.node_id for n in sim.rig.nodes}
        for cam in sim.rig.cameras:
            assert frame.images[cam.camera_id].shape == (cam.height, cam.width, 3)
            assert gt.visibility[cam.camera_id].shape == (P,)
    # spectators' points are not labelled as players
    labels = np.concatenate(list(frames[0][1].point_labels.values()))
    assert labels.max() <= frames[0][1].player_ids.max()


def test_rig_is_scaled_and_config_errors_name_the_field():
    sim = Simulator(SimConfig(players=2, seconds=0.1, image_scale=0.25, render_images=False, pose2d=False))
    assert sim.rig.cameras[0].width == 512 and sim.rig.cameras[0].height == 384
    assert set(sim.profiles) == {p.player_id for p in sim.source.players}
    frame, gt = next(iter(sim.frames()))
    assert frame.images == {} and frame.pose2d == {} and len(frame.clouds) == 4
    for field, value in (
        ("seconds", 0.0),
        ("image_scale", 5.0),
        ("pose2d_noise", "perfect"),
        ("players", -1),
        ("rate_hz", 0.0),
    ):
        with pytest.raises(ConfigError) as err:
            Simulator(SimConfig(**{field: value}))
        assert err.value.field == field
    with pytest.raises(ConfigError):
        Simulator(SimConfig(rig="hockey-6"))


def test_auto_rig_follows_a_football_source(tmp_path):
    path = tmp_path / "moves.csv"
    rows = ["t,player_id,x,y"] + [
        f"{t / 10:.1f},{p},{-30 + 10 * p + t * 0.3},{5.0 * p - 10}" for t in range(5) for p in range(4)
    ]
    path.write_text("\n".join(rows) + "\n")
    try:
        sim = Simulator(
            SimConfig(rig="soccer-8", motion=f"csv:{path}", seconds=0.2, render_images=False, pose2d=False)
        )
    except ConfigError as exc:  # the csv source takes the rig's court; a football csv on soccer-8
        pytest.fail(str(exc))
    assert sim.court.name == "football" and len(sim.rig.nodes) == 8
    frame, gt = next(iter(sim.frames()))
    assert len(gt.player_ids) == 4
    labels = np.concatenate(list(gt.point_labels.values()))
    assert sum(int((labels == p).sum()) for p in gt.player_ids) > 0


def test_auto_rig_for_the_procedural_basketball_game():
    sim = Simulator(SimConfig(rig="auto", players=4, seconds=0.1, render_images=False, pose2d=False))
    assert sim.rig.name == "basketball-4" and sim.court.name == "basketball"


@pytest.mark.slow
def test_auto_rig_picks_soccer_8_for_hawkeye_and_a_wrong_rig_is_refused():
    import os

    import kloppy

    path = os.path.join(
        os.path.dirname(kloppy.__file__), "tests", "files", "hawkeye_1_1.football.samples.centroids"
    )
    if not os.path.exists(path):
        pytest.skip("kloppy's Hawk-Eye sample is not installed")
    sim = Simulator(
        SimConfig(rig="auto", motion=f"hawkeye:{path}", seconds=0.2, render_images=False, pose2d=False)
    )
    assert sim.rig.name == "soccer-8" and sim.court.name == "football"
    frame, gt = next(iter(sim.frames()))
    assert len(gt.player_ids) >= 22 and len(frame.clouds) == 8
    with pytest.raises(ConfigError) as err:
        Simulator(
            SimConfig(
                rig="basketball-4", motion=f"hawkeye:{path}", seconds=0.2, render_images=False, pose2d=False
            )
        )
    assert err.value.field == "rig"


def test_spectators_stand_outside_the_court(short_game):
    sim, frames = short_game
    xy = sim.spectator_xy
    assert xy.shape == (4, 2)
    assert not sim.court.contains(xy, margin=1.9).any()
    ids = np.concatenate([f.pose2d_ids[c] for f, _, _ in frames for c in f.pose2d_ids])
    assert (ids == -1).any()  # the simulated detector sees them, without a player id


def test_frames_from_a_start_are_those_of_a_run_from_zero():
    cfg = SimConfig(rig="basketball-4", players=4, seconds=1.0, seed=3, image_scale=0.1, pose2d=False)
    full = list(Simulator(cfg).frames())
    late = list(Simulator(cfg).frames(start=6))
    assert [f.frame_id for f, _ in late] == list(range(6, 10))
    (fa, ga), (fb, gb) = full[7], late[1]
    assert np.array_equal(ga.boxes, gb.boxes) and np.array_equal(ga.joints, gb.joints)
    assert all(np.array_equal(fa.images[c], fb.images[c]) for c in fa.images)
    assert all(np.array_equal(fa.clouds[k], fb.clouds[k]) for k in fa.clouds)
