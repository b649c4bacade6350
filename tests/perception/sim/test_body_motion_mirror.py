"""Mirrored clips (``mirror`` / ``mirror:only`` in ``--body-motion``) and the athletic pose kinds."""

from __future__ import annotations

import numpy as np
import pytest

from perception.errors import ConfigError
from perception.sim.body_motion import bone_lengths, mirror_clip, parse_body_motion, retarget
from perception.sim.pose_generator import (
    ATHLETIC_KINDS,
    LIMITS,
    POSE_KINDS,
    generate_clip,
    generate_clips,
)
from perception.skeleton import FLIP_PAIRS, J


def _flip_joints(x: np.ndarray) -> np.ndarray:
    out = x.copy()
    for left, right in FLIP_PAIRS:
        out[..., [left, right], :] = x[..., [right, left], :]
    return out


def test_a_mirrored_clip_is_the_reflected_body_with_left_and_right_swapped():
    c = generate_clip("lunge", np.random.default_rng(2))  # left hip forward, right back
    m = mirror_clip(c)
    L = bone_lengths(1.8)
    f = len(c.dirs) // 2
    a = retarget(c.dirs[f], float(c.lift[f]), L, np.zeros(2), 0.0)
    b = retarget(m.dirs[f], float(m.lift[f]), L, np.zeros(2), 0.0)
    want = _flip_joints(a * np.array([1.0, -1.0, 1.0]))
    np.testing.assert_allclose(b, want, atol=1e-12)
    assert b[J["r_knee"], 0] > b[J["l_knee"], 0] + 0.1  # now the right leg leads
    assert m.subject == c.subject and m.name == "mirror:pose:lunge" and m.rate_hz == c.rate_hz
    np.testing.assert_allclose(mirror_clip(m).dirs, c.dirs, atol=1e-15)  # twice: the clip again


def test_mirror_specs_add_or_replace_the_clips_before_them():
    base, _ = parse_body_motion("cmu:train")
    both, share = parse_body_motion("cmu:train+mirror@0.7")
    only, _ = parse_body_motion("cmu:train+mirror:only")
    n = len(base.clips)
    assert share == 0.7 and len(both.clips) == 2 * n and len(only.clips) == n
    assert [c.name for c in both.clips[:n]] == [c.name for c in base.clips]
    assert all(c.name.startswith("mirror:") for c in both.clips[n:] + only.clips)
    assert {c.subject for c in only.clips} == {c.subject for c in base.clips}  # training subjects only
    np.testing.assert_allclose(only.clips[0].dirs[:, 0, 1], -base.clips[0].dirs[:, 0, 1])
    for bad in ("mirror", "mirror:only@0.5", "gait+mirror", "cmu:train+mirror:both"):
        with pytest.raises(ConfigError, match="body_motion"):
            parse_body_motion(bad)


def test_the_default_pose_kinds_are_unchanged():
    # the nine kinds and the very numbers the generator gave before the athletic kinds (commit ab9ad83)
    clips = generate_clips(seed=5)
    assert len(clips) == 54 and [c.subject for c in clips][::6] == list(POSE_KINDS)
    assert round(float(sum(np.abs(c.dirs).sum() + c.lift.sum() for c in clips)), 6) == 67001.629883
    bank, _ = parse_body_motion("poses@0.7", seed=3)
    assert {c.subject for c in bank.clips} == set(POSE_KINDS)
    assert not set(ATHLETIC_KINDS) & set(POSE_KINDS)


def test_athletic_kinds_by_name_and_within_joint_limits():
    bank, _ = parse_body_motion("poses:athletic+mirror")
    assert {c.subject for c in bank.clips} == set(ATHLETIC_KINDS) and len(bank.clips) == 2 * 6 * len(
        ATHLETIC_KINDS
    )
    bank, _ = parse_body_motion("poses:crouch,jump")
    assert {c.subject for c in bank.clips} == {"crouch", "jump"}
    for kind, spec in ATHLETIC_KINDS.items():  # every range inside the limits: nothing relies on clipping
        for key, rngs in spec.items():
            if key == "lift":
                continue
            lo, hi = LIMITS[key]
            for a, b in rngs if isinstance(rngs[0], tuple) else (rngs,):
                assert lo <= a <= b <= hi, (kind, key)


def test_athletic_kinds_look_like_their_names(mid_pose):
    mid = mid_pose
    s = mid("scoop")
    assert min(s[J["l_wrist"], 2], s[J["r_wrist"], 2]) < 0.5  # a hand near the floor
    p = mid("punch")
    assert p[J["l_wrist"], 0] - p[J["neck"], 0] > 0.45 and p[J["r_wrist"], 0] - p[J["neck"], 0] < 0.4
    r = mid("run_swing")
    assert r[J["l_wrist"], 0] > r[J["r_wrist"], 0] + 0.2 and r[J["l_knee"], 0] > r[J["r_knee"], 0] + 0.2
    j = mid("jump")
    assert (
        min(j[J["l_ankle"], 2], j[J["r_ankle"], 2]) > 0.15
        and max(j[J["l_wrist"], 2], j[J["r_wrist"], 2]) < j[J["nose"], 2] + 0.3
    )
    b = mid("box_out")
    assert np.linalg.norm(b[J["l_elbow"]] - b[J["r_elbow"]]) > 0.8
    d = mid("dribble")
    assert d[J["mid_hip"], 2] < 0.95 and d[J["r_wrist"], 2] < d[J["mid_hip"], 2] + 0.2
