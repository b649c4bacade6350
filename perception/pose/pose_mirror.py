"""A 3D left / right mirror check of the estimated skeletons, after the network.

A single-view 2D estimator (MediaPipe) often labels a player who faces away from every camera as facing
them: the whole body's left / right labels are mirrored the same way in every view, so no multi-view 2D
check (`perception.pose.pose2d_flips`, `perception.pose.pose2d_consistency`) can see it, and the network
returns a skeleton facing backwards. Here the estimated skeleton's facing (forward = up x (right hip - left
hip + right shoulder - left shoulder), horizontal) is weighed against evidence that does not come from the
labels:

- ``history``: the mean cosine between this facing and the same track's last ``HISTORY`` facings (a player
  does not turn round in a fifth of a second; mirrors come and go from frame to frame);
- ``travel``: the track's horizontal velocity along the facing (m/s, clipped to +-3: players mostly move
  forwards);
- ``knee``: how far both knees sit in front of their hip-ankle lines (m; knees bend forwards);
- ``elbow``: how far both elbows sit behind their shoulder-wrist lines (m; elbows bend backwards);
- ``nose``: how far the nose sits in front of the neck (m).

Every term changes sign when the labels are swapped, so the score ``EVIDENCE_WEIGHTS . terms`` does too; a
score below ``-MARGIN`` means the mirrored labelling is the likelier one, and the whole skeleton's left / right
labels (joints and confidences) are swapped, which is exact when every view was mirrored. The weights are a
logistic fit (no intercept) on *training* motions only: MediaPipe 2D on renders (sets mp73 / mp74: the five
training pose kinds and the CMU training subjects) and simulated-detector 2D (src_train11, kt_train41,
cmu_train61), so that a player turning round (history and travel both lag) is not taken for a mirror; the
margin was chosen on validation sets (`docs/bench/history/pose.md`, "Issue I, session 16 (MediaPipe)"). The
history is of the estimates as they came, not as decided, so one wrong decision does not carry on.
"""

from __future__ import annotations

from collections import deque

import numpy as np

from perception.pose.pose2d_flips import flip_left_right
from perception.skeleton import JOINT_NAMES

__all__ = ["EVIDENCE_WEIGHTS", "MARGIN", "HISTORY", "facing", "evidence_terms", "MirrorCheck", "unmirror_samples"]

HISTORY = 3  # past facings of a track that the history term averages
# history, travel, knee, elbow, nose (fitted on training sets; see the module docstring)
EVIDENCE_WEIGHTS = np.array([2.21, 0.39, 8.04, 0.54, 6.56])
MARGIN = 0.25  # a skeleton is relabelled when its score is below -MARGIN
_FORGET_CALLS = 50  # a track unseen for this many calls loses its history

_J = {n: i for i, n in enumerate(JOINT_NAMES)}


def facing(joints: np.ndarray) -> np.ndarray:
    """(P, 3) unit horizontal forward of (P, 15, 3) skeletons by their left / right labels (zeros if none)."""
    j = np.nan_to_num(np.asarray(joints, np.float64))
    right = (j[:, _J["r_hip"]] - j[:, _J["l_hip"]]) + (j[:, _J["r_shoulder"]] - j[:, _J["l_shoulder"]])
    fwd = np.stack([-right[:, 1], right[:, 0], np.zeros(len(j))], axis=1)  # up x right
    n = np.linalg.norm(fwd, axis=1, keepdims=True)
    return np.where(n > 1e-6, fwd / np.maximum(n, 1e-6), 0.0)


def _bend(j: np.ndarray, fwd: np.ndarray, mid: str, a: str, b: str) -> np.ndarray:
    """(P,) both sides' ``mid`` joint offset from the ``a``-``b`` line's midpoint, along ``fwd``."""
    out = np.zeros(len(j))
    for s in "lr":
        off = j[:, _J[f"{s}_{mid}"]] - 0.5 * (j[:, _J[f"{s}_{a}"]] + j[:, _J[f"{s}_{b}"]])
        out += (off * fwd).sum(-1)
    return out


def evidence_terms(joints: np.ndarray, velocity: np.ndarray, history: np.ndarray) -> np.ndarray:
    """(P, 5) terms history, travel, knee, elbow, nose (module docstring) of (P, 15, 3) skeletons with
    their tracks' (P, 3) velocities and (P,) history cosines."""
    j = np.nan_to_num(np.asarray(joints, np.float64))
    fwd = facing(j)
    v = np.nan_to_num(np.asarray(velocity, np.float64)).reshape(-1, 3)
    travel = np.clip(v[:, 0] * fwd[:, 0] + v[:, 1] * fwd[:, 1], -3.0, 3.0)
    knee = _bend(j, fwd, "knee", "hip", "ankle")
    elbow = -_bend(j, fwd, "elbow", "shoulder", "wrist")
    nose = ((j[:, _J["nose"]] - j[:, _J["neck"]]) * fwd).sum(-1)
    return np.stack([np.asarray(history, np.float64), travel, knee, elbow, nose], axis=1)


class MirrorCheck:
    """The per-track state of the check (each track's last ``HISTORY`` facings) and the check itself."""

    def __init__(self) -> None:
        self._hist: dict[int, deque] = {}
        self._seen: dict[int, int] = {}
        self._calls = 0

    def history_cosines(self, ids: list[int], fwd: np.ndarray) -> np.ndarray:
        """(P,) mean cosine of each facing with its track's stored facings (0 without any)."""
        out = np.zeros(len(ids))
        for k, tid in enumerate(ids):
            h = self._hist.get(int(tid))
            if h:
                out[k] = float(np.mean(np.asarray(h) @ fwd[k]))
        return out

    def remember(self, ids: list[int], fwd: np.ndarray, use: np.ndarray) -> None:
        self._calls += 1
        for k, tid in enumerate(ids):
            if use[k] and np.any(fwd[k]):
                self._hist.setdefault(int(tid), deque(maxlen=HISTORY)).append(fwd[k].copy())
                self._seen[int(tid)] = self._calls
        for tid in [t for t, c in self._seen.items() if self._calls - c > _FORGET_CALLS]:
            self._hist.pop(tid, None)
            self._seen.pop(tid, None)

    def apply(self, ids: list[int], joints: np.ndarray, conf: np.ndarray, velocity: np.ndarray,
              use: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """One frame's skeletons (P, 15, 3) and confidences (P, 15) with the mirrored ones relabelled (new
        arrays), and which were (P,) bool; only players with ``use`` take part or enter the history."""
        fwd = facing(joints)
        score = evidence_terms(joints, velocity, self.history_cosines(ids, fwd)) @ EVIDENCE_WEIGHTS
        flip = np.asarray(use, bool) & (score < -MARGIN) & np.isfinite(np.asarray(joints)).all(axis=(1, 2))
        self.remember(ids, fwd, np.asarray(use, bool))
        joints = np.array(joints, np.float64, copy=True)
        conf = np.array(conf, np.float64, copy=True)
        if flip.any():
            joints[flip] = flip_left_right(joints[flip])
            conf[flip] = flip_left_right(conf[flip][..., None])[..., 0]
        return joints, conf, flip


def unmirror_samples(joints: np.ndarray, conf: np.ndarray, keys: np.ndarray, frames: np.ndarray,
                     centres: np.ndarray, rate_hz: float | np.ndarray
                     ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``MirrorCheck`` over samples of many players and frames (an evaluation set), frame by frame as the
    live stage sees them; each player's velocity is the backward difference of its box ``centres`` (S, 3)
    at ``rate_hz`` (one rate or one per sample; zero on its first frame). Returns joints, confidences and the flipped mask (S,)."""
    keys, frames = np.asarray(keys), np.asarray(frames)
    centres = np.asarray(centres, np.float64)
    rate = np.broadcast_to(np.asarray(rate_hz, np.float64), (len(keys),))
    vel = np.zeros((len(keys), 3))
    last: dict[int, int] = {}
    order = np.lexsort((keys, frames))
    for i in order:
        p = last.get(int(keys[i]))
        if p is not None and frames[i] > frames[p]:
            vel[i] = (centres[i] - centres[p]) * rate[i] / float(frames[i] - frames[p])
        last[int(keys[i])] = int(i)
    out_j, out_c = np.array(joints, np.float64, copy=True), np.array(conf, np.float64, copy=True)
    flipped = np.zeros(len(keys), bool)
    check = MirrorCheck()
    for f in np.unique(frames):
        idx = np.flatnonzero(frames == f)
        j, c, fl = check.apply([int(k) for k in keys[idx]], out_j[idx], out_c[idx], vel[idx],
                               np.ones(len(idx), bool))
        out_j[idx], out_c[idx], flipped[idx] = j, c, fl
    return out_j, out_c, flipped
