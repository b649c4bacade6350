"""Body motion sources beyond the gait model: BVH motion capture and the pose generator, retargeted onto
each simulated player's own bones and mixed with the gait model (``--body-motion``).

A ``Clip`` is a motion in body-15 form that does not depend on anybody's size: per frame the 14 bones'
unit directions in the body frame (x forward, y left, z up; the facing taken from the hips each frame) and
a *lift*, the mid-hip height above the lowest height the body could stand at, in leg lengths (a jump's
flight; 0 when a foot, a knee or a hip rests on the floor). ``retarget`` gives the directions each
player's bone lengths (``bone_lengths``: the simulator's Winter fractions of its height), places the
mid-hip at the trajectory's position and turns the body to the trajectory's heading, so positions still
come from the motion source.

``MixedAnimator`` wraps `perception.sim.bodies.BodyAnimator`: each player's time is cut into segments;
a segment is a clip drawn from the bank with probability ``share`` (played at its own rate, from a random
start), else 2-5 s of the gait model. A player faster than 1.5 m/s always walks or runs with the gait
model (mocap clips are played in place; their steps would slide).

Specs (``--body-motion``): ``gait`` (default: the gait model alone), ``bvh:DIR`` (every ``*.bvh`` or
``*.bvh.gz`` under DIR), ``cmu:train`` / ``cmu:val`` / ``cmu:test`` (the packaged CMU motion capture, ``perception/sim/motions``:
training subjects, the validation subject, or the held-out test subjects; each refuses a file of another
split's subject), ``poses`` or ``poses:KIND,KIND`` (`perception.sim.pose_generator`), joined by ``+``, with an
optional ``@SHARE`` (default 0.5): e.g. ``bvh:motions/train+poses@0.6``. A ``mirror`` part adds the left/right
mirror of every clip named before it (``mirror_clip``; ``cmu:train+mirror`` plays each clip and its mirror),
``mirror:only`` replaces them by their mirrors.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from perception.errors import ConfigError, SensorFileError
from perception.sim.bodies import SEGMENTS, BodyAnimator, BodyProfile
from perception.sim.motion import MotionState
from perception.skeleton import BONES, FLIP_PAIRS, NUM_JOINTS, J

__all__ = ["Clip", "bone_lengths", "retarget", "clip_from_joints", "bvh_clip", "load_bvh_clips", "load_cmu",
           "ClipBank", "MixedAnimator", "mirror_clip", "parse_body_motion", "CMU_DIR", "CMU_TRAIN_SUBJECTS", "CMU_VAL_SUBJECTS",
           "CMU_TEST_SUBJECTS"]

_PARENT = np.array([p for p, _ in BONES])
_CHILD = np.array([c for _, c in BONES])


def _flip_bones() -> np.ndarray:
    """(14,) for each bone its left/right twin's index (the spine and head: themselves)."""
    flip = np.arange(NUM_JOINTS)
    for left, right in FLIP_PAIRS:
        flip[left], flip[right] = right, left
    index = {b: k for k, b in enumerate(BONES)}
    return np.array([index[(int(flip[p]), int(flip[c]))] for p, c in BONES])


_FLIP_BONE = _flip_bones()
_FAST_MPS = 1.5
CMU_DIR = Path(__file__).resolve().parent / "motions"
CMU_TRAIN_SUBJECTS = ("01", "03", "05", "07", "94", "135")
CMU_VAL_SUBJECTS = ("131",)  # validation: never trained on; choices and calibration only (motions/README.md)
CMU_TEST_SUBJECTS = ("02", "06")  # held out: never trained, calibrated or tuned on (motions/README.md)
_CMU_SPLITS = {"train": CMU_TRAIN_SUBJECTS, "val": CMU_VAL_SUBJECTS, "test": CMU_TEST_SUBJECTS}


@dataclass
class Clip:
    """A size-free body-15 motion (module docstring)."""

    name: str  # e.g. the BVH file name or "pose:crouch"
    subject: str  # the mocap subject or the pose kind (what train/test splits keep apart)
    rate_hz: float
    dirs: np.ndarray  # (F, 14, 3) unit bone directions, body frame
    lift: np.ndarray  # (F,) mid-hip height above the lowest stance, leg lengths

    @property
    def seconds(self) -> float:
        return len(self.dirs) / self.rate_hz


def mirror_clip(clip: Clip) -> Clip:
    """The left/right mirror of ``clip``: every frame reflected across the body's sagittal plane (body-frame
    y negated) with the left and right bones swapped; same subject, rate and lift."""
    dirs = np.asarray(clip.dirs, np.float64)[:, _FLIP_BONE] * np.array([1.0, -1.0, 1.0])
    return Clip(f"mirror:{clip.name}", clip.subject, clip.rate_hz, dirs, np.array(clip.lift, np.float64))


def bone_lengths(height_m: float) -> np.ndarray:
    """(14,) bone lengths (BONES order) of a simulated body of ``height_m`` (the simulator's fractions)."""
    s = SEGMENTS
    head = float(np.hypot(s["head_up"], s["head_fwd"]))
    one = [s["spine"], head, s["shoulder"], s["upper_arm"], s["forearm"], s["hip"], s["thigh"], s["shin"]]
    return height_m * np.array(one + one[2:])


def _chain(dirs: np.ndarray, lengths: np.ndarray) -> np.ndarray:
    """(..., 15, 3) joints relative to the mid-hip from (..., 14, 3) directions and (14,) lengths."""
    out = np.zeros(dirs.shape[:-2] + (NUM_JOINTS, 3))
    for b, (p, c) in enumerate(BONES):  # parents come first in BONES
        out[..., c, :] = out[..., p, :] + lengths[b] * dirs[..., b, :]
    return out


def _stance_height(rel: np.ndarray, leg: float) -> np.ndarray:
    """(...,) lowest mid-hip height at which no joint is under the floor: ankles sit at the ankle height,
    every other joint at least 0.1 leg lengths up (a knee, a hip or a hand on the floor)."""
    pad = np.full(NUM_JOINTS, 0.1 * leg)
    pad[[J["l_ankle"], J["r_ankle"]]] = SEGMENTS["ankle_h"] / (SEGMENTS["thigh"] + SEGMENTS["shin"]) * leg
    return np.max(pad - rel[..., 2], axis=-1)


def retarget(dirs: np.ndarray, lift: float, lengths: np.ndarray, xy: np.ndarray, heading: float) -> np.ndarray:
    """(15, 3) court-frame joints: directions (14, 3) with ``lengths`` (14,), mid-hip at ``xy`` (2,), facing
    ``heading`` (rad), raised by ``lift`` leg lengths above the lowest stance."""
    rel = _chain(np.asarray(dirs, np.float64), np.asarray(lengths, np.float64))
    leg = float(lengths[6] + lengths[7])
    c, s = np.cos(heading), np.sin(heading)
    rot = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    out = rel @ rot.T
    out[:, 0] += xy[0]
    out[:, 1] += xy[1]
    out[:, 2] += _stance_height(rel, leg) + lift * leg
    return out


def clip_from_joints(joints: np.ndarray, rate_hz: float, name: str, subject: str) -> Clip:
    """A clip from body-15 joints (F, 15, 3) in z-up axes (any units): per-frame facing from the hips."""
    x = np.asarray(joints, np.float64)
    left = x[:, J["l_hip"]] - x[:, J["r_hip"]]
    yaw = np.arctan2(-left[:, 0], left[:, 1])  # forward = left x up: the facing that puts the left hip at +y
    c, s = np.cos(-yaw), np.sin(-yaw)
    rel = x - x[:, J["mid_hip"]][:, None]
    body = np.stack([c[:, None] * rel[..., 0] - s[:, None] * rel[..., 1],
                     s[:, None] * rel[..., 0] + c[:, None] * rel[..., 1], rel[..., 2]], axis=-1)
    bones = body[:, _CHILD] - body[:, _PARENT]
    lengths = np.median(np.linalg.norm(bones, axis=-1), axis=0)
    dirs = bones / np.maximum(np.linalg.norm(bones, axis=-1, keepdims=True), 1e-9)
    leg = float(lengths[6] + lengths[7])
    if not leg > 0:
        raise ValueError(f"{name}: the legs have no length")
    stance = _stance_height(_chain(dirs, lengths), leg)
    ankle_h = SEGMENTS["ankle_h"] / (SEGMENTS["thigh"] + SEGMENTS["shin"]) * leg
    ankles = np.minimum(x[:, J["l_ankle"], 2], x[:, J["r_ankle"], 2])
    floor = np.percentile(ankles, 2) - ankle_h
    lift = np.clip((x[:, J["mid_hip"], 2] - floor - stance) / leg, 0.0, 1.5)
    return Clip(name, subject, float(rate_hz), dirs, lift)


def bvh_clip(path: str | Path, rate_hz: float = 30.0) -> Clip:
    """A BVH file as a clip, resampled to about ``rate_hz`` (nearest frames). Subject: the file name's
    part before the first ``_`` (CMU naming ``SS_TT.bvh``).

    Raises:
        SensorFileError: the file does not parse or lacks a body-15 joint.
    """
    from perception.sim.bvh import bvh_body15, read_bvh

    bvh = read_bvh(path)
    step = max(1, int(round(1.0 / (bvh.frame_time * rate_hz))))
    frames = np.arange(0, bvh.frames, step)
    joints = bvh_body15(bvh, frames)
    if not np.isfinite(joints).all():
        raise SensorFileError(path, "the motion gives non-finite joint positions")
    try:
        return clip_from_joints(joints, 1.0 / (bvh.frame_time * step), Path(path).name, Path(path).stem.split("_")[0])
    except ValueError as exc:
        raise SensorFileError(path, str(exc)) from None


def load_bvh_clips(directory: str | Path, rate_hz: float = 30.0) -> list[Clip]:
    """Every ``*.bvh`` and ``*.bvh.gz`` under ``directory`` (sorted) as clips. Raises SensorFileError (no files,
    or one that does not parse: names it)."""
    directory = Path(directory)
    files = sorted([*directory.rglob("*.bvh"), *directory.rglob("*.bvh.gz")]) if directory.is_dir() else []
    if not files:
        raise SensorFileError(directory, "no .bvh or .bvh.gz files here")
    return [bvh_clip(f, rate_hz) for f in files]


def load_cmu(split: str, directory: str | Path | None = None) -> list[Clip]:
    """The packaged CMU clips of ``split`` ("train", "val" or "test"). Raises ConfigError (unknown split) or
    SensorFileError (a directory holding another split's subject, e.g. a test subject in training: the split
    must not leak)."""
    if split not in _CMU_SPLITS:
        raise ConfigError("body_motion", f"cmu:{split}: use cmu:train, cmu:val or cmu:test")
    directory = Path(directory) if directory is not None else CMU_DIR / split
    clips = load_bvh_clips(directory)
    allowed = _CMU_SPLITS[split]
    for c in clips:
        if c.subject not in allowed:
            raise SensorFileError(directory / c.name, f"subject {c.subject} is not a CMU {split} subject "
                                  f"({', '.join(allowed)})")
    return clips


class ClipBank:
    """Clips to draw from (seeded by the caller's generator)."""

    def __init__(self, clips: list[Clip]):
        if not clips:
            raise ConfigError("body_motion", "no clips to play")
        self.clips = clips

    def draw(self, rng: np.random.Generator) -> tuple[Clip, float, float]:
        """(clip, start s, duration s): a random clip from a random start, at most 6 s of it."""
        clip = self.clips[int(rng.integers(len(self.clips)))]
        dur = min(clip.seconds, float(rng.uniform(2.0, 6.0)))
        start = float(rng.uniform(0.0, max(0.0, clip.seconds - dur)))
        return clip, start, dur


class MixedAnimator:
    """``BodyAnimator`` with clip segments mixed in (state: each player's current segment)."""

    def __init__(self, profiles: dict[int, BodyProfile], seed: int, bank: ClipBank, share: float = 0.5):
        self.base = BodyAnimator(profiles, seed)
        self.profiles = profiles
        self.bank = bank
        self.share = float(share)
        self._rng = np.random.default_rng([int(seed), 0xB0D7])
        self._seg: dict[int, list] = {}  # pid -> [clip or None, start s, duration s, elapsed s]

    def _next(self, pid: int) -> list:
        if self._rng.random() < self.share:
            clip, start, dur = self.bank.draw(self._rng)
            return [clip, start, dur, 0.0]
        return [None, 0.0, float(self._rng.uniform(2.0, 5.0)), 0.0]

    def step(self, state: MotionState, dt: float) -> dict[int, np.ndarray]:
        """Like ``BodyAnimator.step``: player id -> (15, 3) joints of every present player."""
        joints = self.base.step(state, dt)
        rows = {int(p): k for k, p in enumerate(np.asarray(state.ids))}
        for pid in joints:
            seg = self._seg.get(pid)
            if seg is None:
                seg = self._seg[pid] = self._next(pid)
            else:
                seg[3] += dt
                if seg[3] >= seg[2]:
                    seg = self._seg[pid] = self._next(pid)
            k = rows[pid]
            clip = seg[0]
            if clip is None or float(np.hypot(*state.velocity[k])) > _FAST_MPS:
                continue
            f = min(len(clip.dirs) - 1, int((seg[1] + seg[3]) * clip.rate_hz))
            height = self.profiles[pid].height_m if pid in self.profiles else 1.85
            joints[pid] = retarget(clip.dirs[f], float(clip.lift[f]), bone_lengths(height),
                                   np.asarray(state.xy[k], np.float64), float(state.heading[k]))
        return joints


def parse_body_motion(spec: str, seed: int = 0) -> tuple[ClipBank | None, float]:
    """(bank, share) of a ``--body-motion`` spec (module docstring); (None, 0) for ``gait``.

    Raises:
        ConfigError: an unknown part, a bad share or pose kind.
        SensorFileError: a BVH directory without files or with a file that does not parse.
    """
    from perception.sim.pose_generator import ALL_KINDS, expand_kinds, generate_clips

    spec = (spec or "gait").strip()
    body, _, share_s = spec.partition("@")
    try:
        share = float(share_s) if share_s else 0.5
    except ValueError:
        raise ConfigError("body_motion", f"share after '@' must be a number, got '{share_s}'") from None
    if not 0.0 <= share <= 1.0:
        raise ConfigError("body_motion", f"share must be in [0, 1], got {share}")
    clips: list[Clip] = []
    for part in body.split("+"):
        kind, _, arg = part.partition(":")
        if kind == "gait" and not arg:
            continue
        if kind == "mirror":
            if arg not in ("", "only"):
                raise ConfigError("body_motion", f"'{part}': use mirror or mirror:only")
            if not clips:
                raise ConfigError("body_motion", f"'{part}' mirrors the clips named before it: none here "
                                  "(e.g. cmu:train+mirror)")
            mirrored = [mirror_clip(c) for c in clips]
            clips = mirrored if arg == "only" else clips + mirrored
            continue
        if kind == "bvh" and arg:
            clips += load_bvh_clips(arg)
        elif kind == "cmu":
            clips += load_cmu(arg)
        elif kind == "poses":
            kinds = expand_kinds([k for k in arg.split(",") if k]) if arg else None
            bad = [k for k in kinds or [] if k not in ALL_KINDS]
            if bad:
                raise ConfigError("body_motion", f"unknown pose kind(s) {', '.join(bad)}; known: "
                                  f"{', '.join(ALL_KINDS)}, athletic")
            clips += generate_clips(kinds, seed=seed)
        else:
            raise ConfigError("body_motion", f"unknown part '{part}': use gait, bvh:DIR, cmu:train|val|test, poses[:KIND,...] "
                              "or mirror[:only]")
    return (ClipBank(clips), share) if clips else (None, 0.0)
