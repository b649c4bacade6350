"""The tracker's phases, one function each, in the order ``Tracker.step`` runs them:

``predict`` -> ``association_pool`` / ``associate`` -> ``update`` -> ``follow`` -> ``mark_unmatched`` ->
(birth, ``perception.tracking.regain_phase.regain``) -> ``prune``.

Each takes the track records (``perception.tracking.lifecycle.TrackRecord``), the frame's inputs
(``FrameInput``) and the config, and changes the records in place or returns what it found; the state
changes go through ``TrackRecord.move`` (the life-cycle table).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import linear_sum_assignment

from perception.geometry.courts import EDGE_INWARD, Court
from perception.tracking.affinity import appearance_affinity, fuse, geometry_affinity
from perception.tracking.config import TrackingConfig
from perception.tracking.kalman import KalmanModel
from perception.tracking.lifecycle import AWAY, REPORTED, TRACKED, Life, TrackRecord
from perception.tracking.memory import FeatureBank
from perception.tracking.regain import exit_time, interpolate_gap

__all__ = ["FrameInput", "RECENT_MISSES", "TENTATIVE_MAX_MISSES", "predict", "association_pool", "associate",
           "update", "follow", "mark_unmatched", "prune", "stack_banks"]

RECENT_MISSES = 3  # frames a lost track still takes part in the ordinary association
TENTATIVE_MAX_MISSES = 1  # a tentative track dies after this many misses


@dataclass
class FrameInput:
    """One frame's inputs to the phases (detections already filtered to the kept ones)."""

    fid: int
    dt: float  # seconds since the previous frame
    model: KalmanModel  # the motion model for ``dt``
    boxes: np.ndarray  # (N, 7)
    scores: np.ndarray  # (N,)
    det_idx: np.ndarray  # (N,) index of each kept box in the frame's Detections
    feats: np.ndarray | None  # (N, C, D) unit features per view, or None
    fvalid: np.ndarray | None  # (N, C)


def predict(trks: list[TrackRecord], frame: FrameInput, c: TrackingConfig) -> None:
    """Advance every track's filter by ``dt``; a LEFT track (not followed) and a track unmatched for
    ``predict_lost_s`` stay where they are (velocity zeroed, covariance grown)."""
    if not trks:
        return
    Xp, Pp = frame.model.predict(np.array([t.x for t in trks]), np.array([t.P for t in trks]))
    for k, t in enumerate(trks):
        t.age += 1
        if t.state is Life.LEFT or t.misses * frame.dt >= c.predict_lost_s:
            t.x[3:] = 0.0
            t.P = Pp[k]
        else:
            t.x, t.P = Xp[k], Pp[k]
        t.det_index = -1


def association_pool(trks: list[TrackRecord], dt: float, c: TrackingConfig) -> list[int]:
    """Indices of the tracks the ordinary association may match: tentative / confirmed / regained ones, lost
    ones for ``RECENT_MISSES`` frames, followed ones for ``follow_lost_s``."""
    return [k for k, t in enumerate(trks) if t.state in TRACKED or
            (t.state is Life.LOST and t.misses <= RECENT_MISSES) or
            (t.state is Life.FOLLOWED and t.misses * dt <= c.follow_lost_s)]


def stack_banks(tracks: list[TrackRecord], fid: int, dim: int, c: TrackingConfig) -> tuple[np.ndarray, np.ndarray]:
    """The tracks' memory banks (T, K, D) and their valid slots (T, K) in frame ``fid``; a bank of another
    feature length counts as empty."""
    if all(t.bank.features.shape[1] == dim for t in tracks):
        return (np.array([t.bank.features for t in tracks]),
                np.array([t.bank.frames for t in tracks]) > fid - c.bank_frames)
    banks = np.zeros((len(tracks), c.bank_size, dim), dtype=np.float32)
    valid = np.zeros((len(tracks), c.bank_size), dtype=bool)
    for i, t in enumerate(tracks):
        if t.bank.features.shape[1] == dim:
            banks[i] = t.bank.features
            valid[i] = t.bank.valid(fid)
    return banks, valid


def associate(trks: list[TrackRecord], pool: list[int], frame: FrameInput, c: TrackingConfig) -> list[tuple[int, int]]:
    """Match detections to the pool: ``S = alpha S_ge + (1 - alpha) S_ap`` inside the BEV gate, Hungarian
    assignment, pairs below ``match_threshold`` rejected.

    Returns:
        (detection row, track index) pairs.
    """
    boxes, feats = frame.boxes, frame.feats
    if not pool or not len(boxes):
        return []
    pboxes = np.concatenate([np.array([trks[k].x[:3] for k in pool]), np.array([trks[k].size for k in pool])],
                            axis=1)
    gate = np.array([c.gate_m + c.gate_growth_mps * trks[k].misses * frame.dt for k in pool])
    s_ge = geometry_affinity(boxes, pboxes, gate)
    s_ap = s_ge
    if feats is not None and c.affinity != "3d":
        banks, bvalid = stack_banks([trks[k] for k in pool], frame.fid, feats.shape[-1], c)
        s_ap = appearance_affinity(feats, frame.fvalid, banks, bvalid, c.top_k, np.maximum(s_ge, 0.0),
                                   pairs=s_ge >= 0, floor=c.appearance_floor)
    s = fuse(s_ge, s_ap, c.alpha, c.affinity)
    # geometry (or, appearance-only, the appearance score) decides which pairs may match; the fused score
    # ranks them, so an uninformative appearance never vetoes a plausible match
    ok = (s >= c.match_threshold) if c.affinity == "2d" else (s_ge >= c.match_threshold)
    cost = np.where(ok & (s_ge >= 0), 1.0 - s, 1e6)
    rows, cols = linear_sum_assignment(cost)
    return [(r, pool[q]) for r, q in zip(rows, cols, strict=True) if cost[r, q] < 1e5]


def _crowded(trks: list[TrackRecord], boxes: np.ndarray, matches: list[tuple[int, int]], pool: list[int],
             hold_m: float) -> set[int]:
    """Matched detections too near another player to vouch for their track's appearance: within ``hold_m``
    (BEV) of another detection or of another associated track's prediction. Their features are not added
    to the memory bank."""
    rows = np.array([r for r, _ in matches])
    own = np.array([k for _, k in matches])
    xy = boxes[:, :2]
    d = np.hypot(xy[rows, None, 0] - xy[None, :, 0], xy[rows, None, 1] - xy[None, :, 1])  # (M, N)
    d[np.arange(len(rows)), rows] = np.inf
    near = (d < hold_m).any(axis=1)
    others = np.array([k for k in pool if trks[k].state is not Life.TENTATIVE])
    if len(others):
        txy = np.array([trks[k].x[:2] for k in others])
        dt = np.hypot(xy[rows, None, 0] - txy[None, :, 0], xy[rows, None, 1] - txy[None, :, 1])  # (M, T)
        near |= ((dt < hold_m) & (others[None, :] != own[:, None])).any(axis=1)
    return set(rows[near].tolist())


def _smoothed_sizes(sizes: np.ndarray, boxes: np.ndarray) -> np.ndarray:
    """Tracks' sizes (M, 4: l, w, h, yaw) moved 30 % toward their matched boxes (M, 7); the yaw the short way
    round modulo a half turn (a box is symmetric under it)."""
    yaw = sizes[:, 3] + 0.3 * ((boxes[:, 6] - sizes[:, 3] + np.pi / 2) % np.pi - np.pi / 2)
    return np.concatenate([0.7 * sizes[:, :3] + 0.3 * boxes[:, 3:6], yaw[:, None]], axis=1)


def _early_rows(early: list, box: np.ndarray, fid: int) -> np.ndarray:
    """Gap-fill rows (G, 8) of a track's tentative matches ``early`` [(frame, box)] and the frames missed
    between them and up to its confirming match ``box`` in frame ``fid``."""
    rows = []
    for k, (f, b) in enumerate(early):
        rows.append(np.concatenate([[float(f)], b]))
        nf, nb = early[k + 1] if k + 1 < len(early) else (fid, box)
        rows.extend(interpolate_gap(b, f, nb, nf))
    return np.array(rows).reshape(-1, 8)


def _absorb(t: TrackRecord, x: np.ndarray, P: np.ndarray, size: np.ndarray, box: np.ndarray, score: float,
            fid: int, det_index: int, feats: np.ndarray | None, c: TrackingConfig) -> None:
    """A matched detection's update of its track (``size``: the new smoothed size)."""
    t.x, t.P, t.size = x, P, size
    t.misses = 0
    t.last_box = box
    t.last_frame = fid
    t.hits += 1
    t.score = score
    t.det_index = det_index
    if t.state is not Life.TENTATIVE or t.hits >= c.birth_hits:
        t.move(Life.CONFIRMED)
    t.exit_edge = -1
    if feats is not None and len(feats):
        if t.bank.features.shape[1] != feats.shape[1]:
            t.bank = FeatureBank(c.bank_size, feats.shape[1], c.bank_frames)
        t.bank.add(feats, fid)
        mean = feats.astype(np.float64).mean(axis=0)
        norm = float(np.sqrt(mean.dot(mean)))  # np.linalg.norm's operations on a vector
        if norm > 1e-9:
            t.feature, t.feature_frame = (mean / norm).astype(np.float32), fid


def update(trks: list[TrackRecord], matches: list[tuple[int, int]], pool: list[int], frame: FrameInput,
           c: TrackingConfig) -> dict[int, np.ndarray]:
    """Update the matched tracks (filter, smoothed size, memory bank unless crowded) and confirm the ones
    with enough hits.

    Returns:
        gap fills: track id -> (G, 8) rows for the frames a reported track missed before this match (at most
        ``RECENT_MISSES``), or a just-confirmed track's tentative frames.
    """
    fills: dict[int, np.ndarray] = {}
    if not matches:
        return fills
    fid, feats = frame.fid, frame.feats
    mi = [k for _, k in matches]
    Xu, Pu = frame.model.update(np.array([trks[k].x for k in mi]), np.array([trks[k].P for k in mi]),
                                frame.boxes[[r for r, _ in matches], :3])
    crowded = _crowded(trks, frame.boxes, matches, pool, c.bank_hold_m) \
        if feats is not None and c.bank_hold_m > 0 else set()
    mboxes = frame.boxes[[r for r, _ in matches]]
    sizes = _smoothed_sizes(np.array([trks[k].size for k in mi]), mboxes)
    for i, (r, k) in enumerate(matches):
        t = trks[k]
        if t.misses > 0 and t.hits >= c.birth_hits and t.exit_edge < 0 and t.state is not Life.FOLLOWED:
            fills[t.track_id] = interpolate_gap(t.last_box, t.last_frame, mboxes[i], fid)  # seen again
        tentative = t.state is Life.TENTATIVE
        _absorb(t, Xu[i], Pu[i], sizes[i], mboxes[i], float(frame.scores[r]), fid, int(frame.det_idx[r]),
                None if feats is None or r in crowded else feats[r][frame.fvalid[r]], c)
        if tentative and t.early:
            if t.state is Life.CONFIRMED:  # confirmed now: its tentative frames are reported too
                fills[t.track_id] = _early_rows(t.early, mboxes[i], fid)
                t.early = []
            else:
                t.early.append((fid, mboxes[i]))
    return fills


def follow(trks: list[TrackRecord], band: np.ndarray, matched: set[int], frame: FrameInput, c: TrackingConfig,
           court: Court) -> set[int]:
    """Match unmatched confirmed (or just followed) tracks to the outer-band boxes (BEV distance to the
    prediction within ``follow_gate_m``, Hungarian) and update them as FOLLOWED off the court.

    Returns:
        the indices of the tracks that followed a band box this frame.
    """
    dt = frame.dt
    cand = [k for k, t in enumerate(trks) if k not in matched and (
            (t.state is Life.FOLLOWED and t.misses * dt <= c.follow_lost_s) or (t.misses <= RECENT_MISSES and (
                t.state in REPORTED or (t.state in AWAY and t.hits >= c.birth_hits))))]
    xy = np.array([trks[k].x[:2] for k in cand]).reshape(-1, 2)
    gate = np.array([c.follow_gate_m + c.gate_growth_mps * (trks[k].misses + 1) * dt for k in cand])
    pairs = _gated_pairs(cand, xy, gate, band)
    taken = {q for _, q in pairs}
    if c.refollow_s > 0 and len(taken) < len(band):
        again = _refollow_pairs(trks, band, matched | {k for k, _ in pairs}, taken, frame, c)
        for k, q in again:  # a fresh filter at the box: the frozen state's velocity says nothing of the way here
            x0, p0 = frame.model.initiate(band[q][None, :3])
            trks[k].x, trks[k].P = x0[0], p0[0]
        pairs += again
    if not pairs:
        return set()
    Xu, Pu = frame.model.update(np.array([trks[k].x for k, _ in pairs]), np.array([trks[k].P for k, _ in pairs]),
                                band[[q for _, q in pairs], :3])
    for (k, q), xu, pu in zip(pairs, Xu, Pu, strict=True):
        t, box = trks[k], band[q]
        t.x, t.P = xu, pu
        t.size = np.array([0.7 * t.size[0] + 0.3 * box[3], 0.7 * t.size[1] + 0.3 * box[4],
                           0.7 * t.size[2] + 0.3 * box[5], t.size[3]])  # the yaw kept
        t.misses = 0
        t.last_box = np.array(box, dtype=np.float64)
        t.last_frame = frame.fid
        t.det_index = -1
        t.move(Life.FOLLOWED)
        t.exit_edge = int(court.nearest_edge(box[None, :2])[0])
    return {k for k, _ in pairs}


def _gated_pairs(cand: list[int], xy: np.ndarray, gate: np.ndarray, band: np.ndarray,
                 skip: set[int] | None = None) -> list[tuple[int, int]]:
    """(track index, band row) pairs: Hungarian on the BEV distance from ``xy`` within each track's ``gate``
    (the band rows in ``skip`` are not offered)."""
    if not cand:
        return []
    d = np.hypot(xy[:, None, 0] - band[None, :, 0], xy[:, None, 1] - band[None, :, 1])
    if skip:
        d[:, sorted(skip)] = np.inf
    cost = np.where(d <= gate[:, None], d, 1e6)
    rows, cols = linear_sum_assignment(cost)
    return [(cand[r], q) for r, q in zip(rows, cols, strict=True) if cost[r, q] < 1e5]


def _refollow_pairs(trks: list[TrackRecord], band: np.ndarray, busy: set[int], taken: set[int],
                    frame: FrameInput, c: TrackingConfig) -> list[tuple[int, int]]:
    """The LEFT tracks (off the court at most ``refollow_s`` ago) each given a band box no other track took,
    within ``follow_gate_m + refollow_mps * seconds since the last match`` of the last matched box."""
    dt = frame.dt
    cand = [k for k, t in enumerate(trks) if k not in busy and t.state is Life.LEFT and t.exit_edge >= 0
            and t.hits >= c.birth_hits and (t.misses + 1) * dt <= c.refollow_s]
    xy = np.array([trks[k].last_box[:2] for k in cand]).reshape(-1, 2)
    gate = np.array([c.follow_gate_m + c.refollow_mps * (trks[k].misses + 1) * dt for k in cand])
    return _gated_pairs(cand, xy, gate, band, taken)


def _leaving(t: TrackRecord, court: Court, edge_margin_m: float) -> int:
    """The edge a just-lost track was seen leaving across, or -1."""
    d = court.edge_distances(t.last_box[:2])[0]
    edge = int(np.argmin(d))
    inside = float(d[edge])
    if inside < 0:
        return edge
    if inside <= edge_margin_m and float(-EDGE_INWARD[edge] @ t.x[3:5]) > 0.2:  # moving out
        return edge
    return -1


def _lose(t: TrackRecord, confirmed_xy: np.ndarray, frame: FrameInput, c: TrackingConfig, court: Court,
          edges: bool) -> None:
    """A reported track unmatched this frame: LOST, or LEFT when last seen leaving the field; its loss
    record (neighbours, velocity, the edge its velocity carries it across, with the edge rules)."""
    t.exit_edge = _leaving(t, court, c.edge_margin_m)
    t.move(Life.LEFT if t.exit_edge >= 0 else Life.LOST)
    t.loss.neighbours = confirmed_xy.copy()
    t.loss.velocity = t.x[3:5].copy()
    t.loss.due_frame = -1
    if edges and c.exit_horizon_s > 0 and t.exit_edge < 0:  # regain.py, "edge rules"
        t.loss.due_edge, eta = exit_time(court, t.last_box[:2], t.x[3:5], c.entry_inward_mps)
        if eta <= c.exit_horizon_s:
            t.loss.due_frame = frame.fid + int(np.ceil(eta / frame.dt))


def mark_unmatched(trks: list[TrackRecord], matched: set[int], frame: FrameInput, c: TrackingConfig,
                   court: Court, edges: bool) -> None:
    """Count a miss for every track not matched this frame; a followed one missing band boxes for
    ``follow_lost_s`` becomes LEFT, a reported one LOST / LEFT (``_lose``), and with the regain geometry a
    LOST one whose prediction (or velocity at the loss) carried it off the field LEFT across that edge."""
    dt = frame.dt
    confirmed_xy = np.array([trks[k].x[:2] for k in matched if trks[k].state in REPORTED]).reshape(-1, 2)
    for k, t in enumerate(trks):
        if k in matched:
            continue
        t.misses += 1
        if t.state is Life.FOLLOWED and t.misses * dt > c.follow_lost_s:
            t.move(Life.LEFT)  # no longer followed: waiting where it was last seen
        if t.state in REPORTED:
            _lose(t, confirmed_xy, frame, c, court, edges)
        elif t.state is Life.LOST and c.regain and c.regain_geometry and t.exit_edge < 0:
            if not court.contains(t.x[None, :2])[0] and t.misses * dt < c.predict_lost_s + dt:
                t.exit_edge = int(court.nearest_edge(t.x[None, :2])[0])
                t.move(Life.LEFT)
            elif 0 <= t.loss.due_frame <= frame.fid:
                t.exit_edge = t.loss.due_edge
                t.move(Life.LEFT)


def prune(trks: list[TrackRecord], dt: float, c: TrackingConfig) -> list[TrackRecord]:
    """The tracks kept: a tentative one dies after ``TENTATIVE_MAX_MISSES`` misses, a lost one after
    ``lost_max_s``, a left / followed one after ``left_max_s`` (without regain: after ``RECENT_MISSES``)."""
    alive = []
    for t in trks:
        if t.state is Life.TENTATIVE and t.misses > TENTATIVE_MAX_MISSES:
            t.move(Life.REMOVED)
            continue
        if t.state in AWAY:
            limit = (c.lost_max_s if t.state is Life.LOST else c.left_max_s) if c.regain else RECENT_MISSES * dt
            if t.misses * dt > limit:
                t.move(Life.REMOVED)
                continue
        alive.append(t)
    return alive
