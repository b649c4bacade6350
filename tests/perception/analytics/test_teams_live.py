"""Live kit-colour teams (perception.analytics.teams_live, teams_stream) on a synthetic camera scene.

The scene: one camera over a green floor, five players in red, five in blue and two officials in yellow,
each drawn in its 2D box (head, shirt, shorts) with pixel noise and a wobble of the box; tracks and detections
as the pipeline gives them. Run through ``with_live_teams`` as a perception source's states are.
"""

from __future__ import annotations

import time
from types import SimpleNamespace

import numpy as np
import pytest

from perception.analytics.teams_live import LiveTeams, with_live_teams
from perception.analytics.teams_live_config import LiveTeamsConfig
from perception.analytics.teamsheet import SheetEntry, TeamSheet
from perception.errors import ConfigError
from perception.types import Detections, PlayerStats, Track, Tracks, TrackStatus

KITS = {0: (40, 40, 200), 1: (200, 60, 30), 2: (30, 230, 240)}  # BGR: red, blue, yellow
PEOPLE = [0] * 5 + [1] * 5 + [2] * 2  # track i + 1 wears KITS[PEOPLE[i]]
RATE_HZ = 10.0


_NOISE = np.random.default_rng(0).integers(-8, 9, (200, 400, 3)).astype(np.int16)


def _scene(k: int, rng: np.random.Generator, people=PEOPLE):
    """Frame ``k``: (frame, tracks, detections) of ``people`` drawn side by side."""
    img = np.full((150, 30 * len(people) + 10, 3), (60, 140, 60), np.int16)
    boxes2d = np.zeros((len(people), 1, 4))
    for i, team in enumerate(people):
        x0, y0 = 10 + 30 * i + int(rng.integers(-2, 3)), 30 + int(rng.integers(-2, 3))
        img[y0 + 2:y0 + 12, x0 + 6:x0 + 14] = (120, 160, 210)  # head
        img[y0 + 12:y0 + 35, x0 + 3:x0 + 17] = KITS[team]  # shirt
        img[y0 + 35:y0 + 60, x0 + 5:x0 + 15] = (20, 20, 20)  # shorts and legs
        boxes2d[i, 0] = (x0, y0, x0 + 20, y0 + 62)
    dy, dx = rng.integers(0, 50), rng.integers(0, 400 - img.shape[1])
    img = np.clip(img + _NOISE[dy:dy + img.shape[0], dx:dx + img.shape[1]], 0, 255).astype(np.uint8)
    t_us = int(k * 1e6 / RATE_HZ)
    boxes = np.array([[float(i), 0.0, 0.9, 0.5, 0.5, 1.8, 0.0] for i in range(len(people))])
    dets = Detections(k, t_us, boxes, np.ones(len(people)), camera_ids=("cam",), boxes2d=boxes2d,
                      valid2d=np.ones((len(people), 1), bool))
    tracks = Tracks(k, t_us, [Track(i + 1, boxes[i], np.zeros(3), TrackStatus.CONFIRMED, detection_index=i,
                                    identity_id=i + 1) for i in range(len(people))])
    return SimpleNamespace(images={"cam": img}), tracks, dets


class _Source:
    """A perception source's shape: ``pipeline`` (config, rig, court, live_teams) and its states."""

    def __init__(self, config: LiveTeamsConfig, sheet=None):
        self.pipeline = SimpleNamespace(config=SimpleNamespace(teams=config), court=None, live_teams=None,
                                        rig=SimpleNamespace(cameras=[SimpleNamespace(camera_id="cam")]))
        if sheet is not None:
            self.team_sheet = sheet

    def states(self, frames: int, seed: int = 3):
        rng = np.random.default_rng(seed)
        for k in range(frames):
            frame, tracks, dets = _scene(k, rng)
            self.pipeline.live_teams.submit(frame, tracks, dets)  # what Pipeline._front does
            stats = {t.identity_id: PlayerStats(t.identity_id) for t in tracks.tracks}
            yield SimpleNamespace(tracks=tracks, stats=stats, roster=None)


def _run(source: _Source, seconds: float):
    """Every state of ``seconds`` of the stream (each after the worker caught up, as a stream lags it):
    (key -> first (seconds, team, kit_rgb) announced, the last state)."""
    first, last = {}, None
    for st in with_live_teams(source, source.states(int(seconds * RATE_HZ))):
        source.live_teams.live.drain()
        for p in st.roster or ():
            first.setdefault(int(p.player_id), (st.tracks.t_capture_us / 1e6, int(p.team), int(p.kit_rgb)))
        last = st
    return first, last


def _rgb(bgr) -> np.ndarray:
    return np.array(bgr[::-1], float)


def _unpack(rgb: int) -> np.ndarray:
    return np.array([(rgb >> 16) & 255, (rgb >> 8) & 255, rgb & 255], float)


def test_teams_officials_and_kits_appear_in_the_stream_within_seconds():
    t0 = time.perf_counter()
    source = _Source(LiveTeamsConfig(sample_every=3))
    first, last = _run(source, 8.0)
    assert time.perf_counter() - t0 < 30.0
    assert sorted(first) == list(range(1, 13))  # every player and official announced
    assert max(t for t, _team, _kit in first.values()) <= 6.0  # all within 6 s of stream time
    teams = {k: team for k, (_t, team, _kit) in first.items()}
    red, blue = {teams[k] for k in range(1, 6)}, {teams[k] for k in range(6, 11)}
    assert len(red) == 1 and len(blue) == 1 and red | blue == {0, 1}
    assert teams[11] == teams[12] == 2  # the officials
    for k, (_t, _team, kit) in first.items():  # the roster's kit colour is the team's measured kit
        drawn = KITS[PEOPLE[k - 1]]
        assert np.abs(_unpack(kit) - _rgb(drawn)).max() <= 40, (k, hex(kit), drawn)
    assert sorted(last.stats) == list(range(1, 11))  # officials in no player or team total
    assert source.pipeline.live_teams is None  # detached when the stream ends
    assert source.live_teams.live.counts["dropped"] == 0


def test_sampling_bounds_the_crops_per_frame():
    live = LiveTeams(LiveTeamsConfig(sample_every=4, views=1), SimpleNamespace(cameras=[]), threaded=False)
    rng = np.random.default_rng(1)
    for k in range(40):
        live.submit(*_scene(k, rng))
    assert live.counts["frames"] == 40
    assert live.counts["crops"] == 40 * len(PEOPLE) // 4  # each track every 4th frame, one view
    assert live.counts["samples"] == live.counts["crops"]


def test_a_slow_classifier_never_blocks_the_frame_thread(monkeypatch):
    live = LiveTeams(LiveTeamsConfig(queue_frames=2), SimpleNamespace(cameras=[]))
    monkeypatch.setattr(live.classifier, "observe", lambda *a, **kw: time.sleep(0.2) or {})
    rng = np.random.default_rng(2)
    scenes = [_scene(k, rng) for k in range(10)]
    t0 = time.perf_counter()
    for scene in scenes:
        live.submit(*scene)
    assert time.perf_counter() - t0 < 0.15  # ten frames queued or dropped, none waited for the classifier
    assert live.counts["dropped"] >= 6
    live.close()


def test_a_frame_it_cannot_sample_is_dropped_not_raised():
    live = LiveTeams(LiveTeamsConfig(sample_every=1), SimpleNamespace(cameras=[]), threaded=False)
    frame, tracks, dets = _scene(0, np.random.default_rng(4))
    dets.boxes2d = dets.boxes2d[:3]  # fewer 2D boxes than detections
    live.submit(frame, tracks, dets)
    assert live.counts["dropped"] == 1 and live.counts["frames"] == 0
    live.submit(*_scene(1, np.random.default_rng(4)))
    assert live.counts["frames"] == 1


def test_a_bound_team_sheet_wins_where_it_binds():
    sheet = TeamSheet([SheetEntry(team=1, number=9, name="Nine", player_id=1),
                       SheetEntry(team=2, name="Ref"), SheetEntry(team=2, name="Assistant")],
                      kits_rgb={t: c[::-1] for t, c in KITS.items()})
    source = _Source(LiveTeamsConfig(), sheet=sheet)
    first, last = _run(source, 7.0)
    assert 1 not in first  # a bound id: the sheet's roster entry stands
    assert 1 in last.stats
    assert {first[k][1] for k in (2, 3, 4, 5)} == {0}  # the sheet's kits name the teams
    assert {first[k][1] for k in range(6, 11)} == {1}
    assert {first[k][1] for k in (11, 12)} == {2}


def test_measured_profiles_keep_their_body_and_get_the_team():
    from perception.analytics.teams_stream import StreamTeams
    from perception.io.wire import pb

    live = SimpleNamespace(teams=lambda: {3: 1}, kits=lambda: {1: (200, 60, 30)})
    stream = StreamTeams(live)
    _frame, tracks, _dets = _scene(0, np.random.default_rng(0), people=[0, 0, 1])
    measured = pb.PlayerProfile(player_id=3, team=3, height_m=1.91, profile_frames=40)
    _stats, roster = stream.apply(tracks, None, [measured])
    assert [(p.player_id, p.team, p.kit_rgb, round(p.height_m, 2)) for p in roster] == [(3, 1, 0x1E3CC8, 1.91)]
    live.kits = lambda: {1: (100, 60, 30)}  # the kit moved: announced again, over the measured body
    _stats, roster = stream.apply(tracks, None, None)
    assert [(p.player_id, p.kit_rgb, round(p.height_m, 2)) for p in roster] == [(3, 0x1E3C64, 1.91)]
    assert stream.apply(tracks, None, None)[1] is None  # nothing changed: nothing sent


@pytest.mark.parametrize("key,value", [("sample_every", 0), ("views", 0), ("queue_frames", 0),
                                       ("officials", "maybe"), ("kit_step", 300), ("refit_step", 0.0)])
def test_bad_config_names_its_key(key, value):
    with pytest.raises(ConfigError, match=f"teams.{key}"):
        LiveTeamsConfig(**{key: value})


def test_config_section_loads(tmp_path):
    from perception.config import load_config

    path = tmp_path / "c.yaml"
    path.write_text("teams:\n  live: false\n  sample_every: 5\n")
    cfg = load_config(str(path))
    assert (cfg.teams.live, cfg.teams.sample_every) == (False, 5)


def test_the_official_doubt_setting_reaches_the_live_classifier():
    for on in (True, False):
        live = LiveTeams(LiveTeamsConfig(official_doubt=on), SimpleNamespace(cameras=[]), threaded=False)
        assert live.classifier.config.official_doubt is on


def test_the_official_doubt_lead_reaches_the_live_classifier_and_is_checked():
    for lead in (0.0, 0.1):
        live = LiveTeams(LiveTeamsConfig(official_doubt_lead=lead), SimpleNamespace(cameras=[]), threaded=False)
        assert live.classifier.config.official_doubt_lead == lead
    with pytest.raises(ConfigError, match="teams.official_doubt_lead"):
        LiveTeamsConfig(official_doubt_lead=-0.1)


def test_the_live_refit_step_is_its_own_setting_and_whole_by_default():
    from perception.analytics.teams import TeamConfig

    assert TeamConfig().refit_step == 0.2  # the recorded teams' centres move a bounded step
    for step in (1.0, 0.2):
        live = LiveTeams(LiveTeamsConfig(refit_step=step), SimpleNamespace(cameras=[]), threaded=False)
        assert live.classifier.config.refit_step == step
    assert LiveTeamsConfig().refit_step == 1.0
