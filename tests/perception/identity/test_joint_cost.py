"""The identity layer's joint cost in whole arrays equals the same cost written one pair at a time."""

import numpy as np
import pytest

from perception.identity import IdentityConfig, IdentityLayer, Observation
from perception.identity.layer import _FAR, _NEVER


def _pairwise_cost(layer: IdentityLayer, t_s: float, observed, idents, capped) -> np.ndarray:
    """The joint cost one (track, identity) pair at a time: the specification the array form must meet."""
    cfg = layer.config
    now = {ob.track_id for ob in observed}
    held = {p.track_id: p.identity for p in layer._people.values() if p.track_id in now}
    cost = -cfg.appearance_weight * layer._galleries.similarity([ob.track_id for ob in observed], idents)
    for j, ident in enumerate(idents):
        p = layer._people[ident]
        for i, ob in enumerate(observed):
            if p.track_id == ob.track_id:
                cost[i, j] -= cfg.switch_cost
            elif p.track_id in now and not layer._may_change(t_s, ob.track_id, held, p):
                cost[i, j] += _NEVER
            elif p.track_id not in now:
                gap = max(t_s - p.t_s, 0.0)
                d = float(np.hypot(*(ob.xy - p.xy)))
                if d > cfg.margin_m + cfg.max_speed_mps * gap or (not capped and gap > cfg.max_gap_s):
                    cost[i, j] += _FAR + 1e-3 * d
            if layer._clash(ob.team, ident):
                cost[i, j] += cfg.team_cost
    return cost


@pytest.mark.parametrize("config", [
    IdentityConfig(),
    IdentityConfig(roster_size=12, crossing_m=1.5, found_s=0.5, team_cost=0.2),
    IdentityConfig(roster_size=14, max_gap_s=1.0, crossing_m=3.0),
])
def test_joint_cost_equals_the_pairwise_cost_in_a_game_of_swaps_and_lost_tracks(config):
    layer = IdentityLayer(config)
    calls = []
    array_form = layer._joint_cost

    def both(t_s, observed, idents, capped):
        got = array_form(t_s, observed, idents, capped)
        want = _pairwise_cost(layer, t_s, observed, idents, capped)
        calls.append(bool(np.array_equal(got, want)))
        return got

    layer._joint_cost = both
    rng = np.random.default_rng(5)
    looks = rng.normal(size=(12, 8))
    pos = rng.uniform(0, 20, size=(12, 2))
    track = np.arange(12) + 1
    next_tid = 13
    for k in range(160):
        pos += rng.normal(0, 0.3, size=pos.shape)
        if k % 17 == 5:  # a tracker swap between two players
            a, b = rng.choice(12, 2, replace=False)
            track[[a, b]] = track[[b, a]]
        if k % 13 == 7:  # a lost track re-born under a new id
            track[rng.integers(12)] = next_tid
            next_tid += 1
        seen = rng.random(12) > 0.15
        obs = [Observation(int(track[n]), pos[n].copy(), int(n % 2) if k > 20 else -1,
                           (looks[n] + rng.normal(0, 0.2, 8)).astype(np.float32))
               for n in range(12) if seen[n]]
        layer.step(0.1 * k, obs)
    assert len(calls) > 100 and all(calls)


def test_a_gallerys_isolation_gate_in_one_array_equals_the_pairwise_test():
    from perception.identity.appearance import AppearanceParams, Galleries

    gal = Galleries(AppearanceParams(gallery_isolation_m=1.0))
    rng = np.random.default_rng(3)
    for n in (1, 2, 5, 25):
        for _ in range(40):
            xy = {int(t): rng.uniform(0, 4, 2) for t in rng.choice(100, n, replace=False)}
            for tid, me in xy.items():
                pairwise = all(float(np.hypot(*(me - v))) >= 1.0 for o, v in xy.items() if o != tid)
                assert gal._alone(tid, xy) == pairwise
