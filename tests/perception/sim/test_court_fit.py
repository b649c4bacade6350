"""Recorded football trajectories fitted onto a basketball court (``hawkeye:FILE:fit``)."""

from __future__ import annotations

from pathlib import Path

import kloppy
import numpy as np
import pytest

from perception.errors import ConfigError, DataSourceError
from perception.geometry.courts import get_court
from perception.sim.court_fit import fit_to_court, parse_fit_suffix
from perception.sim.motion import PlayerInfo, load_motion
from perception.sim.sampled import SampledMotion

FILES = Path(kloppy.__file__).parent / "tests" / "files"
HAWKEYE = FILES / "hawkeye_2_46.football.samples.centroids"
needs_files = pytest.mark.skipif(not HAWKEYE.exists(), reason=f"kloppy's test files are not in {FILES}")


def _pitch_motion(gap_m: float = 3.0) -> SampledMotion:
    """Four players per team on a football pitch, two of them (ids 1, 5) ``gap_m`` apart at t = 1 s."""
    times = np.arange(0.0, 4.0, 0.1)
    roster = tuple(PlayerInfo(k + 1, 0 if k < 4 else 1, k + 1) for k in range(8))
    xy = np.zeros((len(times), 8, 2))
    for k in range(8):
        xy[:, k, 0] = -40.0 + 10.0 * k + 5.0 * times  # everybody runs at 5 m/s along x
        xy[:, k, 1] = 20.0 * (k % 2) - 10.0
    xy[:, 4] = xy[:, 0] + np.array([0.0, gap_m])  # player 5 shadows player 1 at gap_m
    return SampledMotion(get_court("football"), roster, times, xy, source="test")


def test_speed_mode_scales_space_and_time_alike_so_speeds_stay():
    src = _pitch_motion()
    fit, how = fit_to_court(src, get_court("basketball"), players=4, seed=3, mode="speed")
    s = 15.0 / 68.0
    assert how.scale == pytest.approx(s) and how.time_scale == pytest.approx(s)
    assert how.speed_factor == pytest.approx(1.0) and how.acceleration_factor == pytest.approx(1 / s)
    assert fit.court.name == "basketball" and len(fit.players) == 4
    assert sorted(p.team for p in fit.players) == [0, 0, 1, 1]
    assert fit.duration_s == pytest.approx(src.duration_s * s)
    st = fit.state(1.0 * s)  # court time of data second 1.0
    ref = src.state(1.0)
    cols = [int(np.flatnonzero(ref.ids == i)[0]) for i in st.ids]
    np.testing.assert_allclose(st.xy, ref.xy[cols] * s, atol=1e-9)
    np.testing.assert_allclose(st.speed, 5.0, rtol=1e-6)  # the data's speed, unchanged


def test_froude_and_clock_modes():
    src = _pitch_motion()
    court = get_court("basketball")
    s = 15.0 / 68.0
    fr, how = fit_to_court(src, court, players=4, mode="froude")
    assert how.acceleration_factor == pytest.approx(1.0)
    np.testing.assert_allclose(fr.state(1.0).speed, 5.0 * np.sqrt(s), rtol=1e-6)
    cl, _ = fit_to_court(src, court, players=4, mode="clock")
    np.testing.assert_allclose(cl.state(1.0).speed, 5.0 * s, rtol=1e-6)
    assert cl.duration_s == pytest.approx(src.duration_s)


def test_players_closer_than_the_separation_on_the_court_are_not_both_picked():
    # 2 m apart on the pitch -> 0.44 m on the court: fine at 0.4 m, not at 0.5 m
    src = _pitch_motion(gap_m=2.0)
    court = get_court("basketball")
    for seed in range(5):
        _, how = fit_to_court(src, court, players=8, seed=seed, min_separation_m=0.4)
        assert set(how.player_ids) == set(range(1, 9)) and how.min_separation_m == pytest.approx(2.0 * 15 / 68)
    for seed in range(5):
        _, how = fit_to_court(src, court, players=6, seed=seed, min_separation_m=0.5)
        assert not {1, 5} <= set(how.player_ids) and how.min_separation_m >= 0.5
    with pytest.raises(DataSourceError, match="no line-up of 8"):
        fit_to_court(src, court, players=8, min_separation_m=0.5)
    with pytest.raises(DataSourceError, match="needs 5 players of team 0"):
        fit_to_court(src, court, players=10)


def test_fit_suffix_parsing():
    assert parse_fit_suffix("/a/b.centroids") == ("/a/b.centroids", None)
    assert parse_fit_suffix("/a/b.centroids:fit") == ("/a/b.centroids", "speed")
    assert parse_fit_suffix("/a/b.centroids:fit=froude") == ("/a/b.centroids", "froude")
    with pytest.raises(DataSourceError, match="unknown fit mode 'slow'"):
        parse_fit_suffix("/a/b.centroids:fit=slow")


@needs_files
def test_hawkeye_fit_drives_the_basketball_rig():
    from perception.sim import SimConfig, Simulator

    spec = f"hawkeye:{HAWKEYE}:fit"
    src = load_motion(spec, court="basketball", players=10, seconds=2.0, seed=41)
    assert src.court.name == "basketball" and len(src.players) == 10
    assert {p.team for p in src.players} == {0, 1}
    xy = src.positions
    assert np.nanmax(np.abs(xy[..., 0])) < 14.0 + 1.5 and np.nanmax(np.abs(xy[..., 1])) < 7.5 + 1.5
    d = np.linalg.norm(xy[:, :, None] - xy[:, None], axis=3) + np.eye(10) * 1e9
    assert np.nanmin(d) >= 0.4
    sp = np.hypot(*np.moveaxis(np.nan_to_num(src._vel), 2, 0))
    assert 4.0 < sp.max() < 12.0  # real football speeds (top speeds of the file ~7 m/s), kept
    sim = Simulator(SimConfig(rig="basketball-4", players=10, seconds=0.2, seed=41, motion=spec,
                              render_images=False, pose2d=False))
    frames = list(sim.frames())
    assert len(frames) == 2 and sim.court.name == "basketball"
    assert len(frames[0][1].player_ids) == 10


def test_a_plain_football_source_is_still_refused_on_a_basketball_rig():
    from perception.sim import SimConfig, Simulator

    if not HAWKEYE.exists():
        pytest.skip(f"no {HAWKEYE}")
    with pytest.raises(ConfigError, match="use --rig auto"):
        Simulator(SimConfig(rig="basketball-4", seconds=0.1, motion=f"hawkeye:{HAWKEYE}", render_images=False,
                            pose2d=False))
