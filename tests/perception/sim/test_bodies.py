"""Simulated bodies: profiles, the gait/action animator and limb capsules."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from perception.sim.bodies import (
    PART_FOOT,
    PART_HEAD,
    SEGMENTS,
    BodyAnimator,
    BodyProfile,
    body_capsules,
    make_profiles,
)
from perception.sim.motion import (
    ACTION_ARMS_UP,
    ACTION_JUMP,
    ACTION_LOCOMOTION,
    ACTION_STAND,
    TEAM_OFFICIAL,
    MotionState,
    PlayerInfo,
    load_motion,
)
from perception.skeleton import BONES, J

ROSTER = [PlayerInfo(i + 1, i % 2, 10 + i) for i in range(10)] + [PlayerInfo(11, TEAM_OFFICIAL, 0)]


def one(speed: float, t: float, action: int = ACTION_LOCOMOTION, heading: float = 0.0, vdir: float = 0.0,
        pid: int = 1) -> MotionState:
    v = speed * np.array([np.cos(vdir), np.sin(vdir)])
    return MotionState(t=t, ids=np.array([pid]), xy=(v * t)[None], velocity=v[None], heading=np.array([heading]),
                       present=np.array([True]), action=np.array([action]))


def profile(height=1.9, build=1.0, pid=1) -> dict[int, BodyProfile]:
    c = (100, 100, 100)
    return {pid: BodyProfile(pid, 0, 5, height, build, c, c, c, c, c)}


def run(anim, states, dt):
    return np.stack([anim.step(s, dt if k else 0.0)[int(s.ids[0])] for k, s in enumerate(states)])


def seg_dist(p, a, b):
    """Distance of points p (N, 3) to segments a-b (K, 3): (N, K)."""
    ab = b - a
    t = np.clip(np.einsum("nkd,kd->nk", p[:, None] - a[None], ab) / np.maximum((ab * ab).sum(1), 1e-12), 0, 1)
    closest = a[None] + t[..., None] * ab[None]
    return np.linalg.norm(p[:, None] - closest, axis=2)


def test_profiles_deterministic_and_team_kits():
    a, b, c = make_profiles(ROSTER, 5), make_profiles(ROSTER, 5), make_profiles(ROSTER, 6)
    assert a == b and a != c
    players = [p for p in a.values() if p.team != TEAM_OFFICIAL]
    assert all(1.75 <= p.height_m <= 2.10 and 0.85 <= p.build <= 1.2 for p in players)
    for team in (0, 1):
        mates = [p for p in players if p.team == team]
        assert len({p.kit_bgr for p in mates}) == 1 and len({p.shorts_bgr for p in mates}) == 1
        assert len({p.number for p in mates}) == len(mates)
        assert len({(p.skin_bgr, p.hair_bgr, p.shoe_bgr, p.height_m) for p in mates}) == len(mates)
    assert a[1].kit_bgr != a[2].kit_bgr
    assert a[11].kit_bgr not in (a[1].kit_bgr, a[2].kit_bgr)
    foot = make_profiles(ROSTER, 5, court="football")
    assert all(1.65 <= p.height_m <= 1.98 for p in foot.values())
    assert np.mean([p.height_m for p in foot.values()]) < np.mean([p.height_m for p in a.values()])


def test_bone_lengths_constant_over_a_game():
    src = load_motion("procedural", court="basketball", players=10, seconds=20, seed=11)
    prof = make_profiles(src.players, 11)
    anim = BodyAnimator(prof, 11)
    frames = []
    acts = []
    for k in range(200):
        st = src.state(k * 0.1)
        js = anim.step(st, 0.1 if k else 0.0)
        frames.append(np.stack([js[int(i)] for i in st.ids]))
        acts.append(st.action)
    arr = np.stack(frames)  # (T, P, 15, 3)
    lengths = np.stack([np.linalg.norm(arr[:, :, a] - arr[:, :, b], axis=-1) for a, b in BONES], axis=-1)
    assert np.all(lengths.max(0) - lengths.min(0) < 0.01)
    # bones scale with the player's height
    h = np.array([prof[int(i)].height_m for i in src.state(0).ids])
    thigh = lengths[0, :, BONES.index((J["l_hip"], J["l_knee"]))]
    np.testing.assert_allclose(thigh, SEGMENTS["thigh"] * h, rtol=1e-6)
    assert set(np.unique(np.concatenate(acts))) >= {0, 1}
    # feet never below the floor
    assert arr[..., [J["l_ankle"], J["r_ankle"]], 2].min() >= SEGMENTS["ankle_h"] * 1.75 - 0.01


def test_feet_planted_during_walking_stance():
    prof = profile(1.9)
    anim = BodyAnimator(prof, 0)
    dt = 0.02
    states = [one(1.5, k * dt) for k in range(200)]
    j = run(anim, states, dt)[50:]  # skip the blend-in from standing
    ankles = j[:, [J["l_ankle"], J["r_ankle"]]]
    floor = SEGMENTS["ankle_h"] * 1.9
    low = ankles[..., 2].min(axis=1)
    assert np.all(np.abs(low - floor) < 0.01), "one foot is always on the floor while walking"
    # a foot on the floor does not slide (< 0.15 m/s while both samples are in stance)
    vel = np.linalg.norm(np.diff(ankles[..., :2], axis=0), axis=2) / dt
    stance = (ankles[1:, :, 2] < floor + 0.003) & (ankles[:-1, :, 2] < floor + 0.003)
    assert stance.sum() > 50
    assert np.median(vel[stance]) < 0.05 and np.percentile(vel[stance], 90) < 0.15
    # the body moves at the walking speed while the planted foot stays
    hip = j[:, J["mid_hip"], 0]
    assert abs((hip[-1] - hip[0]) / (len(hip) - 1) / dt - 1.5) < 1e-6


def test_gait_changes_with_speed():
    speeds = np.array([1.5, 5.0, 8.0])  # walk, run, sprint: three people animated together
    c = (100, 100, 100)
    prof = {k + 1: BodyProfile(k + 1, 0, k, 1.9, 1.0, c, c, c, c, c) for k in range(3)}
    anim = BodyAnimator(prof, 0)
    dt = 0.02
    frames = []
    for k in range(650):
        t = k * dt
        st = MotionState(t=t, ids=np.array([1, 2, 3]), xy=np.stack([speeds * t, np.arange(3.0)], axis=1),
                         velocity=np.stack([speeds, np.zeros(3)], axis=1), heading=np.zeros(3),
                         present=np.ones(3, bool), action=np.zeros(3, np.int64))
        out = anim.step(st, dt if k else 0.0)
        frames.append(np.stack([out[1], out[2], out[3]]))
    arr = np.stack(frames)[60:]  # (T, 3, 15, 3)
    floor = SEGMENTS["ankle_h"] * 1.9

    def metrics(j):
        lift = j[:, [J["l_ankle"], J["r_ankle"]], 2].max() - floor
        wrist_x = j[:, J["l_wrist"], 0] - j[:, J["mid_hip"], 0]
        spine = j[:, J["neck"]] - j[:, J["mid_hip"]]
        lean = np.mean(np.arctan2(spine[:, 0], spine[:, 2]))
        z = j[:, J["l_ankle"], 2]  # cadence: foot-strikes of the left foot per second
        strikes = np.sum((z[1:] < floor + 0.002) & (z[:-1] >= floor + 0.002))
        return lift, np.ptp(wrist_x), lean, strikes / (len(z) * dt)

    walk, run_, sprint = (metrics(arr[:, k]) for k in range(3))
    assert walk[0] < run_[0] < sprint[0]  # knee lift / foot clearance
    assert walk[1] < run_[1]  # arm swing
    assert walk[2] < run_[2] < sprint[2]  # forward lean
    assert walk[3] < run_[3] < sprint[3]  # cadence
    assert 0.8 < walk[3] < 1.3 and 1.4 < sprint[3] < 2.6  # strides per second
    # running and sprinting have a flight phase (both feet off the floor), walking never does
    both_up = (arr[:, :, [J["l_ankle"], J["r_ankle"]], 2] > floor + 0.01).all(axis=2)
    assert not both_up[:, 0].any() and both_up[:, 1].any() and both_up[:, 2].any()


def test_actions_jump_and_arms_up():
    dt = 0.05
    anim = BodyAnimator(profile(1.9), 0)
    j = run(anim, [one(0.0, 0.0, ACTION_STAND)] + [one(0.0, k * dt, ACTION_JUMP) for k in range(1, 20)], dt)
    ank = j[:, [J["l_ankle"], J["r_ankle"]], 2].min(axis=1)
    assert ank.max() > SEGMENTS["ankle_h"] * 1.9 + 0.2  # both feet off the floor
    assert j[:, J["l_wrist"], 2].max() > j[:, J["nose"], 2].max()
    anim = BodyAnimator(profile(1.9), 0)
    j = run(anim, [one(0.0, k * dt, ACTION_ARMS_UP) for k in range(12)], dt)
    assert np.all(j[-1, [J["l_wrist"], J["r_wrist"]], 2] > j[-1, J["nose"], 2] + 0.2)
    anim = BodyAnimator(profile(1.9), 0)
    j = run(anim, [one(0.0, k * dt, ACTION_STAND) for k in range(12)], dt)
    assert np.all(j[-1, [J["l_wrist"], J["r_wrist"]], 2] < j[-1, J["mid_hip"], 2])


def test_backpedal_keeps_knees_forward():
    anim = BodyAnimator(profile(1.9), 0)
    dt = 0.02
    j = run(anim, [one(2.5, k * dt, heading=0.0, vdir=np.pi) for k in range(120)], dt)[40:]
    for side in ("l", "r"):
        hip, knee, ank = j[:, J[side + "_hip"]], j[:, J[side + "_knee"]], j[:, J[side + "_ankle"]]
        mid = 0.5 * (hip + ank)
        assert np.all(knee[:, 0] - mid[:, 0] >= -1e-6)  # facing +x: knees bend to +x


def test_capsules_enclose_joints_and_match_real_extents():
    src = load_motion("procedural", court="basketball", players=10, seconds=10, seed=3)
    prof = make_profiles(src.players, 3)
    anim = BodyAnimator(prof, 3)
    for k in range(60):
        st = src.state(k * 0.1)
        js = anim.step(st, 0.1 if k else 0.0)
        caps = body_capsules(prof, js)
        for pid, joints in js.items():
            m = caps.owner == pid
            d = seg_dist(joints, caps.a[m], caps.b[m]) - caps.radius[m][None]
            assert np.all(d.min(axis=1) <= 0.01), f"player {pid} frame {k}: a joint outside its body"
    assert caps.color_bgr.dtype == np.uint8 and len(caps) == len(caps.owner) == len(caps.part)
    # standing upright: height, and width across as measured on the paper's real players' LiDAR points
    # (1.65-1.80 m tall, 0.44-0.69 m across); a tall heavy basketball player is wider
    cases = [(h, b, s, (0.44, 0.69)) for h in (1.65, 1.8) for b in (0.85, 1.2) for s in range(4)]
    for height, build, seed, (lo, hi) in cases + [(2.1, 1.2, 0, (0.6, 0.8))]:
        prof = profile(height, build)
        js = BodyAnimator(prof, seed).step(one(0.0, 0.0, ACTION_STAND), 0.0)
        caps = body_capsules(prof, js)
        top = np.max(np.maximum(caps.a[:, 2], caps.b[:, 2]) + caps.radius)
        bottom = np.min(np.minimum(caps.a[:, 2], caps.b[:, 2]) - caps.radius)
        across = np.max(np.maximum(caps.a[:, 1], caps.b[:, 1]) + caps.radius) - np.min(
            np.minimum(caps.a[:, 1], caps.b[:, 1]) - caps.radius)
        assert abs(top - height) < 0.03 and abs(bottom) < 0.005
        assert lo <= across <= hi
        head = caps.part == PART_HEAD
        assert np.all(caps.radius[head] > 0.09) and (caps.part == PART_FOOT).sum() == 2


def test_capsules_empty_and_absent_players():
    prof = profile()
    assert len(body_capsules(prof, {})) == 0
    st = one(1.0, 0.0)
    st.present[:] = False
    assert BodyAnimator(prof, 0).step(st, 0.1) == {}


@pytest.mark.parametrize("seed", [0, 1])
def test_animator_deterministic(seed):
    src = load_motion("procedural", court="basketball", players=4, seconds=3, seed=seed)
    prof = make_profiles(src.players, seed)
    outs = []
    for _ in range(2):
        anim = BodyAnimator(prof, seed)
        outs.append([anim.step(src.state(k * 0.1), 0.1) for k in range(30)])
    for a, b in zip(outs[0], outs[1], strict=True):
        for pid in a:
            np.testing.assert_array_equal(a[pid], b[pid])


def _draw_kits_black_officials(rng):
    """The kit draw with the officials always in black: the draw ``_draw_kits`` must keep."""
    from perception.sim import bodies

    order = rng.permutation(len(bodies._KITS))
    return {0: bodies._KITS[order[0]], 1: bodies._KITS[order[1]], TEAM_OFFICIAL: bodies._OFFICIAL_KIT}


def test_officials_dressed_apart_from_both_teams_and_the_draw_kept(monkeypatch):
    from perception.sim import bodies

    new = {seed: make_profiles(ROSTER, seed) for seed in range(60)}
    monkeypatch.setattr(bodies, "_draw_kits", _draw_kits_black_officials)
    old = {seed: make_profiles(ROSTER, seed) for seed in range(60)}
    clashes = 0
    for seed, profiles in new.items():
        team_shirts = {p.kit_bgr for p in profiles.values() if p.team != TEAM_OFFICIAL}
        officials = [p for p in profiles.values() if p.team == TEAM_OFFICIAL]
        assert all(bodies.kit_delta_e(o.kit_bgr, s) >= bodies.KIT_CLASH_DELTA_E for o in officials for s in team_shirts)
        clash = any(bodies.kit_delta_e(bodies._OFFICIAL_KIT[0], s) < bodies.KIT_CLASH_DELTA_E for s in team_shirts)
        clashes += clash
        for pid, p in profiles.items():  # the same random stream: only a clashing game's officials' kit differs
            if clash and p.team == TEAM_OFFICIAL:
                assert p.kit_bgr == bodies._OFFICIAL_KITS[1][0] and p != old[seed][pid]
                assert p == replace(old[seed][pid], kit_bgr=p.kit_bgr, shorts_bgr=p.shorts_bgr)
            else:
                assert p == old[seed][pid]
    assert 0 < clashes < 30  # the black team kit is drawn in about a quarter of the games


def test_team_kits_follow_the_officials_palette():
    from perception.sim.bodies import _OFFICIAL_KIT, team_kits

    assert team_kits(9)[1] == (30, 30, 30) and team_kits(9)[TEAM_OFFICIAL] == (0, 255, 210)  # black team: yellow
    assert team_kits(11)[TEAM_OFFICIAL] == _OFFICIAL_KIT[0]  # no clash: black as ever
    profiles = make_profiles(ROSTER, 9)
    assert {p.kit_bgr for p in profiles.values() if p.team == TEAM_OFFICIAL} == {team_kits(9)[TEAM_OFFICIAL]}
