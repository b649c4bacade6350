"""Motion sources: procedural game, kloppy (Hawk-Eye, SkillCorner), CSV."""

from __future__ import annotations

import json
from pathlib import Path

import kloppy
import numpy as np
import pytest
from scipy import ndimage

from perception.errors import DataSourceError
from perception.sim.bench_motion import game_statistics
from perception.sim.motion import TEAM_OFFICIAL, MotionState, load_motion

FILES = Path(kloppy.__file__).parent / "tests" / "files"
HAWKEYE = FILES / "hawkeye_1_1.football.samples.centroids"
SKILLCORNER = FILES / "skillcorner_structured_data.json"
RATE = 10.0
needs_files = pytest.mark.skipif(not HAWKEYE.exists() or not SKILLCORNER.exists(),
                                 reason=f"kloppy's test files are not in {FILES}")


def load_json(path: Path):
    try:
        import orjson
    except ImportError:
        return json.loads(path.read_text())
    return orjson.loads(path.read_bytes())


def sample(src, seconds: float, rate: float = RATE) -> tuple[np.ndarray, list[MotionState]]:
    ts = np.arange(0.0, seconds, 1.0 / rate)
    return ts, [src.state(t) for t in ts]


@pytest.fixture(scope="module")
def game():
    src = load_motion("procedural", court="basketball", players=10, seconds=60.0, seed=7)
    ts, states = sample(src, 60.0)
    return src, ts, states


@pytest.fixture(scope="module")
def hawkeye():
    if not HAWKEYE.exists():
        pytest.skip(f"no {HAWKEYE}")
    return load_motion(f"hawkeye:{HAWKEYE}", court=None, players=0, seconds=0, seed=0)


@pytest.fixture(scope="module")
def skillcorner():
    if not SKILLCORNER.exists():
        pytest.skip(f"no {SKILLCORNER}")
    return load_motion(f"skillcorner:{SKILLCORNER}", court=None, players=0, seconds=30, seed=0)


# ------------------------------------------------------------------ procedural


def test_procedural_deterministic_for_a_seed_and_query_order():
    a = load_motion("procedural", court="basketball", players=10, seconds=20, seed=3)
    b = load_motion("procedural", court="basketball", players=10, seconds=20, seed=3)
    c = load_motion("procedural", court="basketball", players=10, seconds=20, seed=4)
    late = b.state(37.3)  # beyond the nominal duration, asked first
    for t in (0.0, 1.234, 9.9, 19.95):
        sa, sb = a.state(t), b.state(t)
        np.testing.assert_array_equal(sa.xy, sb.xy)
        np.testing.assert_array_equal(sa.heading, sb.heading)
        np.testing.assert_array_equal(sa.action, sb.action)
    np.testing.assert_array_equal(a.state(37.3).xy, late.xy)
    assert not np.allclose(a.state(10.0).xy, c.state(10.0).xy)
    assert [p.player_id for p in a.players] == list(range(1, 11))
    assert sorted(p.team for p in a.players) == [0] * 5 + [1] * 5


def test_procedural_speeds_and_accelerations_in_range(game):
    src, ts, states = game
    xy = np.stack([s.xy for s in states])
    speed = np.linalg.norm(np.diff(xy, axis=0), axis=2) * RATE
    acc = np.linalg.norm(np.diff(xy, 2, axis=0), axis=2) * RATE**2
    assert speed.max() <= 8.6
    assert acc.max() <= 4.05
    assert (speed > 6.0).any(), "nobody ever sprints"
    assert 1.0 < speed.mean() < 3.5
    # the reported velocity is the derivative of the positions
    v = np.stack([s.velocity for s in states])
    fd = (xy[2:] - xy[:-2]) * RATE / 2
    assert np.median(np.abs(v[1:-1] - fd)) < 0.05
    # heading is a facing direction: not always along the velocity (defenders shuffle, players turn)
    h = np.stack([s.heading for s in states])
    fast = np.linalg.norm(v, axis=2) > 1.0
    off = np.abs((np.arctan2(v[..., 1], v[..., 0]) - h + np.pi) % (2 * np.pi) - np.pi)
    assert (off[fast] > 1.0).mean() > 0.02
    acts = np.concatenate([s.action for s in states])
    assert set(np.unique(acts)) >= {0, 1, 2, 3}


def _excursions(court, ts, xy):
    """Per off-court excursion: (player, t_out, edge_out, t_in, edge_in, max distance beyond the edge).

    Found independently of ``bench_motion.game_statistics``: each labelled run of off-court samples
    (``scipy.ndimage.label``) with on-court samples on both sides; beyond = -min of the edge distances.
    """
    off = ~np.stack([court.contains(x) for x in xy])
    out = []
    for p in range(xy.shape[1]):
        labels, _ = ndimage.label(off[:, p])
        for (run,) in ndimage.find_objects(labels):
            a, b = run.start, run.stop
            if a == 0 or b == len(ts):
                continue  # off court at the start or the end: not an exit and a re-entry
            beyond = float(-court.edge_distances(xy[a:b, p]).min(axis=1).min())
            out.append((p, ts[a], int(court.nearest_edge(xy[a, p])[0]), ts[b],
                        int(court.nearest_edge(xy[b - 1, p])[0]), beyond))
    return out


def test_game_statistics_count_the_exits_the_oracle_finds(game):
    src, ts, states = game
    real = [e for e in _excursions(src.court, ts, np.stack([s.xy for s in states])) if e[5] >= 1.0]
    stats = game_statistics(src, 60.0, rate=RATE)  # the fixture's game
    assert stats["frames"] == len(ts)
    assert stats["exits_same_edge"] == sum(e[2] == e[4] for e in real)
    assert stats["exits_other_edge"] == sum(e[2] != e[4] for e in real)
    assert stats["exit_beyond_max_m"] == pytest.approx(max(e[5] for e in real), abs=0.006)


def test_procedural_exits_reentries_and_close_encounters(game):
    src, ts, states = game
    xy = np.stack([s.xy for s in states])
    assert np.all(np.stack([s.present for s in states]))
    ex = _excursions(src.court, ts, xy)
    real = [e for e in ex if e[5] >= 1.0]  # proper exits, not a foot over the line
    assert any(e[2] == e[4] for e in real), "no exit and re-entry across the same edge"
    assert any(e[2] != e[4] for e in real), "no exit and re-entry across another edge"
    assert all(e[5] <= 4.6 for e in ex)  # 1-4 m beyond the line (+ overshoot)
    assert all(e[3] - e[1] <= 15.0 for e in real)
    d = np.linalg.norm(xy[:, :, None] - xy[:, None], axis=3)
    d[:, np.arange(10), np.arange(10)] = np.inf
    assert (d.min(axis=(1, 2)) < 0.8).sum() >= 10, "too few close encounters (< 0.8 m)"
    assert d.min() > 0.3, "two players inside each other"
    # team blocks move up and down the court with possession
    team = np.array([p.team for p in src.players])
    cx = xy[:, team == 0, 0].mean(axis=1)
    assert cx.max() - cx.min() > 10.0


def test_procedural_football_has_officials_and_stays_near_the_pitch():
    src = load_motion("procedural", court="football", players=22, seconds=30, seed=2)
    assert src.court.name == "football"
    teams = [p.team for p in src.players]
    assert teams.count(0) == 11 and teams.count(1) == 11 and teams.count(TEAM_OFFICIAL) == 3
    _, states = sample(src, 30.0, rate=5.0)
    xy = np.stack([s.xy for s in states])
    assert np.all(np.abs(xy[..., 0]) <= 52.5 + 5) and np.all(np.abs(xy[..., 1]) <= 34 + 5)
    speed = np.linalg.norm(np.diff(xy, axis=0), axis=2) * 5.0
    assert speed.max() <= 8.6


def test_procedural_bad_arguments():
    with pytest.raises(DataSourceError, match="players"):
        load_motion("procedural", court="basketball", players=0, seconds=1, seed=0)
    with pytest.raises(DataSourceError, match="unknown court"):
        load_motion("procedural", court="tennis", players=2, seconds=1, seed=0)
    with pytest.raises(DataSourceError, match="unknown motion source"):
        load_motion("nonsense:x", court=None, players=2, seconds=1, seed=0)
    with pytest.raises(DataSourceError, match="not found"):
        load_motion("hawkeye:/no/such.football.samples.centroids", court=None, players=0, seconds=1, seed=0)


# ------------------------------------------------------------------ kloppy


def _check_pitch_and_velocity(src, seconds):
    ts, states = sample(src, seconds)
    hl, hw = src.court.half_length, src.court.half_width
    for s in states:
        p = s.xy[s.present]
        assert np.all(np.abs(p[:, 0]) <= hl + 3.0) and np.all(np.abs(p[:, 1]) <= hw + 3.0)
    # velocity agrees with the positions (central difference over 0.2 s where present throughout)
    xy = np.stack([s.xy for s in states])
    pres = np.stack([s.present for s in states])
    v = np.stack([s.velocity for s in states])
    ok = pres[2:] & pres[:-2] & pres[1:-1]
    fd = (xy[2:] - xy[:-2]) * RATE / 2
    err = np.linalg.norm(v[1:-1] - fd, axis=2)[ok]
    assert ok.sum() > 100
    assert np.median(err) < 0.15 and np.percentile(err, 90) < 0.6
    return states


def test_hawkeye_players_officials_coordinates(hawkeye):
    src = hawkeye
    assert src.court.name == "football"
    teams = [p.team for p in src.players]
    assert teams.count(0) == 11 and teams.count(1) == 11 and teams.count(TEAM_OFFICIAL) == 3
    assert len({p.player_id for p in src.players}) == 25
    assert 59.0 < src.duration_s <= 60.0
    states = _check_pitch_and_velocity(src, 59.0)
    assert all(s.present.sum() == 25 for s in states)
    # slow players face the ball (Hawk-Eye has a ball feed)
    assert src.focus is not None
    off = []
    for s in states[::5]:
        b = src.focus[np.argmin(np.abs(src.times - s.t))]
        slow = s.speed < 0.5
        if np.all(np.isfinite(b)) and slow.any():
            to = b - s.xy[slow]
            off.append(np.abs((np.arctan2(to[:, 1], to[:, 0]) - s.heading[slow] + np.pi) % (2 * np.pi) - np.pi))
    assert np.median(np.concatenate(off)) < 0.3
    # simulated actions on the real trajectories, so the bodies' poses vary
    acts = np.concatenate([s.action for s in states])
    assert set(np.unique(acts)) == {0, 1, 2, 3, 4}
    # coordinates: Hawk-Eye's own centroid positions at the first sample, unchanged (no flip, no scale)
    raw = load_json(HAWKEYE)["samples"]["people"]
    first = np.array([c["pos"][:2] for p in raw for c in p["centroid"] if abs(c["time"] - 8e-05) < 1e-6])
    s0 = src.state(0.0)
    d = np.linalg.norm(s0.xy[:, None] - first[None], axis=2).min(axis=1)
    assert len(first) == 25 and np.all(d < 1e-3)


def test_skillcorner_players_gaps_coordinates(skillcorner):
    src = skillcorner
    assert src.court.name == "football"
    teams = [p.team for p in src.players]
    assert teams.count(0) == 11 and teams.count(1) == 11 and teams.count(TEAM_OFFICIAL) == 1  # the referee
    assert src.duration_s >= 30.0
    states = _check_pitch_and_velocity(src, 30.0)
    counts = np.array([s.present.sum() for s in states])
    assert counts.max() <= 23 and counts.min() < counts.max()  # players out of the broadcast view are absent
    ref = np.array([s.present[-1] for s in states])
    assert 0.2 < ref.mean() < 1.0
    # coordinates: the raw SkillCorner frame at 0:11.20 (the first of period 1) is state(0)
    raw = load_json(SKILLCORNER)
    fr = next(f for f in raw if f.get("time") == "0:11.20")
    s0 = src.state(0.0)
    pts = np.array([(o["x"], o["y"]) for o in fr["data"]])
    d = np.linalg.norm(s0.xy[s0.present][:, None] - pts[None], axis=2).min(axis=1)
    assert s0.present.sum() >= 3 and np.all(d < 1e-3)
    # a player missing in the data is not present
    assert not src.state(src.duration_s + 1.0).present.any()


# ------------------------------------------------------------------ csv


def test_csv_source_interpolates_and_reports_absence(tmp_path):
    f = tmp_path / "m.csv"
    rows = ["t,player_id,x,y,team"]
    for k in range(11):
        t = k * 0.1
        rows.append(f"{t:.1f},7,{2.0 * t:.3f},1.0,1")  # 2 m/s along x
        if k <= 4:
            rows.append(f"{t:.1f},9,-3.0,{-1.5 * t:.3f},0")  # leaves the data after 0.4 s
    f.write_text("\n".join(rows) + "\n")
    src = load_motion(f"csv:{f}", court="basketball", players=0, seconds=0, seed=0)
    assert [(p.player_id, p.team) for p in src.players] == [(7, 1), (9, 0)]
    s = src.state(0.25)
    np.testing.assert_allclose(s.xy[0], [0.5, 1.0], atol=1e-9)
    np.testing.assert_allclose(s.velocity[0], [2.0, 0.0], atol=1e-9)
    np.testing.assert_allclose(s.velocity[1], [0.0, -1.5], atol=1e-9)
    assert s.present.tolist() == [True, True]
    late = src.state(0.75)
    assert late.present.tolist() == [True, False]
    assert abs(late.heading[0]) < 1e-9


@pytest.mark.parametrize("text, match", [
    ("t,player_id,x\n0,1,2\n", "missing column 'y'"),
    ("t,player_id,x,y\n0,1,2,abc\n", "non-numeric"),
    ("t,player_id,x,y\n0,1,2,3\n0,1,2,4\n", "twice"),
])
def test_csv_bad_files_raise_typed_errors(tmp_path, text, match):
    f = tmp_path / "bad.csv"
    f.write_text(text)
    with pytest.raises(DataSourceError, match=match) as info:
        load_motion(f"csv:{f}", court=None, players=0, seconds=0, seed=0)
    assert str(f) in str(info.value)


@needs_files
@pytest.mark.parametrize("spec, teams", [
    ("tracab:tracab_raw.dat", (11, 11)),
    ("tracab:tracab_raw.json", (11, 11)),
    ("metrica:epts_metrica_tracking.txt", None),
])
def test_other_kloppy_providers_load_on_the_pitch(spec, teams):
    kind, name = spec.split(":")
    src = load_motion(f"{kind}:{FILES / name}", court=None, players=0, seconds=5, seed=0)
    assert src.court.name == "football" and src.duration_s > 0
    tcount = [p.team for p in src.players]
    if teams:
        assert (tcount.count(0), tcount.count(1)) == teams
    s = src.state(0.0)
    p = s.xy[s.present]
    assert len(p) > 0
    assert np.all(np.abs(p[:, 0]) <= 52.5 + 3) and np.all(np.abs(p[:, 1]) <= 34 + 3)


@needs_files
def test_hawkeye_needs_its_ball_feed(tmp_path):
    f = tmp_path / "x.football.samples.centroids"
    f.write_text("{}")
    with pytest.raises(DataSourceError, match="ball feed"):
        load_motion(f"hawkeye:{f}", court=None, players=0, seconds=0, seed=0)
