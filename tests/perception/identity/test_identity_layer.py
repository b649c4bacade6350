import numpy as np
import pytest

from perception.errors import ConfigError
from perception.identity import IdentityConfig, IdentityLayer, Observation


def _ob(tid, x, y, team=-1):
    return Observation(tid, np.array([x, y], float), team)


def test_a_new_track_near_where_an_old_one_ended_keeps_its_identity():
    layer = IdentityLayer()
    assert layer.step(0.0, [_ob(1, 0, 0), _ob(2, 10, 0)]) == {1: 1, 2: 2}
    assert layer.step(0.1, [_ob(2, 10, 0)]) == {2: 2}  # track 1 lost
    out = layer.step(1.0, [_ob(2, 10, 0), _ob(7, 2.0, 1.0)])  # 2.2 m away after 1 s: within reach
    assert out == {2: 2, 7: 1} and layer.count == 2 and layer.tracks_of(1) == [1, 7]


def test_a_track_out_of_every_gate_starts_a_new_identity_below_a_full_roster():
    layer = IdentityLayer(IdentityConfig(roster_size=3))
    layer.step(0.0, [_ob(1, 0, 0), _ob(2, 10, 0)])
    layer.step(0.1, [_ob(2, 10, 0)])
    assert layer.step(0.2, [_ob(2, 10, 0), _ob(3, 30, 5)])[3] == 3  # 30 m in 0.1 s: somebody else


def test_a_full_roster_gives_a_new_track_the_nearest_lost_identity_even_out_of_reach():
    layer = IdentityLayer(IdentityConfig(roster_size=2))
    layer.step(0.0, [_ob(1, 0, 0), _ob(2, 10, 0)])
    layer.step(0.1, [_ob(2, 10, 0)])
    assert layer.step(0.2, [_ob(2, 10, 0), _ob(3, 30, 5)])[3] == 1 and layer.count == 2


def test_teams_gate_the_merge_and_the_assignment_is_joint():
    layer = IdentityLayer()
    layer.step(0.0, [_ob(1, 0, 0, team=0), _ob(2, 1, 0, team=1)])
    layer.step(0.1, [])
    out = layer.step(0.5, [_ob(5, 0.9, 0, team=0), _ob(6, 0.1, 0, team=1)])  # each nearer the other's end
    assert out == {5: 1, 6: 2}


def test_an_old_track_reappearing_yields_its_identity_to_the_one_holding_it():
    layer = IdentityLayer(IdentityConfig(roster_size=0))
    layer.step(0.0, [_ob(1, 0, 0)])
    layer.step(0.5, [_ob(4, 0.5, 0)])  # track 4 continues identity 1
    out = layer.step(0.6, [_ob(4, 0.6, 0), _ob(1, 5, 5)])  # the stale track 1 comes back elsewhere
    assert out[4] == 1 and out[1] != 1


def test_a_regain_merge_keeps_the_young_tracks_identity():
    layer = IdentityLayer()
    layer.step(0.0, [_ob(3, 0, 0)])
    out = layer.step(0.1, [_ob(9, 0.1, 0)], merged={3: 9})
    assert out == {9: 1}


def test_bad_gates_are_refused_by_name():
    with pytest.raises(ConfigError) as err:
        IdentityConfig(max_speed_mps=0)
    assert err.value.field == "identity.max_speed_mps"


def test_a_full_roster_never_grows_and_a_team_clash_is_the_last_resort():
    layer = IdentityLayer(IdentityConfig(roster_size=2))
    layer.step(0.0, [_ob(1, 0, 0, team=0), _ob(2, 10, 0, team=1)])
    layer.step(0.1, [_ob(2, 10, 0, team=1)])
    assert layer.step(0.2, [_ob(2, 10, 0, team=1), _ob(3, 30, 5, team=1)])[3] == 1  # only identity 1 is free
    out = layer.step(0.3, [_ob(2, 10, 0, team=1), _ob(3, 30, 5, team=1), _ob(4, 1, 1, team=0)])
    assert 4 not in out and layer.count == 2  # a third person on a roster of two: no identity


def test_the_live_engine_keeps_a_fragmented_players_totals_under_one_identity():
    from perception.analytics import StatsEngine
    from perception.analytics.config import AnalyticsConfig
    from perception.types import Track, Tracks, TrackStatus

    def frame(k, tid, x):
        box = np.array([x, 0.0, 0.9, 0.5, 0.5, 1.8, 0.0])
        return Tracks(k, k * 100_000, [Track(tid, box, np.zeros(3), TrackStatus.CONFIRMED)])

    eng = StatsEngine(AnalyticsConfig(smoothing="none"), identities=IdentityLayer(IdentityConfig(roster_size=1)))
    for k in range(100):  # 3 m/s; the tracker hands out a new id at frame 50 after a 0.3 s miss
        if 50 <= k < 53:
            eng.step(Tracks(k, k * 100_000, []))
            continue
        eng.step(frame(k, 1 if k < 50 else 8, 0.3 * k))
    stats = eng.flush()
    assert list(stats) == [1]
    assert stats[1].distance_m == pytest.approx(0.3 * 99, rel=1e-6)


def test_an_id_swap_between_the_teams_is_undone_once_both_tracks_flip():
    layer = IdentityLayer(IdentityConfig(roster_size=2))
    for k in range(10):
        layer.step(0.1 * k, [_ob(1, 0.1 * k, 0, team=0), _ob(2, 5 - 0.1 * k, 0, team=1)])
    out = layer.step(1.0, [_ob(1, 1.0, 0, team=1), _ob(2, 4.0, 0, team=1)])  # only track 1 flipped so far
    assert out == {1: 1, 2: 2}
    out = layer.step(1.1, [_ob(1, 1.1, 0, team=1), _ob(2, 3.9, 0, team=0)])  # both: the tracker swapped them
    assert out == {1: 2, 2: 1} and layer.holders() == {1: 2, 2: 1}
    assert layer.step(1.2, [_ob(1, 1.2, 0, team=1), _ob(2, 3.8, 0, team=0)]) == {1: 2, 2: 1}


def test_a_track_that_took_over_a_lost_player_of_the_other_team_takes_their_identity():
    layer = IdentityLayer()
    for k in range(5):
        layer.step(0.1 * k, [_ob(1, 0, 0, team=0), _ob(2, 3, 0, team=1)])
    layer.step(0.5, [_ob(1, 0, 0, team=0)])  # track 2 lost at (3, 0)
    out = layer.step(0.6, [_ob(1, 2.8, 0, team=1)])  # track 1 jumped onto that player
    assert out == {1: 2} and 1 not in layer.holders().values()
    layer.set_team(1, 0)
    assert layer.team_of(1) == 0


def test_the_identity_freed_by_a_swap_goes_to_the_lost_players_track_when_it_returns():
    layer = IdentityLayer(IdentityConfig(roster_size=3))
    for k in range(10):
        layer.step(0.1 * k, [_ob(1, 0, 0, team=0), _ob(2, 1, 0, team=1), _ob(3, 0, 0.5, team=1)])
    assert layer.step(1.0, [_ob(1, 1, 0, team=1)]) == {1: 2}  # 2 and 3 missed, track 1 now on 2's player
    out = layer.step(1.1, [_ob(1, 1, 0, team=1), _ob(2, 0, 0, team=1)])  # track 2 back, its kit team lagging
    assert out == {1: 2, 2: 1}  # not identity 3 (team 1, as near)
    assert layer.step(1.2, [_ob(1, 1, 0, team=1), _ob(2, 0, 0, team=1)]) == {1: 2, 2: 1}
