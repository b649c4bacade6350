"""Fitting each pose to its player's own bone lengths (the body profile).

A player's bones do not change length between frames, but a network's per-frame estimate does (on the
shifted domain its bone lengths are off by about 20 mm on average, the median over a track's history by
about 6). ``fit_bone_lengths`` moves the joints of each pose so that every bone takes the track's median
length: position-based projection, a few sweeps over the bones (in groups that share no joint), each bone's correction shared
between its two joints in proportion to their *mobility* (for the network ``exp(H_j)``, H_j the joint's
soft-max entropy, so an uncertain joint moves more than a sharp one). Left and right bones take their mean
(`symmetric_lengths`). Only the lengths are imposed; directions come from the estimate.

The lengths are causal: the estimator feeds each frame's raw pose to the track's
`perception.pose.profile.BodyProfileTracker` first, then fits it to the medians so far (none until the
track has ``pose.bone_fit_min_frames`` poses). ``fit_sequence`` does the same over evaluation samples in
frame order.
"""

from __future__ import annotations

import numpy as np

from perception.pose.profile import BodyProfileTracker
from perception.skeleton import BONES, SYMMETRIC_BONES
from perception.types import Pose

__all__ = ["symmetric_lengths", "fit_bone_lengths", "fit_frame", "fit_sequence"]

_BONE_INDEX = np.array(BONES)  # (14, 2) parent, child


def symmetric_lengths(lengths: np.ndarray) -> np.ndarray:
    """(..., 14) bone lengths with each left/right pair replaced by its mean (NaN-aware)."""
    out = np.array(lengths, np.float64, copy=True)
    for a, b in SYMMETRIC_BONES:
        la, lb = out[..., a], out[..., b]
        mean = np.where(np.isfinite(la) & np.isfinite(lb), 0.5 * (la + lb), np.where(np.isfinite(la), la, lb))
        out[..., a] = mean
        out[..., b] = mean
    return out


def _disjoint_groups() -> list[np.ndarray]:
    """The bones split greedily (root first) into groups that share no joint, so each group is one update."""
    groups: list[list[int]] = []
    used: list[set[int]] = []
    for b, (p, c) in enumerate(BONES):
        for g, joints in zip(groups, used, strict=True):
            if p not in joints and c not in joints:
                g.append(b)
                joints.update((p, c))
                break
        else:
            groups.append([b])
            used.append({p, c})
    return [np.array(g) for g in groups]


_GROUPS = _disjoint_groups()  # 4 groups: the neck has four bones


def fit_bone_lengths(joints: np.ndarray, lengths: np.ndarray, mobility: np.ndarray | None = None,
                     iters: int = 3) -> np.ndarray:
    """Joints (P, 15, 3) moved so that bone b has length ``lengths[:, b]`` (P, 14; NaN: leave that bone).

    ``mobility`` (P, 15) > 0 splits each bone's correction between its joints (None: equally); a bone with
    an unplaced (NaN) joint is left as it is.
    """
    x = np.array(joints, np.float64, copy=True)
    if x.size == 0:
        return x
    w = np.ones(x.shape[:2]) if mobility is None else np.maximum(np.asarray(mobility, np.float64), 1e-9)
    target = np.asarray(lengths, np.float64)
    known = np.isfinite(target)
    target = np.where(known, target, 0.0)
    plan = []
    for g in _GROUPS:
        p, c = _BONE_INDEX[g, 0], _BONE_INDEX[g, 1]
        plan.append((p, c, target[:, g], known[:, g], (w[:, p] / (w[:, p] + w[:, c]))[..., None]))
    for _ in range(iters):
        for p, c, tg, ok, share in plan:  # bones of a group share no joint: one vectorised update
            v = x[:, c] - x[:, p]
            n = np.linalg.norm(v, axis=-1)
            scale = np.where(ok & (n > 1e-6), 1.0 - tg / np.maximum(n, 1e-6), 0.0)
            step = np.where(np.isfinite(v), scale[..., None] * v, 0.0)  # an unplaced (NaN) joint: bone left
            x[:, p] += share * step
            x[:, c] -= (1.0 - share) * step
    return x


def fit_frame(profiles: BodyProfileTracker, track_ids: list[int], joints: np.ndarray, conf: np.ndarray,
              mobility: np.ndarray | None, min_frames: int, iters: int, feed: np.ndarray | None = None
              ) -> np.ndarray:
    """One frame: each raw pose goes into ``profiles`` first (only where ``feed``, default all), then is
    fitted to its track's medians so far."""
    lengths = np.full((len(track_ids), len(BONES)), np.nan)
    for k, tid in enumerate(track_ids):
        if feed is None or feed[k]:
            profiles.update(Pose(int(tid), np.asarray(joints[k], np.float64), np.asarray(conf[k], np.float64)))
        med = profiles.bone_lengths(int(tid), min_frames)
        if med is not None:
            lengths[k] = med
    if not np.isfinite(lengths).any():
        return np.asarray(joints, np.float64)
    return fit_bone_lengths(joints, symmetric_lengths(lengths), mobility, iters)


def fit_sequence(joints: np.ndarray, conf: np.ndarray, mobility: np.ndarray | None, player_ids: np.ndarray,
                 frame_ids: np.ndarray, min_frames: int = 5, iters: int = 3) -> np.ndarray:
    """``fit_frame`` over samples (S, 15, 3) of several frames, frame by frame in time order (causal)."""
    joints = np.asarray(joints, np.float64)
    out = joints.copy()
    if len(joints) == 0:
        return out
    profiles = BodyProfileTracker(min_frames=min_frames)
    frame_ids = np.asarray(frame_ids)
    for f in np.unique(frame_ids):
        idx = np.flatnonzero(frame_ids == f)
        mob = None if mobility is None else np.asarray(mobility)[idx]
        out[idx] = fit_frame(profiles, [int(p) for p in np.asarray(player_ids)[idx]], joints[idx],
                             np.asarray(conf)[idx], mob, min_frames, iters)
    return out

