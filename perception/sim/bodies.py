"""Simulated articulated bodies: individual profiles, a gait/action animator and limb capsules.

- ``make_profiles``: per person height, build (girth scale), skin, hair, shoes; kit and shorts are the
  team's colours, so team-mates differ only in number, skin, hair, shoes, height and build. The officials
  wear black unless a team's shirt is within ``KIT_CLASH_DELTA_E`` (CIE76) of it; then the first kit of
  their palette (fluorescent yellow, red, light blue, green) that is that far from both teams' shirts.
- ``BodyAnimator``: positions, velocities, headings and action hints -> 15 joints per person (body-15
  order of ``perception.skeleton``), vectorised over people. Segment lengths are fractions of the
  height (Winter's anthropometric table) and never change; every pose is built by forward kinematics
  (spine, head, arms) and two-link inverse kinematics (legs), so bone lengths are exact.

  Gait: step frequency ``f = (1.6 + 0.35 v) * sqrt(1.8 / H)`` steps/s, duty factor (stance fraction)
  falling from 0.62 at walking speed to 0.22 when sprinting. A stance foot moves backwards relative to
  the hip at the body's speed (``s = v * duty / f`` either side of the hip), so it stays still on the
  floor; a swing foot returns on a cosine with a lift that grows with speed (knee lift). The pelvis
  height lets every stance ankle reach ankle height and rises towards mid-stance (inverted pendulum
  when walking, a stiffer flexed-knee leg when running) and on a low arc in running's flight phase. Arms swing against the legs with an
  amplitude and elbow bend that grow with speed; the trunk leans forward with speed.
  Actions: stand (feet planted, arms hanging), jump (crouch, 0.45 s flight of a ballistic arc, arms
  up), arms up (both arms overhead), turn (stepping on the spot with the shoulders twisted).
- ``body_capsules``: limb volumes for the LiDAR and the camera render: pelvis, spine and chest
  capsules (torso), head sphere with hair, upper arms, forearms (+ hands), thighs, shins, feet.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from perception.sim.gait_pose import foot_targets, pelvis, place_arms, place_legs, trunk
from perception.sim.gait_pose import unit as _unit
from perception.sim.motion import (
    ACTION_ARMS_UP,
    ACTION_STAND,
    ACTION_TURN,
    TEAM_OFFICIAL,
    MotionState,
    PlayerInfo,
)
from perception.skeleton import NUM_JOINTS, J

__all__ = [
    "BodyProfile",
    "HEIGHTS",
    "make_profiles",
    "team_kits",
    "kit_delta_e",
    "KIT_CLASH_DELTA_E",
    "BodyAnimator",
    "Capsules",
    "body_capsules",
    "SEGMENTS",
    "PART_TORSO",
    "PART_HEAD",
    "PART_HAIR",
    "PART_UPPER_ARM",
    "PART_FOREARM",
    "PART_THIGH",
    "PART_SHIN",
    "PART_FOOT",
    "PART_PELVIS",
    "PART_SHOULDERS",
    "PART_NAMES",
]

# Capsules.part values
PART_TORSO = 0
PART_HEAD = 1
PART_UPPER_ARM = 2
PART_FOREARM = 3
PART_THIGH = 4
PART_SHIN = 5
PART_FOOT = 6
PART_HAIR = 7
PART_PELVIS = 8
PART_SHOULDERS = 9  # the chest capsule across the shoulders (kit colour; PART_TORSO is the trunk)
PART_NAMES = ("torso", "head", "upper_arm", "forearm", "thigh", "shin", "foot", "hair", "pelvis", "shoulders")

# Segment lengths and heights as fractions of the body height (after Winter, Biomechanics and Motor
# Control of Human Movement, fig. 4.1).
SEGMENTS = {
    "ankle_h": 0.039,  # ankle joint above the floor
    "thigh": 0.245,  # hip -> knee
    "shin": 0.246,  # knee -> ankle
    "spine": 0.300,  # mid-hip -> neck (base of the neck, between the shoulders)
    "shoulder": 0.112,  # neck -> shoulder joint centre (a little inside the biacromial half-width)
    "hip": 0.055,  # mid-hip -> hip joint
    "upper_arm": 0.186,
    "forearm": 0.146,
    "head_up": 0.085,  # neck -> nose, vertical part
    "head_fwd": 0.055,  # neck -> nose, forward part
    "foot": 0.152,
}

_SKIN = [(180, 205, 240), (150, 180, 225), (120, 160, 205), (90, 130, 185), (60, 95, 150), (45, 70, 115),
         (35, 50, 85)]
_HAIR = [(20, 20, 25), (25, 35, 55), (40, 60, 95), (80, 140, 200), (140, 140, 145), (30, 30, 30), (60, 80, 120)]
_SHOES = [(245, 245, 245), (20, 20, 20), (40, 40, 200), (200, 90, 30), (60, 220, 230), (120, 120, 120),
          (40, 160, 40), (180, 60, 160)]
_KITS = [((235, 235, 235), (225, 225, 225)), ((40, 40, 190), (30, 30, 150)), ((150, 60, 20), (120, 45, 15)),
         ((30, 160, 40), (20, 120, 30)), ((30, 200, 240), (20, 20, 20)), ((110, 30, 120), (90, 25, 100)),
         ((30, 30, 30), (30, 30, 30)), ((0, 120, 240), (230, 230, 230))]
_OFFICIAL_KIT = ((25, 25, 25), (25, 25, 25))
# the officials' palette, in order: black (``_OFFICIAL_KIT``), then fluorescent yellow, red, light blue, green
_OFFICIAL_KITS = [_OFFICIAL_KIT, ((0, 255, 210), (20, 20, 20)), ((40, 40, 230), (20, 20, 20)),
                  ((240, 200, 120), (20, 20, 20)), ((60, 200, 40), (20, 20, 20))]
KIT_CLASH_DELTA_E = 30.0  # CIE76 Delta E (CIE Lab) between two shirts below which they cannot be told apart


@dataclass(frozen=True)
class BodyProfile:
    """How one person looks and is built."""

    player_id: int
    team: int  # 0, 1; 2 = official
    number: int  # jersey number
    height_m: float  # standing height
    build: float  # girth scale, ~0.85 (slim) .. 1.2 (heavy)
    skin_bgr: tuple[int, int, int]
    hair_bgr: tuple[int, int, int]
    shoe_bgr: tuple[int, int, int]
    kit_bgr: tuple[int, int, int]  # the team's shirt colour
    shorts_bgr: tuple[int, int, int]  # the team's shorts colour
    bald: bool = False  # no hair cap (the head is all skin)


# player height distributions per sport: (mean, sd, min, max) in metres
HEIGHTS = {"basketball": (1.92, 0.08, 1.75, 2.10), "football": (1.81, 0.065, 1.65, 1.98)}


_PROFILE_STREAM = 0x0B0D1E5


def kit_delta_e(a: tuple[int, int, int], b: tuple[int, int, int]) -> float:
    """CIE76 colour difference (Euclidean distance in CIE Lab, D65) between two BGR colours."""
    import cv2

    lab = cv2.cvtColor(np.array([[a, b]], np.float32) / 255.0, cv2.COLOR_BGR2LAB)[0]
    return float(np.linalg.norm(lab[0] - lab[1]))


def _officials_kit(shirts: Sequence[tuple[int, int, int]]) -> tuple[tuple[int, int, int], tuple[int, int, int]]:
    """The first kit of the officials' palette whose shirt is at least ``KIT_CLASH_DELTA_E`` from every team
    shirt in ``shirts`` (the Laws: the officials' colours distinguish them from both teams)."""
    for kit in _OFFICIAL_KITS:
        if all(kit_delta_e(kit[0], shirt) >= KIT_CLASH_DELTA_E for shirt in shirts):
            return kit
    raise ValueError(f"no officials' kit is {KIT_CLASH_DELTA_E} Delta E from the team shirts {list(shirts)}")


def _draw_kits(rng: np.random.Generator) -> dict[int, tuple[tuple[int, int, int], tuple[int, int, int]]]:
    kit_order = rng.permutation(len(_KITS))
    home, away = _KITS[kit_order[0]], _KITS[kit_order[1]]
    return {0: home, 1: away, TEAM_OFFICIAL: _officials_kit((home[0], away[0]))}


def team_kits(seed: int) -> dict[int, tuple[int, int, int]]:
    """team (0, 1; 2 = officials) -> the shirt colour (B, G, R) that ``make_profiles`` gives it for ``seed``:
    what a simulated game's team sheet says about the kits."""
    return {team: shirt for team, (shirt, _shorts) in _draw_kits(np.random.default_rng([int(seed), _PROFILE_STREAM])).items()}


def make_profiles(players: Sequence[PlayerInfo], seed: int, court: str | None = None) -> dict[int, BodyProfile]:
    """Individual bodies for a roster.

    Args:
        players: the motion source's roster.
        seed: random seed (same seed and roster -> same profiles).
        court: "football" draws football players' heights; anything else (default) basketball ones.

    Returns:
        player id -> ``BodyProfile``. Basketball players: height ~N(1.92, 0.08) clipped to 1.75-2.10 m
        (football: N(1.81, 0.065) in 1.65-1.98 m); officials 1.70-1.90 m; build ~N(1, 0.08) in 0.85-1.2.
        Kit and shorts colours are those of the team; the two teams' kits differ, and the officials' shirt is
        at least ``KIT_CLASH_DELTA_E`` from both (``team_kits``).
    """
    mean_h, sd_h, min_h, max_h = HEIGHTS.get(court or "basketball", HEIGHTS["basketball"])
    rng = np.random.default_rng([int(seed), _PROFILE_STREAM])
    kits = _draw_kits(rng)
    out: dict[int, BodyProfile] = {}
    for info in players:
        official = info.team == TEAM_OFFICIAL
        height = float(rng.uniform(1.70, 1.90)) if official else float(np.clip(rng.normal(mean_h, sd_h), min_h, max_h))
        kit, shorts = kits.get(info.team, kits[TEAM_OFFICIAL])
        out[info.player_id] = BodyProfile(
            player_id=info.player_id, team=info.team, number=info.number, height_m=height,
            build=float(np.clip(rng.normal(1.0, 0.08), 0.85, 1.2)),
            skin_bgr=_SKIN[int(rng.integers(0, len(_SKIN)))],
            hair_bgr=_HAIR[int(rng.integers(0, len(_HAIR)))],
            shoe_bgr=_SHOES[int(rng.integers(0, len(_SHOES)))],
            kit_bgr=kit, shorts_bgr=shorts, bald=bool(rng.random() < 0.12),
        )
    return out


def _smooth(x: np.ndarray, lo: float, hi: float) -> np.ndarray:
    u = np.clip((x - lo) / (hi - lo), 0.0, 1.0)
    return u * u * (3 - 2 * u)


class BodyAnimator:
    """Turns motion states into 15-joint skeletons (stateful: gait phase and action timing).

    Args:
        profiles: player id -> ``BodyProfile`` (ids not in it get a 1.85 m default body).
        seed: random seed for the per-person gait phase and style.
    """

    def __init__(self, profiles: dict[int, BodyProfile], seed: int):
        self.profiles = profiles
        self._rng = np.random.default_rng([int(seed), 0xA11A])
        self._phase: dict[int, float] = {}
        self._style: dict[int, np.ndarray] = {}
        self._action: dict[int, int] = {}
        self._action_t: dict[int, float] = {}  # seconds since the current action started
        self._blend: dict[int, float] = {}  # 0 standing .. 1 full gait

    def _ensure(self, pid: int) -> None:
        if pid not in self._phase:
            self._phase[pid] = float(self._rng.uniform(0, 1))
            # arm swing scale, stance width (m), stand stagger (m), arm hang abduction (rad)
            self._style[pid] = np.array([self._rng.uniform(0.8, 1.2), self._rng.uniform(0.0, 0.04),
                                         self._rng.uniform(-0.12, 0.12), self._rng.uniform(0.03, 0.12)])
            self._action[pid] = -1
            self._action_t[pid] = 0.0
            self._blend[pid] = 0.0

    def step(self, state: MotionState, dt: float) -> dict[int, np.ndarray]:
        """Advance by ``dt`` seconds and pose everybody present.

        Args:
            state: the motion state of this frame.
            dt: time since the previous call (s); the first call may pass 0.

        Returns:
            player id -> (15, 3) float64 joints in the court frame, body-15 order, for every present id.
        """
        keep = np.flatnonzero(np.asarray(state.present, bool))
        if keep.size == 0:
            return {}
        ids = [int(i) for i in np.asarray(state.ids)[keep]]
        for pid in ids:
            self._ensure(pid)
        n = len(ids)
        xy = np.asarray(state.xy, np.float64)[keep]
        vel = np.asarray(state.velocity, np.float64)[keep]
        heading = np.asarray(state.heading, np.float64)[keep]
        act = np.asarray(state.action, np.int64)[keep]
        height = np.array([self.profiles[p].height_m if p in self.profiles else 1.85 for p in ids])
        style = np.array([self._style[p] for p in ids])
        speed = np.hypot(vel[:, 0], vel[:, 1])
        # action timing
        t_act = np.zeros(n)
        for k, pid in enumerate(ids):
            if self._action[pid] != act[k]:
                self._action[pid], self._action_t[pid] = int(act[k]), 0.0
            else:
                self._action_t[pid] += dt
            t_act[k] = self._action_t[pid]
        # gait phase and the stand <-> gait blend
        f_step = (1.6 + 0.35 * speed) * np.sqrt(1.8 / height)
        turning = act == ACTION_TURN
        f_step = np.where(turning, 2.0, f_step)
        moving = (speed > 0.25) | turning
        blend = np.zeros(n)
        for k, pid in enumerate(ids):
            goal = 1.0 if moving[k] and act[k] != ACTION_STAND else 0.0
            b = self._blend[pid]
            b = min(goal, b + 4.0 * dt) if goal > b else max(goal, b - 4.0 * dt)
            if dt <= 0:
                b = goal
            self._blend[pid] = b
            blend[k] = b
            self._phase[pid] = (self._phase[pid] + 0.5 * f_step[k] * dt * (b > 0)) % 1.0
        phase = np.array([self._phase[p] for p in ids])
        return dict(zip(ids, self._pose(xy, vel, heading, act, t_act, height, style, speed, f_step, blend,
                                        phase, turning), strict=True))

    def _pose(self, xy, vel, heading, act, t_act, height, style, speed, f_step, blend, phase, turning):
        n = len(xy)
        H = height
        s = {k: v * H for k, v in SEGMENTS.items()}
        up = np.tile([0.0, 0.0, 1.0], (n, 1))
        fwd = np.stack([np.cos(heading), np.sin(heading), np.zeros(n)], axis=1)
        left = np.stack([-np.sin(heading), np.cos(heading), np.zeros(n)], axis=1)
        v3 = np.concatenate([vel, np.zeros((n, 1))], axis=1)
        move_dir = np.where((speed > 0.05)[:, None], v3 / np.maximum(speed, 1e-9)[:, None], fwd)
        v_gait = np.where(turning, 0.25, speed)
        feet, half, ext, leg = foot_targets(s, H, style, blend, phase, v_gait, f_step, turning)
        mid_hip, floor, jumping = pelvis(s, H, xy, feet, half, ext, leg, v_gait, blend, act, t_act)
        joints = np.zeros((n, NUM_JOINTS, 3))
        pelvis_twist = 0.15 * blend * np.sin(2 * np.pi * phase) * np.clip(v_gait / 3.0, 0, 1)
        place_legs(joints, s, style, feet, mid_hip, floor, pelvis_twist, left, fwd, move_dir)
        joints[:, J["mid_hip"]] = mid_hip
        neck, spine_dir, chest_fwd, sh_dir = trunk(joints, s, mid_hip, blend, speed, jumping, turning,
                                                    pelvis_twist, up, fwd, left)
        overhead = np.where(jumping, np.clip(np.sin(np.pi * np.clip(t_act / 0.8, 0, 1)) * 1.4, 0, 1), 0.0)
        overhead = np.where(act == ACTION_ARMS_UP, np.clip(t_act / 0.3, 0, 1), overhead)
        place_arms(joints, s, style, blend, v_gait, overhead, phase, neck, spine_dir, chest_fwd, sh_dir, left, up)
        return list(joints)


@dataclass
class Capsules:
    """The body volumes of every person in a frame (a sphere is a capsule with a == b)."""

    a: np.ndarray  # (K, 3) float64 segment start, court frame
    b: np.ndarray  # (K, 3) float64 segment end
    radius: np.ndarray  # (K,) float64 metres
    owner: np.ndarray  # (K,) int64 player id
    part: np.ndarray  # (K,) int64 PART_* constant
    color_bgr: np.ndarray  # (K, 3) uint8

    def __len__(self) -> int:
        return int(self.radius.shape[0])


# (part, joint a, joint b, radius as a fraction of the height (x build), colour key)
_LIMBS = (
    (PART_UPPER_ARM, "l_shoulder", "l_elbow", 0.026, "skin"),
    (PART_UPPER_ARM, "r_shoulder", "r_elbow", 0.026, "skin"),
    (PART_FOREARM, "l_elbow", "l_wrist", 0.021, "skin"),
    (PART_FOREARM, "r_elbow", "r_wrist", 0.021, "skin"),
    (PART_THIGH, "l_hip", "l_knee", 0.039, "shorts"),
    (PART_THIGH, "r_hip", "r_knee", 0.039, "shorts"),
    (PART_SHIN, "l_knee", "l_ankle", 0.029, "skin"),
    (PART_SHIN, "r_knee", "r_ankle", 0.029, "skin"),
)


def body_capsules(profiles: dict[int, BodyProfile], joints: dict[int, np.ndarray]) -> Capsules:
    """Limb volumes of everybody posed in ``joints`` (vectorised over people).

    Per person 16 capsules: pelvis, trunk (``PART_TORSO``) and shoulders (torso), head sphere and hair cap, two upper arms,
    two forearms (reaching past the wrist for the hand), two thighs, two shins and two feet. Radii scale
    with height and build; a 1.75 m player of build 1 is about 0.5-0.55 m across the shoulders and hanging arms
    and his head top is at his height.

    Args:
        profiles: player id -> ``BodyProfile`` (missing ids: 1.85 m, build 1, grey).
        joints: player id -> (15, 3) joints from ``BodyAnimator.step``.

    Returns:
        ``Capsules`` with rows grouped by person in the order of ``joints``.
    """
    ids = list(joints)
    if not ids:
        z3 = np.zeros((0, 3))
        return Capsules(z3, z3.copy(), np.zeros(0), np.zeros(0, np.int64), np.zeros(0, np.int64),
                        np.zeros((0, 3), np.uint8))
    jt = np.stack([np.asarray(joints[p], np.float64) for p in ids])  # (P, 15, 3)
    H = np.array([profiles[p].height_m if p in profiles else 1.85 for p in ids])
    B = np.array([profiles[p].build if p in profiles else 1.0 for p in ids])
    colors = {}
    for key in ("skin", "kit", "shorts", "shoe", "hair"):
        colors[key] = np.array([getattr(profiles[p], key + "_bgr") if p in profiles else (128, 128, 128)
                                for p in ids], np.uint8)
    bald = np.array([profiles[p].bald if p in profiles else False for p in ids])
    items = _trunk_capsules(jt, H, B, colors, bald) + _limb_capsules(jt, H, B, colors)
    return _stack_capsules(items, ids, bald)


def _frame(jt: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(P, 3) spine (up), across (right shoulder -> left) and face (forward) directions."""
    spine = _unit(jt[:, J["neck"]] - jt[:, J["mid_hip"]])
    across = _unit(jt[:, J["l_shoulder"]] - jt[:, J["r_shoulder"]])
    return spine, across, _unit(np.cross(across, spine))


def _trunk_capsules(jt, H, B, colors, bald) -> list[tuple]:
    """(part, a, b, radius, colour) of the pelvis, trunk, shoulders, head and hair of every person."""
    neck, mid = jt[:, J["neck"]], jt[:, J["mid_hip"]]
    lsh, rsh = jt[:, J["l_shoulder"]], jt[:, J["r_shoulder"]]
    spine, across, face = _frame(jt)
    hb = H * B
    out = []
    # torso: pelvis across the hips, spine mid-hip -> chest, chest across the shoulders
    out.append((PART_PELVIS, jt[:, J["l_hip"]], jt[:, J["r_hip"]], 0.062 * hb, colors["shorts"]))
    out.append((PART_TORSO, mid + 0.05 * H[:, None] * spine, neck - 0.055 * H[:, None] * spine, 0.072 * hb,
                colors["kit"]))
    chest_l = lsh - 0.055 * H[:, None] * spine - 0.02 * H[:, None] * across
    chest_r = rsh - 0.055 * H[:, None] * spine + 0.02 * H[:, None] * across
    out.append((PART_SHOULDERS, chest_l, chest_r, 0.058 * hb, colors["kit"]))
    # head: a sphere whose top is at the body's height when standing upright
    head_c = neck + 0.108 * H[:, None] * spine + 0.012 * H[:, None] * face
    out.append((PART_HEAD, head_c, head_c, 0.058 * H, colors["skin"]))
    hair_c = head_c + 0.012 * H[:, None] * spine - 0.012 * H[:, None] * face
    out.append((PART_HAIR, hair_c, hair_c, np.where(bald, 0.0, 0.052 * H), colors["hair"]))
    return out


def _limb_capsules(jt, H, B, colors) -> list[tuple]:
    """(part, a, b, radius, colour) of the arms, legs and feet of every person."""
    out = []
    hb = H * B
    face = _frame(jt)[2]
    for part, ja, jb, rf, ck in _LIMBS:
        a, b = jt[:, J[ja]], jt[:, J[jb]]
        if part == PART_FOREARM:  # reach on past the wrist for the hand
            b = b + 0.055 * H[:, None] * _unit(b - a)
        r = rf * hb if part != PART_FOREARM else rf * H * np.sqrt(B)
        out.append((part, a, b, r, colors[ck] if ck != "shorts" else colors["shorts"]))
    # feet: heel -> toe along the facing direction, resting on the floor when the ankle is at ankle height
    foot_r = 0.024 * H
    for side in ("l", "r"):
        ank = jt[:, J[side + "_ankle"]]
        drop = (0.039 * H - foot_r)[:, None] * np.array([0.0, 0.0, 1.0])
        heel = ank - drop - 0.03 * H[:, None] * face
        toe = ank - drop + 0.10 * H[:, None] * face
        out.append((PART_FOOT, heel, toe, foot_r, colors["shoe"]))
    return out


def _stack_capsules(items: list[tuple], ids: list[int], bald: np.ndarray) -> Capsules:
    """Rows grouped by person (each person's capsules in ``items`` order); empty hair caps dropped."""
    P, K = len(ids), len(items)
    a = np.stack([it[1] for it in items], axis=1).reshape(P * K, 3)
    b = np.stack([it[2] for it in items], axis=1).reshape(P * K, 3)
    r = np.stack([it[3] for it in items], axis=1).reshape(P * K)
    part = np.stack([np.full(P, it[0]) for it in items], axis=1).reshape(P * K).astype(np.int64)
    col = np.stack([it[4] for it in items], axis=1).reshape(P * K, 3).astype(np.uint8)
    owner = np.repeat(np.array(ids, np.int64), K)
    if bald.any():  # drop the empty hair caps
        keep = r > 0
        a, b, r, part, col, owner = a[keep], b[keep], r[keep], part[keep], col[keep], owner[keep]
    return Capsules(a=a, b=b, radius=r, owner=owner, part=part, color_bgr=col)
