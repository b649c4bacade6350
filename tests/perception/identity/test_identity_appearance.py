"""The identity layer with appearance features: joint assignment, swaps undone, re-born tracks re-identified."""

import numpy as np
import pytest

from perception.errors import ConfigError
from perception.identity import IdentityConfig, IdentityLayer, Observation
from perception.identity.appearance import AppearanceParams, Galleries
from perception.identity.crossings import Crossings

_DIM = 8
_SAME = np.ones(_DIM, np.float32) / np.sqrt(_DIM)  # everybody looks alike: position decides


def _look(k: int, rng: np.random.Generator | None = None, noise: float = 0.0) -> np.ndarray:
    """Person k's appearance: a shared part (what every crop shows) plus a part of their own."""
    v = np.full(_DIM, 0.8)
    v[k % _DIM] += 0.6
    if rng is not None:
        v = v + rng.normal(0, noise, _DIM)
    return (v / np.linalg.norm(v)).astype(np.float32)


def _ob(tid, x, y, feature=_SAME, team=-1):
    return Observation(tid, np.array([x, y], float), team, feature)


def test_with_features_alike_a_new_track_near_where_an_old_one_ended_keeps_its_identity():
    layer = IdentityLayer()
    assert layer.step(0.0, [_ob(1, 0, 0), _ob(2, 10, 0)]) == {1: 1, 2: 2}
    layer.step(0.1, [_ob(2, 10, 0)])
    assert layer.step(1.0, [_ob(2, 10, 0), _ob(7, 2.0, 1.0)]) == {2: 2, 7: 1}


def test_with_features_a_track_out_of_every_gate_starts_a_new_identity_below_a_full_roster():
    layer = IdentityLayer(IdentityConfig(roster_size=3))
    layer.step(0.0, [_ob(1, 0, 0), _ob(2, 10, 0)])
    layer.step(0.1, [_ob(2, 10, 0)])
    assert layer.step(0.2, [_ob(2, 10, 0), _ob(3, 30, 5)])[3] == 3


def test_with_features_a_full_roster_gives_a_new_track_a_lost_identity_and_a_spare_track_none():
    layer = IdentityLayer(IdentityConfig(roster_size=2))
    layer.step(0.0, [_ob(1, 0, 0), _ob(2, 10, 0)])
    layer.step(0.1, [_ob(2, 10, 0)])
    assert layer.step(0.2, [_ob(2, 10, 0), _ob(3, 30, 5)])[3] == 1 and layer.count == 2
    out = layer.step(0.3, [_ob(2, 10, 0), _ob(3, 30, 5), _ob(4, 20, 0)])
    assert sorted(out.values()) == [1, 2] and 4 not in out  # the roster is full: no third identity


def test_with_features_a_regain_merge_keeps_the_young_tracks_identity():
    layer = IdentityLayer()
    layer.step(0.0, [_ob(3, 0, 0)])
    assert layer.step(0.1, [_ob(9, 0.1, 0)], merged={3: 9}) == {9: 1}


def _walk(layer, t0, t1, tracks, rng):
    """Step every 0.1 s; ``tracks(t)`` -> [(track id, person, x, y)]; returns the last output."""
    out = {}
    for k in range(int(round(t0 * 10)), int(round(t1 * 10))):
        t = k / 10
        out = layer.step(t, [_ob(tid, x, y, _look(p, rng, 0.05)) for tid, p, x, y in tracks(t)])
    return out


def test_a_tracker_swap_between_team_mates_is_undone_by_appearance():
    rng = np.random.default_rng(0)
    layer = IdentityLayer(IdentityConfig(roster_size=2))
    # persons 0 and 1 walk side by side 3 m apart; their kits are the same (no team information)
    _walk(layer, 0, 20, lambda t: [(1, 0, 0.1 * t, 0.0), (2, 1, 0.1 * t, 3.0)], rng)
    assert layer.holders() == {1: 1, 2: 2}
    # they cross (0.4 m apart) and the tracker swaps them: track 1 now follows person 1, track 2 person 0
    _walk(layer, 20, 20.5, lambda t: [(1, 0, 0.1 * t, 1.3), (2, 1, 0.1 * t, 1.7)], rng)
    out = _walk(layer, 20.5, 23.5, lambda t: [(1, 1, 0.1 * t, 3.0), (2, 0, 0.1 * t, 0.0)], rng)
    assert out == {1: 2, 2: 1}  # each identity back on its person


def test_with_the_crossing_gate_two_tracks_that_never_met_keep_their_identities_whatever_they_look_like():
    rng = np.random.default_rng(0)
    layer = IdentityLayer(IdentityConfig(roster_size=2, crossing_m=2.5))
    _walk(layer, 0, 20, lambda t: [(1, 0, 0.1 * t, 0.0), (2, 1, 0.1 * t, 3.0)], rng)
    # each track now shows the other's player, but they stayed 3 m apart: no tracker swap is possible
    out = _walk(layer, 20, 23, lambda t: [(1, 1, 0.1 * t, 3.0), (2, 0, 0.1 * t, 0.0)], rng)
    assert out == {1: 1, 2: 2}
    ungated = IdentityLayer(IdentityConfig(roster_size=2))  # the default: no gate
    _walk(ungated, 0, 20, lambda t: [(1, 0, 0.1 * t, 0.0), (2, 1, 0.1 * t, 3.0)], rng)
    assert _walk(ungated, 20, 23, lambda t: [(1, 1, 0.1 * t, 3.0), (2, 0, 0.1 * t, 0.0)], rng) == {1: 2, 2: 1}


def test_a_track_found_again_after_missing_frames_may_change_identity_without_a_crossing():
    crossings = Crossings(contact_m=1.5, found_s=0.0)
    crossings.observe(0.0, {1: np.zeros(2), 2: np.array([3.0, 0.0])})
    crossings.observe(0.1, {2: np.array([3.0, 0.0])})  # track 1 missed a frame
    assert not crossings.allowed(0.1, 1, 2, since=0.0)
    crossings.observe(0.2, {1: np.zeros(2), 2: np.array([3.0, 0.0])})  # ... and is found again
    assert crossings.allowed(0.2, 1, 2, since=0.0)
    crossings.observe(0.3, {1: np.zeros(2), 2: np.array([3.0, 0.0])})
    assert not crossings.allowed(0.3, 1, 2, since=0.0)
    crossings.observe(0.4, {1: np.zeros(2), 2: np.array([1.0, 0.0])})  # they meet
    assert crossings.allowed(0.5, 1, 2, since=0.0) and not crossings.allowed(0.5, 1, 2, since=0.45)


def test_no_swap_is_made_on_appearance_noise():
    rng = np.random.default_rng(1)
    layer = IdentityLayer(IdentityConfig(roster_size=2))
    out = _walk(layer, 0, 60, lambda t: [(1, 0, 0.1 * t, 0.0), (2, 1, 0.1 * t, 3.0)], rng)
    assert out == {1: 1, 2: 2} and layer.tracks_of(1) == [1] and layer.tracks_of(2) == [2]


def test_a_re_born_track_takes_the_lost_identity_it_looks_like_not_the_nearest():
    rng = np.random.default_rng(2)
    layer = IdentityLayer(IdentityConfig(roster_size=3))
    _walk(layer, 0, 20, lambda t: [(1, 0, 0.0, 0.0), (2, 1, 4.0, 0.0), (3, 2, 20.0, 0.0)], rng)
    _walk(layer, 20, 21, lambda t: [(3, 2, 20.0, 0.0)], rng)  # tracks 1 and 2 are lost
    # person 0 comes back as track 7 nearer identity 2's last position than identity 1's (both within reach)
    out = _walk(layer, 21, 23, lambda t: [(3, 2, 20.0, 0.0), (7, 0, 3.5, 0.0)], rng)
    assert out[7] == 1


def test_a_warm_gallery_does_not_learn_from_a_track_that_looks_like_another_identity():
    gal = Galleries(AppearanceParams(gallery_warm=5, gallery_hold_s=0.0, gallery_isolation_m=0.0))
    xy = {1: np.zeros(2), 2: np.array([5.0, 0.0])}
    for k in range(10):
        gal.observe(k / 10, {1: _look(0), 2: _look(1)})
        gal.learn(k / 10, {1: 1, 2: 2}, {1: _look(0), 2: _look(1)}, xy, {1: 0.0, 2: 0.0})
    before = gal.similarity([1], [1, 2])[0]
    assert before[0] > before[1] + 0.5
    for k in range(10, 60):  # track 1 now shows person 1 but keeps identity 1 (a swap not undone)
        gal.observe(k / 10, {1: _look(1), 2: _look(1)})
        gal.learn(k / 10, {1: 1}, {1: _look(1)}, xy, {1: 0.0})
    for k in range(3):  # a new track showing person 0
        gal.observe(6.0 + k / 10, {3: _look(0)})
    sims = gal.similarity([3], [1, 2])[0]
    assert sims[0] > sims[1] + 0.5  # identity 1's gallery is still person 0


def test_an_ungated_gallery_would_learn_the_other_player():
    gal = Galleries(AppearanceParams(gallery_warm=10**6, gallery_rate=0.2))
    xy = {1: np.zeros(2), 2: np.array([5.0, 0.0])}
    for k in range(10):
        gal.observe(k / 10, {1: _look(0), 2: _look(1)})
        gal.learn(k / 10, {1: 1, 2: 2}, {1: _look(0), 2: _look(1)}, xy, {1: 0.0, 2: 0.0})
    for k in range(10, 60):
        gal.observe(k / 10, {1: _look(1), 2: _look(1)})
        gal.learn(k / 10, {1: 1}, {1: _look(1)}, xy, {1: 0.0})
    for k in range(3):
        gal.observe(6.0 + k / 10, {3: _look(0)})
    sims = gal.similarity([3], [1, 2])[0]
    assert not sims[0] > sims[1] + 0.5  # the gate is what kept it (the test above can fail)


@pytest.mark.parametrize("field,value", [("switch_cost", -1.0), ("crossing_m", -1.0), ("found_s", -0.1), ("track_rate", 0.0), ("gallery_rate", 1.5),
                                         ("gallery_warm", -1)])
def test_bad_appearance_settings_are_refused_by_name(field, value):
    with pytest.raises(ConfigError) as err:
        IdentityConfig(**{field: value})
    assert err.value.field == f"identity.{field}"
