"""Poses beyond the gait model, sampled within joint limits (simulated): a motion source of short clips.

Nine kinds: ``arms_out`` (T-pose and arms spread, arm span up to the body's), ``crouch``, ``lunge``,
``defense`` (defensive stance: wide, knees bent, arms out low), ``jump_shot``, ``layup``, ``rebound``
(both arms up, airborne), ``fall`` (to the floor and lying), ``sitting`` (on a bench). Each kind is a
range per joint angle; a sample draws every angle uniformly in its range (seeded), and a clip blends from
a neutral stance into the sampled pose, holds it and blends back (smoothstep), with a flight arc for the
airborne kinds. Six more *athletic* training kinds (``ATHLETIC_KINDS``), reached only by name (an explicit
list, or ``athletic`` for all six; ``generate_clips()`` with no list keeps the nine): ``run_swing`` (sprint
stride and arm swing), ``dribble`` (low, one hand at the ball), ``box_out`` (wide, arms out, elbows bent),
``punch`` (one arm thrown forward, the other at the chest), ``scoop`` (a low reach to the floor), ``jump`` (a
two-foot jump, arms swung forward below the head). Joint limits (degrees) hold for every kind: shoulder elevation 0..180 (0 = arm hanging,
90 = horizontal, 180 = overhead), shoulder azimuth -30..100 (0 = out to the side, 90 = forward), elbow
0..150, hip flexion -30..120 (forward), hip abduction 0..45, knee 0..150 (backwards only), trunk lean
-20..90 (forward). The bones come out as unit directions in the body frame (x forward, y left, z up) and
are given each player's own lengths by `perception.sim.body_motion.retarget`.
"""

from __future__ import annotations

import numpy as np

from perception.sim.body_motion import Clip

__all__ = ["POSE_KINDS", "ATHLETIC_KINDS", "ALL_KINDS", "expand_kinds", "LIMITS", "sample_angles", "pose_directions", "generate_clip", "generate_clips"]

# angle ranges per kind: (lo, hi) degrees; arm/leg values are (left, right) when given as pairs of ranges
_A = dict
POSE_KINDS: dict[str, dict] = {
    "arms_out": _A(lean=(-5, 10), elev=((80, 105), (80, 105)), azim=((-15, 15), (-15, 15)), elbow=((0, 15), (0, 15)),
                   hip=((-5, 5), (-5, 5)), abd=((0, 10), (0, 10)), knee=((0, 10), (0, 10)), lift=(0, 0)),
    "crouch": _A(lean=(30, 60), elev=((10, 50), (10, 50)), azim=((40, 90), (40, 90)), elbow=((20, 80), (20, 80)),
                 hip=((60, 100), (60, 100)), abd=((5, 20), (5, 20)), knee=((80, 130), (80, 130)), lift=(0, 0)),
    "lunge": _A(lean=(0, 25), elev=((0, 40), (0, 40)), azim=((0, 80), (0, 80)), elbow=((10, 60), (10, 60)),
                hip=((70, 95), (-25, -5)), abd=((0, 10), (0, 10)), knee=((80, 100), (5, 40)), lift=(0, 0)),
    "defense": _A(lean=(20, 40), elev=((40, 80), (40, 80)), azim=((-10, 30), (-10, 30)), elbow=((10, 50), (10, 50)),
                  hip=((35, 60), (35, 60)), abd=((20, 35), (20, 35)), knee=((50, 80), (50, 80)), lift=(0, 0)),
    "jump_shot": _A(lean=(-10, 5), elev=((150, 175), (140, 170)), azim=((60, 90), (60, 90)),
                    elbow=((30, 90), (20, 70)), hip=((0, 20), (0, 20)), abd=((0, 8), (0, 8)),
                    knee=((5, 40), (5, 40)), lift=(0.25, 0.55)),
    "layup": _A(lean=(0, 15), elev=((150, 180), (10, 60)), azim=((70, 100), (20, 80)), elbow=((0, 30), (20, 70)),
                hip=((70, 100), (-10, 15)), abd=((0, 10), (0, 10)), knee=((70, 110), (0, 30)), lift=(0.3, 0.6)),
    "rebound": _A(lean=(-10, 10), elev=((160, 180), (160, 180)), azim=((30, 90), (30, 90)), elbow=((0, 30), (0, 30)),
                  hip=((0, 30), (0, 30)), abd=((0, 15), (0, 15)), knee=((10, 60), (10, 60)), lift=(0.3, 0.7)),
    "fall": _A(lean=(-10, 30), elev=((60, 150), (60, 150)), azim=((-30, 60), (-30, 60)), elbow=((0, 60), (0, 60)),
               hip=((0, 40), (0, 40)), abd=((0, 30), (0, 30)), knee=((0, 60), (0, 60)), lift=(0, 0), lie=(60, 90)),
    "sitting": _A(lean=(-10, 20), elev=((0, 30), (0, 30)), azim=((30, 90), (30, 90)), elbow=((30, 90), (30, 90)),
                  hip=((80, 95), (80, 95)), abd=((5, 20), (5, 20)), knee=((80, 100), (80, 100)), lift=(0, 0)),
}
# training kinds only (none copies the held-out lay-up, rebound, fall or sitting); reached by name (docstring)
ATHLETIC_KINDS: dict[str, dict] = {
    "run_swing": _A(lean=(5, 20), elev=((30, 60), (15, 45)), azim=((70, 100), (-30, -10)), elbow=((70, 110), (50, 100)),
                    hip=((30, 60), (-25, -5)), abd=((0, 8), (0, 8)), knee=((40, 100), (30, 100)), lift=(0, 0.08)),
    "dribble": _A(lean=(20, 40), elev=((30, 70), (20, 50)), azim=((0, 40), (30, 80)), elbow=((30, 80), (20, 70)),
                  hip=((30, 55), (30, 55)), abd=((10, 25), (10, 25)), knee=((40, 75), (40, 75)), lift=(0, 0)),
    "box_out": _A(lean=(5, 25), elev=((60, 95), (60, 95)), azim=((-20, 20), (-20, 20)), elbow=((60, 110), (60, 110)),
                  hip=((30, 55), (30, 55)), abd=((20, 40), (20, 40)), knee=((40, 75), (40, 75)), lift=(0, 0)),
    "punch": _A(lean=(0, 20), elev=((80, 100), (30, 60)), azim=((80, 100), (60, 100)), elbow=((0, 15), (100, 145)),
                hip=((20, 45), (-15, 5)), abd=((0, 15), (0, 15)), knee=((30, 60), (5, 25)), lift=(0, 0)),
    "scoop": _A(lean=(50, 85), elev=((30, 70), (30, 70)), azim=((70, 100), (70, 100)), elbow=((0, 30), (0, 30)),
                hip=((60, 100), (60, 100)), abd=((5, 20), (5, 20)), knee=((30, 90), (30, 90)), lift=(0, 0)),
    "jump": _A(lean=(-5, 15), elev=((20, 120), (20, 120)), azim=((40, 100), (40, 100)), elbow=((10, 60), (10, 60)),
               hip=((5, 35), (5, 35)), abd=((0, 10), (0, 10)), knee=((10, 60), (10, 60)), lift=(0.15, 0.45)),
}
ALL_KINDS: dict[str, dict] = {**POSE_KINDS, **ATHLETIC_KINDS}
LIMITS = {"lean": (-20, 90), "elev": (0, 180), "azim": (-30, 100), "elbow": (0, 150), "hip": (-30, 120),
          "abd": (0, 45), "knee": (0, 150), "lie": (0, 90)}
_NEUTRAL = dict(lean=0.0, elev=(8.0, 8.0), azim=(0.0, 0.0), elbow=(10.0, 10.0), hip=(0.0, 0.0), abd=(3.0, 3.0),
                knee=(3.0, 3.0), lie=0.0)


def sample_angles(kind: str, rng: np.random.Generator) -> dict:
    """One pose of ``kind``: every angle uniform in its range (degrees), clipped to ``LIMITS``."""
    spec = ALL_KINDS[kind]
    out: dict = {"lift": float(rng.uniform(*spec["lift"])), "lie": 0.0}
    for key, rngs in spec.items():
        if key == "lift":
            continue
        lo, hi = LIMITS[key]
        if isinstance(rngs[0], tuple):
            out[key] = tuple(float(np.clip(rng.uniform(*r), lo, hi)) for r in rngs)
        else:
            out[key] = float(np.clip(rng.uniform(*rngs), lo, hi))
    return out


def _bend(u: np.ndarray, hint: np.ndarray, angle: float) -> np.ndarray:
    """``u`` turned by ``angle`` (rad) towards ``hint`` in the plane they span."""
    w = hint - np.dot(hint, u) * u
    n = np.linalg.norm(w)
    if n < 1e-6:
        return u
    return np.cos(angle) * u + np.sin(angle) * (w / n)


def _rot_y(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def pose_directions(ang: dict) -> np.ndarray:
    """(14, 3) unit bone directions (`perception.skeleton.BONES` order, body frame) of joint angles (deg)."""
    r = np.radians
    fwd, up = np.array([1.0, 0, 0]), np.array([0, 0, 1.0])
    trunk = _rot_y(r(ang["lean"]))  # lean forward: the trunk's up turns towards +x
    spine = trunk @ up
    head = spine + 0.55 * (trunk @ fwd)
    head /= np.linalg.norm(head)
    out = np.zeros((14, 3))
    out[0], out[1] = spine, head
    for side, (sh, ua, fa, hip, th, sn) in ((0, (2, 3, 4, 5, 6, 7)), (1, (8, 9, 10, 11, 12, 13))):
        sign = 1.0 if side == 0 else -1.0  # left is +y
        e, a = r(ang["elev"][side]), r(ang["azim"][side])
        arm = np.array([np.sin(e) * np.sin(a), sign * np.sin(e) * np.cos(a), -np.cos(e)])
        out[sh] = trunk @ np.array([0.0, sign, 0.0])
        out[ua] = trunk @ arm
        hint = trunk @ (fwd if abs(arm[0]) < 0.95 else up)
        out[fa] = _bend(out[ua], hint, r(ang["elbow"][side]))
        h, b = r(ang["hip"][side]), r(ang["abd"][side])
        thigh = np.array([np.sin(h) * np.cos(b), sign * np.sin(b), -np.cos(h) * np.cos(b)])
        out[hip] = np.array([0.0, sign, 0.0])
        out[th] = thigh / np.linalg.norm(thigh)
        out[sn] = _bend(out[th], np.cross(np.array([0.0, 1.0, 0.0]), out[th]), r(ang["knee"][side]))  # backwards
    if ang.get("lie", 0.0):  # a fall: the whole body turned towards the floor
        out = out @ _rot_y(r(ang["lie"])).T
    return out / np.linalg.norm(out, axis=1, keepdims=True)


def _lerp_angles(a: dict, b: dict, w: float) -> dict:
    out = {}
    for k in ("lean", "elev", "azim", "elbow", "hip", "abd", "knee", "lie"):
        va, vb = a.get(k, 0.0), b.get(k, 0.0)
        out[k] = tuple((1 - w) * x + w * y for x, y in zip(va, vb, strict=True)) if isinstance(va, tuple) \
            else (1 - w) * va + w * vb
    return out


def generate_clip(kind: str, rng: np.random.Generator, rate_hz: float = 30.0) -> Clip:
    """A clip of one sampled pose: 0.4 s into it, 0.6-1.6 s held (lying and sitting longer), 0.4 s out."""
    target = sample_angles(kind, rng)
    hold = float(rng.uniform(0.6, 1.6)) * (3.0 if kind in ("fall", "sitting") else 1.0)
    ramp = 0.4
    n = max(2, int(round((2 * ramp + hold) * rate_hz)))
    t = np.arange(n) / rate_hz
    w = np.clip(np.minimum(t / ramp, (t[-1] - t) / ramp), 0.0, 1.0)
    w = w * w * (3 - 2 * w)
    dirs = np.stack([pose_directions(_lerp_angles(_NEUTRAL, target, float(x))) for x in w])
    lift = np.zeros(n)
    if target["lift"] > 0:  # the flight arc over the held part
        air = (t >= ramp) & (t <= t[-1] - ramp)
        s = (t[air] - ramp) / max(hold, 1e-6)
        lift[air] = target["lift"] * 4 * s * (1 - s)
    return Clip(f"pose:{kind}", kind, rate_hz, dirs, lift)


def expand_kinds(names: list[str]) -> list[str]:
    """Kind names with ``athletic`` replaced by the six athletic kinds (order kept)."""
    return [k for n in names for k in (list(ATHLETIC_KINDS) if n == "athletic" else [n])]


def generate_clips(kinds: list[str] | None = None, per_kind: int = 6, seed: int = 0, rate_hz: float = 30.0
                   ) -> list[Clip]:
    """``per_kind`` clips of every kind (default the nine ``POSE_KINDS``; any of ``ALL_KINDS`` by name), seeded."""
    rng = np.random.default_rng([int(seed), 0x9053])
    return [generate_clip(k, rng, rate_hz) for k in (kinds or list(POSE_KINDS)) for _ in range(per_kind)]
