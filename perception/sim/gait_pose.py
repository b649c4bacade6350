"""The gait model's pose, part by part (`perception.sim.bodies.BodyAnimator`): foot targets, pelvis
height, legs (two-link IK), trunk and arms; vectorised over people. ``s`` is the body's segment lengths
(`perception.sim.bodies.SEGMENTS` times the height)."""

from __future__ import annotations

import numpy as np

from perception.sim.motion import ACTION_JUMP
from perception.skeleton import J

__all__ = ["unit", "two_link", "foot_targets", "pelvis", "place_legs", "trunk", "place_arms"]


def unit(v: np.ndarray) -> np.ndarray:
    return v / np.maximum(np.linalg.norm(v, axis=-1, keepdims=True), 1e-9)


def two_link(hip: np.ndarray, target: np.ndarray, a: np.ndarray, b: np.ndarray, pole: np.ndarray):
    """Knee and ankle of a leg of segment lengths a, b reaching for ``target``, knee bent towards ``pole``.

    All (N, 3) / (N,); the ankle is ``target`` pulled in to the reach when it is too far.
    """
    d = target - hip
    dist = np.linalg.norm(d, axis=1)
    dist_c = np.clip(dist, np.abs(a - b) + 1e-3, (a + b) * 0.9995)
    dh = d / np.maximum(dist, 1e-9)[:, None]
    cos_h = (a * a + dist_c * dist_c - b * b) / (2 * a * dist_c)
    sin_h = np.sqrt(np.clip(1 - cos_h * cos_h, 0, 1))
    p = pole - np.sum(pole * dh, axis=1, keepdims=True) * dh
    p = unit(p)
    knee = hip + a[:, None] * (cos_h[:, None] * dh + sin_h[:, None] * p)
    ankle = hip + dist_c[:, None] * dh
    return knee, ankle


def foot_targets(s, H, style, blend, phase, v_gait, f_step, turning):
    """Each foot's (sign, stance, forward offset, lift, flight phase) relative to the hips in the direction
    of motion, with the stance excursion ``half``, the leg's extension ``ext`` and length ``leg``."""
    duty = np.interp(v_gait, [0.0, 1.5, 2.2, 3.0, 5.0, 8.0], [0.65, 0.62, 0.5, 0.38, 0.3, 0.22])
    half = v_gait * duty / np.maximum(f_step, 1e-6)  # stance excursion either side of the hip
    half = np.where(turning, 0.08, half)
    lift = np.clip(0.04 + 0.045 * v_gait, 0.04, 0.42) * (H / 1.8)
    leg = s["thigh"] + s["shin"]
    ext = np.interp(v_gait, [0.0, 1.5, 3.0, 8.0], [0.985, 0.975, 0.965, 0.95]) * leg
    half = np.minimum(half, 0.6 * leg)
    feet = {}
    for side, sgn, ph_off in (("l", 1.0, 0.0), ("r", -1.0, 0.5)):
        ph = (phase + ph_off) % 1.0
        stance = ph < duty
        u = np.where(stance, ph / np.maximum(duty, 1e-6), (ph - duty) / np.maximum(1 - duty, 1e-6))
        x_rel = np.where(stance, half * (1 - 2 * u), -half + half * (1 - np.cos(np.pi * u)))
        z_rel = np.where(stance, 0.0, lift * np.sin(np.pi * u))
        stand_x = sgn * style[:, 2] * 0.5
        since_off = ph - duty  # flight (running): after this foot's toe-off, before the other's strike
        flight = (since_off >= 0) & (since_off < 0.5 - duty)
        feet[side] = (sgn, stance, stand_x + blend * (x_rel - stand_x), blend * z_rel,
                      np.where(flight, since_off / np.maximum(0.5 - duty, 1e-6), -1.0))
    return feet, half, ext, leg


def pelvis(s, H, xy, feet, half, ext, leg, v_gait, blend, act, t_act):
    """Mid-hip (n, 3), the floor height of the feet (n,) and who is jumping (n,).

    Every stance foot must reach the floor; the pelvis rises towards mid-stance (an inverted pendulum
    when walking, a stiffer knee-flexed leg when running) and on a low arc in the flight phase of running.
    """
    n = len(xy)
    h_min = np.sqrt(np.maximum(ext ** 2 - half ** 2, 0.05))
    k_vault = np.interp(v_gait, [0.0, 1.5, 3.0, 5.0], [0.6, 0.6, 0.35, 0.25])
    h_gait = np.full(n, np.inf)
    for _sgn, stance, x_rel, _z, fl in feet.values():
        h_leg = h_min + k_vault * (np.sqrt(np.maximum(ext ** 2 - x_rel ** 2, 0.05)) - h_min)
        h_gait = np.where(stance, np.minimum(h_gait, h_leg), h_gait)
        rise = 0.04 * np.clip(v_gait / 5.0, 0, 1) * H / 1.8
        h_gait = np.where(~stance & (fl >= 0), np.minimum(h_gait, h_min + rise * np.sin(np.pi * np.clip(fl, 0, 1))),
                          h_gait)
    h_gait = np.where(np.isfinite(h_gait), h_gait, h_min)
    hip_h_gait = s["ankle_h"] + h_gait
    hip_h_stand = s["ankle_h"] + 0.99 * leg
    hip_h = hip_h_stand + blend * (hip_h_gait - hip_h_stand)
    jump_z = np.zeros(n)
    jumping = act == ACTION_JUMP
    if jumping.any():  # crouch 0-0.2 s, flight 0.2-0.65 s (ballistic), land 0.65-0.8 s
        ta = t_act
        crouch = np.where(ta < 0.2, np.sin(np.pi * ta / 0.4), np.where(ta > 0.65, np.sin(np.pi * np.clip(
            (0.8 - ta) / 0.3, 0, 1)) * 0.6, 0.0))
        tf = np.clip(ta - 0.2, 0.0, 0.45)
        jump_z = np.where(jumping, 9.81 * tf * (0.45 - tf) / 2.0, 0.0)
        hip_h = np.where(jumping, hip_h - 0.12 * H / 1.8 * crouch, hip_h)
    mid_hip = np.concatenate([xy, (hip_h + jump_z)[:, None]], axis=1)
    return mid_hip, s["ankle_h"] + jump_z, jumping


def place_legs(joints, s, style, feet, mid_hip, floor, pelvis_twist, left, fwd, move_dir) -> None:
    """Hips, knees and ankles into ``joints`` (two-link IK from the hips to the foot targets)."""
    n = len(mid_hip)
    for side, (sgn, _stance, x_rel, z_rel, _fl) in feet.items():
        lat = sgn * (s["hip"] + style[:, 1])
        hip_dir = left * np.cos(pelvis_twist)[:, None] * sgn + fwd * np.sin(pelvis_twist)[:, None] * (-sgn)
        hip = mid_hip + s["hip"][:, None] * hip_dir
        foot = (mid_hip + lat[:, None] * left + x_rel[:, None] * move_dir
                + np.stack([np.zeros(n), np.zeros(n), floor + z_rel - mid_hip[:, 2]], axis=1))
        pole = fwd + 0.05 * sgn * left
        knee, ankle = two_link(hip, foot, s["thigh"], s["shin"], pole)
        joints[:, J[side + "_hip"]] = hip
        joints[:, J[side + "_knee"]] = knee
        joints[:, J[side + "_ankle"]] = ankle


def trunk(joints, s, mid_hip, blend, speed, jumping, turning, pelvis_twist, up, fwd, left):
    """Neck and nose into ``joints`` (forward lean with speed, twist against the pelvis); returns the
    neck, spine direction, chest forward direction and shoulder axis."""
    lean = blend * np.interp(speed, [0.0, 1.5, 3.0, 5.0, 8.0], [0.02, 0.05, 0.12, 0.2, 0.3])
    lean = np.where(jumping, 0.05, lean)
    spine_dir = np.cos(lean)[:, None] * up + np.sin(lean)[:, None] * fwd
    neck = mid_hip + s["spine"][:, None] * spine_dir
    joints[:, J["neck"]] = neck
    chest_fwd = np.cross(left, spine_dir)  # unit, forward-ish, perpendicular to the spine
    twist = -pelvis_twist * 1.5 + np.where(turning, 0.3, 0.0)
    sh_dir = left * np.cos(twist)[:, None] + fwd * np.sin(twist)[:, None]
    joints[:, J["nose"]] = neck + s["head_up"][:, None] * spine_dir + s["head_fwd"][:, None] * chest_fwd
    return neck, spine_dir, chest_fwd, sh_dir


def place_arms(joints, s, style, blend, v_gait, overhead, phase, neck, spine_dir, chest_fwd, sh_dir, left, up
                ) -> None:
    """Shoulders, elbows and wrists into ``joints``: arms swing against the legs; overhead for jumps and
    arms-up (``overhead`` 0..1)."""
    swing_amp = style[:, 0] * blend * np.interp(v_gait, [0.0, 1.5, 3.0, 5.0, 8.0], [0.0, 0.3, 0.55, 0.8, 1.0])
    elbow_bend = 0.15 + blend * np.interp(v_gait, [0.0, 1.5, 3.0, 5.0, 8.0], [0.0, 0.25, 1.1, 1.4, 1.6])
    for side, sgn, ph_off in (("l", 1.0, 0.5), ("r", -1.0, 0.0)):  # each arm swings with the other leg
        shoulder = neck + (sgn * s["shoulder"])[:, None] * sh_dir
        flex = swing_amp * np.sin(2 * np.pi * (phase + ph_off) + np.pi / 2)
        flex = flex + overhead * (2.9 - flex)
        abd = style[:, 3] + overhead * 0.15
        bend = elbow_bend * (1 - overhead * 0.8)
        # upper arm: from hanging (-spine) rotate forward by flex, outwards by abd
        down = -spine_dir
        ua = (np.cos(flex)[:, None] * down + np.sin(flex)[:, None] * chest_fwd)
        ua = unit(np.cos(abd)[:, None] * ua + (np.sin(abd) * sgn)[:, None] * left)
        elbow = shoulder + s["upper_arm"][:, None] * ua
        # forearm: bend forward (towards chest_fwd) around the elbow
        perp = unit(chest_fwd - np.sum(chest_fwd * ua, axis=1, keepdims=True) * ua)
        perp = np.where((np.abs(np.sum(chest_fwd * ua, axis=1)) > 0.98)[:, None], unit(-spine_dir * 0 + up), perp)
        fa = np.cos(bend)[:, None] * ua + np.sin(bend)[:, None] * perp
        wrist = elbow + s["forearm"][:, None] * unit(fa)
        joints[:, J[side + "_shoulder"]] = shoulder
        joints[:, J[side + "_elbow"]] = elbow
        joints[:, J[side + "_wrist"]] = wrist
