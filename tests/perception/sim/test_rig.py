"""Rig presets and rig files."""

from __future__ import annotations

import numpy as np
import pytest

from perception.errors import ConfigError
from perception.geometry.courts import get_court
from perception.sim.rig import (
    CAMERA_FOCAL_PX,
    load_rig,
    preset_for_court,
    preset_rig,
    random_rig,
    unit_rotations,
)


@pytest.mark.parametrize(
    "name,court,nodes",
    [("basketball-4", "basketball", 4), ("soccer-8", "football", 8), ("soccer-16", "football", 16)],
)
def test_presets_are_valid_mounts(name, court, nodes):
    rig = preset_rig(name)
    assert rig.name == name and rig.court == court
    assert len(rig.nodes) == nodes and len(rig.cameras) == nodes
    assert len({n.node_id for n in rig.nodes}) == nodes
    c = get_court(court)
    for node, cam in zip(rig.nodes, rig.cameras, strict=True):
        R = node.rotation
        np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-9)
        assert np.linalg.det(R) > 0
        assert 1.5 <= node.translation[2] <= 12.0  # masts and stand roofs
        assert not c.contains(node.translation[None, :2], margin=1.0)[0]  # beside the playing area
        assert (cam.width, cam.height) == (2048, 1536) and abs(cam.fx - CAMERA_FOCAL_PX) < 1e-9
        assert np.linalg.norm(cam.center - node.translation) < 0.5
        np.testing.assert_allclose(cam.R[2], R[:, 0], atol=1e-9)


@pytest.mark.parametrize("name", ["basketball-4", "soccer-8"])
def test_presets_see_their_court(name):
    """The mounts themselves are checked above; here every node of the two first presets sees the centre."""
    rig = preset_rig(name)
    for node, cam in zip(rig.nodes, rig.cameras, strict=True):
        R = node.rotation
        # the court centre (1 m up) is in the camera image and inside the Mid-100's 98.4 x 38.4 deg field
        uv, z = cam.project(np.array([[0.0, 0.0, 1.0]]), return_depth=True)
        assert cam.in_image(uv, z)[0]
        v = R.T @ (np.array([0.0, 0.0, 1.0]) - node.translation)
        assert (
            abs(np.degrees(np.arctan2(v[1], v[0]))) < 49.2
            and abs(np.degrees(np.arcsin(v[2] / np.linalg.norm(v)))) < 19.2
        )


def test_basketball_nodes_cover_every_court_point_with_two_lidars():
    rig = preset_rig("basketball-4")
    xs, ys = np.meshgrid(np.linspace(-14, 14, 15), np.linspace(-7.5, 7.5, 9))
    pts = np.stack([xs.ravel(), ys.ravel(), np.full(xs.size, 1.0)], axis=1)
    seen = np.zeros(len(pts), int)
    units = unit_rotations(3)
    for node in rig.nodes:
        v = (pts - node.translation) @ node.rotation  # sensor frame
        for U in units:
            w = v @ U  # unit boresight frame
            ang = np.degrees(np.arccos(w[:, 0] / np.linalg.norm(w, axis=1)))
            seen += ang < 19.2
    assert seen.min() >= 2


def test_rig_file_round_trip_and_errors(tmp_path):
    from perception.io.rigfile import write_rig

    rig = preset_rig("basketball-4")
    path = tmp_path / "rig.yaml"
    write_rig(path, rig)
    back = load_rig(str(path))
    assert [n.node_id for n in back.nodes] == [n.node_id for n in rig.nodes]
    for a, b in zip(rig.cameras, back.cameras, strict=True):
        np.testing.assert_allclose(a.K, b.K)
        np.testing.assert_allclose(a.R, b.R)
        np.testing.assert_allclose(a.dist, b.dist)
    with pytest.raises(ConfigError):
        load_rig("hockey-6")
    with pytest.raises(ConfigError):
        load_rig(str(tmp_path / "missing.yaml"))
    assert preset_for_court("football") == "soccer-8"


def _mid40_equivalents(rig, pts: np.ndarray) -> np.ndarray:
    """Per point: the sum over the Mid-40 units whose 38.4 deg cone holds it of (30 m / range)^2, i.e. how many
    units at 30 m would give the same number of returns on a player standing there."""
    cov = np.zeros(len(pts))
    for node in rig.nodes:
        v = (pts - node.translation) @ node.rotation
        rng = np.linalg.norm(v, axis=1)
        for U in unit_rotations(node.units):
            w = v @ U
            inside = np.degrees(np.arccos(np.clip(w[:, 0] / rng, -1, 1))) < 19.2
            cov += np.where(inside, (30.0 / rng) ** 2, 0.0)
    return cov


def test_soccer_16_covers_the_pitch_edges_and_the_run_off():
    rig = preset_rig("soccer-16")
    # the pitch and a 4 m band around it, at chest height
    xs, ys = np.meshgrid(np.linspace(-56.5, 56.5, 114), np.linspace(-38.0, 38.0, 77))
    pts = np.stack([xs.ravel(), ys.ravel(), np.full(xs.size, 1.0)], axis=1)
    cov = _mid40_equivalents(rig, pts)
    assert cov.min() >= 1.5
    # soccer-8 leaves the edges to far, grazing units: its worst edge point gets under a unit at 30 m
    edge = ~((np.abs(pts[:, 0]) <= 50.5) & (np.abs(pts[:, 1]) <= 32.0))
    assert _mid40_equivalents(preset_rig("soccer-8"), pts[edge]).min() < cov[edge].min() / 2


def test_soccer_16_scan_puts_enough_points_on_a_player_at_the_edges():
    from perception.sim.bodies import BodyAnimator, body_capsules, make_profiles
    from perception.sim.lidar import BodyVolumes, MidScanner
    from perception.sim.motion import ACTION_STAND, MotionState, PlayerInfo

    rig = preset_rig("soccer-16")
    scanner = MidScanner(rig.nodes, get_court("football"), seed=3)
    profiles = make_profiles([PlayerInfo(1, 0, 7)], 3, court="football")
    animator = BodyAnimator(profiles, 3)
    # corners, touchlines (half-way, in front of a mast), goal lines, and 1-3.5 m outside them
    spots = [(52.5, 34.0), (-52.0, -33.5), (0.0, 34.5), (-20.0, -33.0), (12.0, 36.0), (53.5, 0.0),
             (-55.0, 20.0), (40.0, -37.5)]
    for k, (x, y) in enumerate(spots):
        state = MotionState(0.0, np.array([1]), np.array([[x, y]]), np.zeros((1, 2)),
                            np.array([np.arctan2(-y, -x)]), np.ones(1, bool), np.array([ACTION_STAND]))
        bodies = BodyVolumes.from_capsules(body_capsules(profiles, animator.step(state, 0.0)))
        _, labels = scanner.scan(k, bodies)
        points = sum(int((lab == 1).sum()) for lab in labels.values())
        assert points >= 20, f"player at ({x}, {y}): {points} points"  # the detector needs 25 in a cluster


# --- random rigs (random:SEED[:N]) -------------------------------------------------------------------------


def _assert_valid_mount(rig, court):
    c = get_court(court)
    for node, cam in zip(rig.nodes, rig.cameras, strict=True):
        R = node.rotation
        np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-9)
        assert np.linalg.det(R) > 0
        assert 1.5 <= node.translation[2] <= 12.0
        assert not c.contains(node.translation[None, :2], margin=1.0)[0]
        assert (cam.width, cam.height) == (2048, 1536) and abs(cam.fx - CAMERA_FOCAL_PX) < 1e-9
        assert np.linalg.norm(cam.center - node.translation) < 0.5
        np.testing.assert_allclose(cam.R[2], R[:, 0], atol=1e-9)


@pytest.mark.parametrize("seed", [0, 1, 7, 301, 305, 12345])
def test_random_rigs_are_valid_mounts_that_cover_the_court(seed):
    from perception.sim.rig import RANDOM_MIN_VIEWS, _court_views

    rig = random_rig(seed)
    assert rig.name == f"random-{seed}" and rig.court == "basketball"
    assert 3 <= len(rig.nodes) <= 6 and len(rig.cameras) == len(rig.nodes)
    assert len({n.node_id for n in rig.nodes}) == len(rig.nodes)
    _assert_valid_mount(rig, "basketball")
    assert _court_views(rig, 14.0, 7.5).min() >= RANDOM_MIN_VIEWS
    # nodes spread around the court: no two within the minimum azimuth separation
    az = np.sort(np.arctan2([n.translation[1] for n in rig.nodes], [n.translation[0] for n in rig.nodes]))
    gaps = np.diff(np.concatenate([az, az[:1] + 2 * np.pi]))
    assert np.degrees(gaps.min()) >= 25.0 - 1e-6


def test_random_rig_is_reproducible_and_seeds_differ():
    a, b = load_rig("random:42"), load_rig("random:42")
    assert a.name == b.name == "random-42"
    for ca, cb in zip(a.cameras, b.cameras, strict=True):
        np.testing.assert_array_equal(ca.R, cb.R)
        np.testing.assert_array_equal(ca.T, cb.T)
    rigs = [random_rig(s) for s in range(20)]
    firsts = {tuple(np.round(r.nodes[0].translation, 6)) for r in rigs}
    assert len(firsts) == 20
    assert len({len(r.nodes) for r in rigs}) >= 3  # the node count varies too


def test_random_rig_with_a_node_count_and_its_spread():
    rig = load_rig("random:9:5")
    assert rig.name == "random-9-5" and len(rig.nodes) == 5
    _assert_valid_mount(rig, "basketball")
    heights = np.concatenate([[n.translation[2] for n in random_rig(s, 4).nodes] for s in range(30)])
    assert heights.min() >= 1.8 and heights.max() <= 8.0 and heights.std() > 1.0  # many heights, not one
    assert all(len(random_rig(s, 2).nodes) == 2 for s in range(3))


@pytest.mark.parametrize(
    "spec,needle",
    [("random", "random:SEED"), ("random:x", "integers"), ("random:1:2:3", "random:SEED"),
     ("random:-1", "non-negative"), ("random:3:1", "2..12"), ("random:3:13", "2..12"), ("random:3:four", "integers")],
)
def test_bad_random_rig_spec_names_the_field(spec, needle):
    with pytest.raises(ConfigError) as exc:
        load_rig(spec)
    assert "rig" in str(exc.value) and needle in str(exc.value)


def test_random_rig_other_court_is_refused():
    with pytest.raises(ConfigError, match="basketball"):
        random_rig(1, court="football")
