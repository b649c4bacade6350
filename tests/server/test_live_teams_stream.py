"""The kit-colour teams on a real perception stream: the simulated demo game through detection, tracking and
the live classifier (no pose stage) (slow: ``python -m pytest tests/server/test_live_teams_stream.py -m slow -q``)."""

from __future__ import annotations

import pytest

from server.source import PerceptionSource


@pytest.mark.slow
@pytest.mark.timeout(900)
def test_a_perception_stream_announces_two_teams_and_their_kits():
    from perception.pipeline import PipelineOptions

    source = PerceptionSource(players=10, seconds=20.0, seed=2, rig="basketball-4",
                              pipeline_options=PipelineOptions(pose=None))  # teams need no pose
    first, stats_ids, n = {}, set(), 0
    for st in source.states():
        n += 1
        for p in st.roster or ():
            if p.team in (0, 1, 2):
                first.setdefault(int(p.player_id), (st.t_capture_us / 1e6, int(p.team), int(p.kit_rgb)))
        stats_ids |= set(st.stats or ())
        if n >= 80:
            break
    assert n == 80
    teams = [team for _t, team, _kit in first.values()]
    assert teams.count(0) >= 4 and teams.count(1) >= 4  # five a side (a fragment may add a key)
    assert 2 not in teams  # the simulated basketball game has no officials
    t0 = min(t for t, _team, _kit in first.values())
    assert max(t for t, _team, _kit in first.values()) - t0 <= 4.0  # all announced within 4 s of the first
    kits = {team: kit for _t, team, kit in first.values()}
    assert kits[0] != kits[1] and all(kits.values())
