"""The evidence stage of the confidence calibration: per-joint confidence from what the pose stage knows.

The network's confidence (after the per-joint Platt map, `perception.pose.calibration`) barely moves with how
hard a set is, so no monotone map of it serves every set. This optional stage (the calibration file's
``"evidence"`` entry, fitted by ``courtside train calibration --objective evidence``,
`perception.pose.calibration_evidence_fit`) is a logistic model over per-joint evidence the stage already has
after the bone fit:

    p = sigmoid(sum_k w_k (f_k - mu_k) / sd_k + b_j)

with one offset ``b_j`` per joint and the features ``f_k`` named in the file (``FEATURES``):

- ``logit_conf``: logit of the first-stage confidence; ``mean_logit_conf``: its mean over the player's joints;
- ``log_disagree``: log(d + 0.01), d how far the fitted joint projects from the 2D joints that saw it (person
  heights, `perception.pose.pose2d_consistency.disagreement_2d`; 0 where no view has it), ``no_2d`` [no view],
  ``player_log_disagree``: its median over the player's joints;
- ``view_frac``: the share of views with a 2D keypoint of the joint; ``score_2d``: their mean 2D score;
- ``log_shift``: log(|fitted - raw| + 0.005 m), how far the bone fit moved the joint;
- ``bone_dev``: the mean relative deviation of the raw pose's bones at the joint from the fitted pose's (the
  track's median lengths once it has them), ``player_bone_dev``: the largest over the player's bones — a body
  unlike the one the network reads;
- ``log_points``: log(1 + LiDAR points within 0.15 m of the fitted joint), from at most 256 of the player's points;
- ``flag_dev``: the plausibility flag's deviation of the fitted skeleton (`perception.pose.plausibility`, capped at
  1.5; the flag's scaling of the confidences still follows the stage, and the fit allows for it);
- ``rel_height``, ``reach``: the fitted joint's height above and horizontal distance from the mid-hip, in box
  heights; ``pose_spread``: the player's mean joint distance from the mid-hip (a pose unlike a standing one);
- ``track_bone_dev``, ``track_log_shift``: the running mean over the track's frames so far (this one included) of
  the player's mean ``bone_dev`` and ``log_shift`` (`frame_evidence`): a body that keeps disagreeing with the
  network's bones. At run time per track (`TrackEvidence`, in `perception.pose.estimator.PoseEstimator`), over
  samples in frame order per player in ``eval pose`` and the fit (`causal_means`).

A joint with first-stage confidence 0 (unplaced) stays 0. The file names its features, so a fit may leave
any out (e.g. ``log_points`` for a camera-only model).

An optional per-joint map of the stage's logit (the entry's ``"joint_scale"`` and ``"joint_shift"``, fitted by
``--joint-map`` under leave-one-subject-out, `perception.pose.calibration_joint`): ``z -> s_j z + t_j`` (``s_j > 0``,
so each joint keeps the order of its confidences). A file without them maps nothing (``s_j = 1``, ``t_j = 0``).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from perception.errors import SensorFileError
from perception.skeleton import BONES, JOINT_NAMES, NUM_JOINTS

__all__ = [
    "FEATURES",
    "TRACK_FEATURES",
    "EvidenceCalibration",
    "TrackEvidence",
    "evidence_features",
    "frame_evidence",
    "causal_means",
]

FEATURES = (
    "logit_conf",
    "mean_logit_conf",
    "log_disagree",
    "no_2d",
    "player_log_disagree",
    "view_frac",
    "score_2d",
    "log_shift",
    "bone_dev",
    "player_bone_dev",
    "log_points",
    "flag_dev",
    "rel_height",
    "reach",
    "pose_spread",
    "track_bone_dev",
    "track_log_shift",
)
TRACK_FEATURES = ("track_bone_dev", "track_log_shift")
_EPS = 1e-6
_NEAR_M = 0.15
_MAX_NEAR_POINTS = 256
_MID_HIP = JOINT_NAMES.index("mid_hip")
_PARENT = np.array([p for p, _ in BONES])
_CHILD = np.array([c for _, c in BONES])
# (15, 14) which bones touch each joint, each row normalised to a mean
_INCIDENT = np.zeros((NUM_JOINTS, len(BONES)))
_INCIDENT[_PARENT, np.arange(len(BONES))] = 1.0
_INCIDENT[_CHILD, np.arange(len(BONES))] = 1.0
_INCIDENT /= np.maximum(_INCIDENT.sum(1, keepdims=True), 1.0)


def _logit(c: np.ndarray) -> np.ndarray:
    c = np.clip(np.asarray(c, np.float64), _EPS, 1.0 - _EPS)
    return np.log(c) - np.log1p(-c)


def _sigmoid(x: np.ndarray) -> np.ndarray:
    return 0.5 * (1.0 + np.tanh(0.5 * np.asarray(x, np.float64)))


def _bone_lengths(x: np.ndarray) -> np.ndarray:
    return np.linalg.norm(x[:, _CHILD] - x[:, _PARENT], axis=-1)


def _points_near(fitted: np.ndarray, points: Sequence[np.ndarray]) -> np.ndarray:
    """(P, 15) log(1 + points within 0.15 m of each fitted joint), from an even stride of at most 256 points of
    each player (the count scaled by the stride); all players at once."""
    P = len(fitted)
    pad = np.full((P, _MAX_NEAR_POINTS, 3), np.inf, np.float32)
    scale = np.ones(P, np.float32)
    for i, pts in enumerate(points):
        p = np.asarray(pts)
        if p.size == 0:
            continue
        p = p.reshape(-1, p.shape[-1])
        step = max(1, -(-len(p) // _MAX_NEAR_POINTS))
        q = p[::step, :3]
        pad[i, : len(q)] = q
        scale[i] = step
    x = np.nan_to_num(fitted, nan=1e6).astype(np.float32)
    d2 = np.zeros((P, NUM_JOINTS, _MAX_NEAR_POINTS), np.float32)
    for k in range(3):
        d2 += (x[:, :, None, k] - pad[:, None, :, k]) ** 2
    out = np.log1p((d2 <= _NEAR_M**2).sum(-1) * scale[:, None])
    return np.where(np.isfinite(fitted).all(-1), out, 0.0)


def frame_evidence(raw: np.ndarray, fitted: np.ndarray) -> np.ndarray:
    """(P, 2) each player's mean over joints of ``bone_dev`` and ``log_shift`` this frame (the track features'
    per-frame values)."""
    f = evidence_features(
        np.ones(np.asarray(raw).shape[:2]),
        raw,
        fitted,
        np.zeros((len(raw), 0, NUM_JOINTS, 3)),
        [],
        np.zeros((len(raw), 7)),
        None,
        None,
        None,
        ("bone_dev", "log_shift"),
    )
    return f.mean(1)


def causal_means(values: np.ndarray, keys: np.ndarray, frame_ids: np.ndarray) -> np.ndarray:
    """(S, K) each sample's running mean of ``values`` (S, K) over its player's samples up to its frame (``keys``:
    one id per player, ``frame_ids``: the samples' frames)."""
    v = np.asarray(values, np.float64)
    out = np.empty_like(v)
    keys, frames = np.asarray(keys), np.asarray(frame_ids)
    for k in np.unique(keys):
        idx = np.flatnonzero(keys == k)
        idx = idx[np.argsort(frames[idx], kind="stable")]
        out[idx] = np.cumsum(v[idx], axis=0) / np.arange(1, len(idx) + 1)[:, None]
    return out


class TrackEvidence:
    """Per-track running sums of `frame_evidence` (the live state of the track features)."""

    def __init__(self):
        self._sum: dict[int, np.ndarray] = {}
        self._n: dict[int, int] = {}

    def means(self, ids, values: np.ndarray) -> np.ndarray:
        """(P, 2) each track's running mean with this frame's ``values`` (P, 2) added."""
        out = np.empty((len(ids), 2))
        for k, tid in enumerate(ids):
            t = int(tid)
            self._sum[t] = self._sum.get(t, np.zeros(2)) + values[k]
            self._n[t] = self._n.get(t, 0) + 1
            out[k] = self._sum[t] / self._n[t]
        return out


def _disagreement_features(fitted, pose2d, cameras, boxes, shape) -> dict[str, np.ndarray]:
    """``log_disagree``, ``no_2d`` and ``player_log_disagree`` (the 2D disagreement of the fitted joints)."""
    from perception.pose.pose2d_consistency import disagreement_2d

    d = disagreement_2d(fitted, pose2d, cameras, boxes) if len(cameras) and shape[0] else np.full(shape, np.nan)
    none = ~np.isfinite(d)
    logd = np.where(none, 0.0, np.log(np.where(none, 1.0, d) + 0.01))
    med = np.array([np.median(row[~n]) if (~n).any() else 0.0 for row, n in zip(logd, none, strict=True)])
    return {"log_disagree": logd, "no_2d": none.astype(np.float64),
            "player_log_disagree": np.broadcast_to(med[:, None], shape)}


def _view_features(pose2d: np.ndarray, P: int) -> dict[str, np.ndarray]:
    """``view_frac`` (share of views with a keypoint) and ``score_2d`` (their mean 2D score)."""
    s = pose2d[..., 2] if pose2d.ndim == 4 and pose2d.shape[1] else np.zeros((P, 1, NUM_JOINTS))
    seen = s > 0
    n = seen.sum(1)
    return {"view_frac": n / max(s.shape[1], 1), "score_2d": np.where(n > 0, (s * seen).sum(1) / np.maximum(n, 1), 0.0)}


def _bone_features(raw: np.ndarray, fitted: np.ndarray, shape) -> dict[str, np.ndarray]:
    """``bone_dev`` (the raw pose's bone-length deviation at each joint) and ``player_bone_dev`` (its largest)."""
    lf, lr = _bone_lengths(fitted), _bone_lengths(raw)
    bd = np.abs(lr - lf) / np.maximum(lf, 0.25)
    bd = np.where(np.isfinite(bd), bd, 0.0)
    return {"bone_dev": bd @ _INCIDENT.T, "player_bone_dev": np.broadcast_to(bd.max(1, initial=0.0)[:, None], shape)}


def _body_features(fitted: np.ndarray, boxes: np.ndarray, shape) -> dict[str, np.ndarray]:
    """``rel_height``, ``reach`` and ``pose_spread``: the joints about the mid-hip in box heights."""
    P = shape[0]
    h = np.maximum(np.asarray(boxes, np.float64).reshape(P, 7)[:, 5], 1.0)[:, None]
    rel = fitted - fitted[:, _MID_HIP : _MID_HIP + 1]
    rel = np.where(np.isfinite(rel), rel, 0.0)
    return {"rel_height": rel[..., 2] / h, "reach": np.linalg.norm(rel[..., :2], axis=-1) / h,
            "pose_spread": np.broadcast_to((np.linalg.norm(rel, axis=-1).mean(1) / h[:, 0])[:, None], shape)}


def evidence_features(
    conf: np.ndarray,
    raw: np.ndarray,
    fitted: np.ndarray,
    pose2d: np.ndarray,
    cameras: Sequence,
    boxes: np.ndarray,
    points: Sequence[np.ndarray] | None = None,
    dev: np.ndarray | None = None,
    track: np.ndarray | None = None,
    names: Sequence[str] = FEATURES,
) -> np.ndarray:
    """(P, 15, len(names)) features of ``names`` (module docstring) from first-stage confidences (P, 15), raw and
    bone-fitted joints (P, 15, 3), associated 2D poses (P, V, 15, 3), the cameras and boxes (P, 7); ``points``:
    each player's points (needed only for ``log_points``), ``dev``: (P,) the flag's deviations (``flag_dev``; None:
    0), ``track``: (P, 2) the track features (None: this frame's own, `frame_evidence`). Never NaN."""
    c = np.asarray(conf, np.float64)
    P = len(c)
    raw = np.asarray(raw, np.float64).reshape(P, NUM_JOINTS, 3)
    fitted = np.asarray(fitted, np.float64).reshape(P, NUM_JOINTS, 3)
    pose2d = np.asarray(pose2d, np.float64)
    want = set(names)
    lc = np.clip(_logit(c), -8.0, 8.0)
    placed = c > 0
    f: dict[str, np.ndarray] = {
        "logit_conf": lc,
        "mean_logit_conf": np.broadcast_to(((lc * placed).sum(1) / np.maximum(placed.sum(1), 1))[:, None], c.shape),
    }
    if want & {"log_disagree", "no_2d", "player_log_disagree"}:
        f.update(_disagreement_features(fitted, pose2d, cameras, boxes, c.shape))
    if want & {"view_frac", "score_2d"}:
        f.update(_view_features(pose2d, P))
    if "log_shift" in want:
        shift = np.linalg.norm(fitted - raw, axis=-1)
        f["log_shift"] = np.where(np.isfinite(shift), np.log(np.where(np.isfinite(shift), shift, 0.0) + 0.005), 0.0)
    if want & {"bone_dev", "player_bone_dev"}:
        f.update(_bone_features(raw, fitted, c.shape))
    if "log_points" in want:
        f["log_points"] = _points_near(fitted, points) if points is not None else np.zeros(c.shape)
    if want & {"rel_height", "reach", "pose_spread"}:
        f.update(_body_features(fitted, boxes, c.shape))
    if want & set(TRACK_FEATURES):
        tr = frame_evidence(raw, fitted) if track is None else np.asarray(track, np.float64)
        f["track_bone_dev"] = np.broadcast_to(tr[:, :1], c.shape)
        f["track_log_shift"] = np.broadcast_to(tr[:, 1:2], c.shape)
    if "flag_dev" in want:
        dv = np.zeros(P) if dev is None else np.clip(np.nan_to_num(np.asarray(dev, np.float64), nan=0.0), 0.0, 1.5)
        f["flag_dev"] = np.broadcast_to(dv[:, None], c.shape)
    return np.stack([np.asarray(f[k], np.float64) for k in names], axis=-1)


@dataclass
class EvidenceCalibration:
    """The evidence stage: a logistic model over standardised ``evidence_features`` plus one offset per joint."""

    names: tuple[str, ...]  # the features, in order
    w: np.ndarray  # (F,) weights of the standardised features
    bias: np.ndarray  # (15,) per-joint offsets
    mu: np.ndarray  # (F,) feature means of the fitting data
    sd: np.ndarray  # (F,) their standard deviations (> 0)
    joint_scale: np.ndarray | None = None  # (15,) the optional per-joint map's slopes (> 0; None: no map)
    joint_shift: np.ndarray | None = None  # (15,) its offsets

    def base_logit(self, feats: np.ndarray) -> np.ndarray:
        """(P, 15) the logistic model's logit of (P, 15, F) features, before the per-joint map."""
        return ((np.asarray(feats, np.float64) - self.mu) / self.sd) @ self.w + self.bias

    def logit(self, feats: np.ndarray) -> np.ndarray:
        """(P, 15) the stage's output logit of (P, 15, F) features (the per-joint map applied, when it has one)."""
        z = self.base_logit(feats)
        if self.joint_scale is None:
            return z
        return z * self.joint_scale + (0.0 if self.joint_shift is None else self.joint_shift)

    def apply(self, conf: np.ndarray, feats: np.ndarray) -> np.ndarray:
        """(P, 15) confidences; a first-stage confidence of 0 (an unplaced joint) stays 0."""
        c = np.asarray(conf, np.float64)
        return np.where(c <= 0.0, 0.0, _sigmoid(self.logit(feats)))

    def features(
        self, conf, raw, fitted, pose2d, cameras, boxes, points=None, dev=None, track=None
    ) -> np.ndarray:
        """``evidence_features`` of this stage's names."""
        return evidence_features(conf, raw, fitted, pose2d, cameras, boxes, points, dev, track, self.names)

    @property
    def uses_track(self) -> bool:
        """Whether a track feature is among the names."""
        return any(n in TRACK_FEATURES for n in self.names)

    def to_json(self) -> dict:
        r = lambda a: [round(float(x), 6) for x in a]  # noqa: E731
        out = {
            "kind": "logistic-evidence",
            "features": list(self.names),
            "w": r(self.w),
            "bias": r(self.bias),
            "mu": r(self.mu),
            "sd": r(self.sd),
        }
        if self.joint_scale is not None:
            out["joint_scale"] = r(self.joint_scale)
            out["joint_shift"] = r(np.zeros(NUM_JOINTS) if self.joint_shift is None else self.joint_shift)
        return out

    @classmethod
    def from_json(cls, d: dict, path=None) -> EvidenceCalibration:
        where = path or "calibration"
        try:
            names = tuple(str(n) for n in d["features"])
            w, bias, mu, sd = (np.asarray(d[k], np.float64) for k in ("w", "bias", "mu", "sd"))
        except (KeyError, TypeError, ValueError) as exc:
            raise SensorFileError(
                where, f"'evidence' needs 'features', 'w', 'bias', 'mu', 'sd' ({exc})"
            ) from None
        unknown = [n for n in names if n not in FEATURES]
        if unknown:
            raise SensorFileError(
                where,
                f"'evidence.features' has unknown feature(s) {', '.join(unknown)}; known: "
                f"{', '.join(FEATURES)}",
            )
        F = len(names)
        if (
            w.shape != (F,)
            or mu.shape != (F,)
            or sd.shape != (F,)
            or bias.shape != (NUM_JOINTS,)
            or not all(np.isfinite(a).all() for a in (w, bias, mu, sd))
            or not (sd > 0).all()
        ):
            raise SensorFileError(
                where,
                f"'evidence': 'w', 'mu', 'sd' must be {F} finite numbers (one per feature, "
                f"'sd' > 0) and 'bias' {NUM_JOINTS}",
            )
        return cls(names, w, bias, mu, sd, *_joint_map_of(d, where))


def _joint_map_of(d: dict, where) -> tuple[np.ndarray | None, np.ndarray | None]:
    """The entry's optional ``joint_scale`` / ``joint_shift`` (both or neither; SensorFileError when bad)."""
    if "joint_scale" not in d and "joint_shift" not in d:
        return None, None
    try:
        scale, shift = (np.asarray(d[k], np.float64) for k in ("joint_scale", "joint_shift"))
    except (KeyError, TypeError, ValueError) as exc:
        raise SensorFileError(where, f"'evidence' needs both 'joint_scale' and 'joint_shift' or neither ({exc})") from None
    if (
        scale.shape != (NUM_JOINTS,)
        or shift.shape != (NUM_JOINTS,)
        or not (np.isfinite(scale).all() and np.isfinite(shift).all())
        or not (scale > 0).all()
    ):
        raise SensorFileError(
            where, f"'evidence': 'joint_scale' and 'joint_shift' must be {NUM_JOINTS} finite numbers each, every scale > 0"
        )
    return scale, shift
