"""The tracker's regain phase: young tracks (seen this frame, born within the last second) take the ids of
lost / left / followed ones they score high enough against (``perception.tracking.regain`` scores them).

``regain`` finds the candidates (``_candidates``), scores them (``_scores``: at the exit point and, for a
track that left recently with the edge rules, where its velocity carried it), sets the thresholds
(``_costs``: per edge rule, the team sheet, the split-detection wait), assigns them (Hungarian) and hands each
pair to ``_take_over``, which moves the young track's state into the old record and reports the event.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from scipy.optimize import linear_sum_assignment

from perception.geometry.courts import Court
from perception.tracking.affinity import appearance_affinity
from perception.tracking.config import TrackingConfig
from perception.tracking.lifecycle import AWAY, HELD, REPORTED, TRACKED, Life, TrackRecord
from perception.tracking.phases import stack_banks
from perception.tracking.regain import (
    LostInfo,
    interpolate_gap,
    regain_costs,
    regain_scores,
    regain_thresholds,
)

__all__ = ["RegainEvent", "RegainContext", "regain"]


@dataclass
class RegainEvent:
    """One regain: which id came back, after how long, and how (for statistics and the wire)."""

    frame_id: int
    track_id: int
    lost_frames: int
    across_edge: int  # -1 = inside the field
    absorbed: int = -1  # id of the young track merged into it, -1 when an unmatched detection


@dataclass
class RegainContext:
    """What the regain phase needs of the frame and the tracker."""

    fid: int
    dt: float
    have_feats: bool
    config: TrackingConfig
    court: Court
    edges: bool  # the edge rules are on (regain.py)


def _appearance(young: list[TrackRecord], lost: list[TrackRecord], fid: int, allowed: np.ndarray,
                c: TrackingConfig) -> np.ndarray:
    """Appearance affinity (Y, L) of young vs lost tracks for the ``allowed`` pairs (NaN elsewhere): the
    young track's recent features play the role of the detection's views; a lost track's bank has no age
    limit for regain (every filled slot counts)."""
    out = np.full(allowed.shape, np.nan)
    rows, cols = np.nonzero(allowed.any(axis=1))[0], np.nonzero(allowed.any(axis=0))[0]
    if len(rows) == 0:
        return out
    yt, lt = [young[i] for i in rows], [lost[j] for j in cols]
    dim = max(t.bank.features.shape[1] for t in yt)
    yb, yv = stack_banks(yt, fid, dim, c)
    lb = np.array([t.bank.features if t.bank.features.shape[1] == dim else np.zeros((c.bank_size, dim), np.float32)
                   for t in lt])
    lv = np.array([t.bank.filled() if t.bank.features.shape[1] == dim else np.zeros(c.bank_size, bool)
                   for t in lt])
    sub = allowed[rows][:, cols]
    out[rows[:, None], cols[None, :]] = appearance_affinity(yb, yv, lb, lv, c.top_k, np.full(sub.shape, np.nan),
                                                            pairs=sub, floor=c.appearance_floor)
    return out


def _widen(allowed: np.ndarray, cols: list[int], n: int) -> np.ndarray:
    """A (U, n) mask holding ``allowed`` (U, len(cols)) in the columns ``cols``, False elsewhere."""
    out = np.zeros((allowed.shape[0], n), dtype=bool)
    out[:, cols] = allowed
    return out


def _candidates(trks: list[TrackRecord], ctx: RegainContext) -> tuple[list[TrackRecord], list[TrackRecord]]:
    """(lost, young): the unmatched tracks kept for a regain, and the tracks matched this frame, born within
    the last second and never regained."""
    lost, young = [], []
    young_frames = 1.0 / ctx.dt
    for t in trks:
        if t.misses > 0:
            if t.state in AWAY:
                lost.append(t)
        elif not t.regained and ctx.fid - t.born_frame <= young_frames and t.state in TRACKED:
            young.append(t)
    return lost, young


def _lost_infos(lost: list[TrackRecord], ctx: RegainContext) -> tuple[list[LostInfo], list[tuple[int, LostInfo]]]:
    """What the scores need of each lost track, and (edge rules) the recently left ones again at where they
    went on moving (column, info)."""
    c, court = ctx.config, ctx.court
    at_pred = ctx.edges and c.regain_at_prediction
    recent = c.recent_exit_s if ctx.edges else -1.0  # edge rules: just left, still scored like lost inside
    lim = np.array([court.half_length, court.half_width]) + c.edge_margin_m
    infos, moved = [], []
    for t in lost:
        lost_s = (ctx.fid - t.last_frame) * ctx.dt
        box, edge = t.box() if at_pred and t.exit_edge < 0 else t.last_box, t.exit_edge
        if not c.regain_geometry:
            edge = -1
        elif edge >= 0 and lost_s <= recent:
            edge = -1
            ahead = t.last_box.copy()
            ahead[:2] = np.clip(ahead[:2] + t.loss.velocity * lost_s, -lim, lim)  # at most edge_margin_m out
            moved.append((len(infos), LostInfo(ahead, lost_s, edge, t.loss.neighbours)))
        infos.append(LostInfo(box, lost_s, edge, t.loss.neighbours))
    return infos, moved


def _scores(young: list[TrackRecord], lost: list[TrackRecord], infos: list[LostInfo], moved: list,
            active_xy: np.ndarray, ctx: RegainContext) -> np.ndarray:
    """Regain scores (Y, L); a recently left track scores the better of its exit point and where it moved."""
    c = ctx.config
    ybox = np.array([t.last_box for t in young])
    app: np.ndarray | Callable[[np.ndarray], np.ndarray] = np.full((len(young), len(lost)), np.nan)
    if ctx.have_feats and c.affinity != "3d":
        def _app(allowed: np.ndarray) -> np.ndarray:
            return _appearance(young, lost, ctx.fid, allowed, c)

        app = _app
    kw = dict(alpha=c.alpha if c.affinity != "2d" else 0.0,
              geometry=c.regain_geometry, radius_m=c.regain_radius_m,
              growth_mps=c.regain_radius_growth_mps, radius_max_m=c.regain_radius_max_m,
              entry_margin_m=c.entry_margin_m, exit_radius_m=c.exit_radius_m,
              exit_growth_mps=c.exit_radius_growth_mps, count_radius_m=c.count_radius_m,
              **(dict(entry_far_m=c.entry_far_m, entry_inward_mps=c.entry_inward_mps, entry_back_s=c.entry_back_s,
                      det_velocity=np.array([t.x[3:5] for t in young])) if ctx.edges else {}))
    s = regain_scores(ybox, app, infos, active_xy, ctx.court, **kw)
    if moved:
        cols = [j for j, _ in moved]
        if callable(app):
            def sub(allowed: np.ndarray, full=app) -> np.ndarray:
                return full(_widen(allowed, cols, len(lost)))[:, cols]
        else:
            sub = app[:, cols]
        s[:, cols] = np.maximum(s[:, cols], regain_scores(ybox, sub, [lt for _, lt in moved], active_xy,
                                                          ctx.court, **kw))
    return s


def _costs(s: np.ndarray, young: list[TrackRecord], infos: list[LostInfo], active_xy: np.ndarray, held: int,
           ctx: RegainContext) -> np.ndarray:
    """Assignment costs (Y, L) of the scores under the thresholds: the edge rules', the team sheet's (once
    ``held`` ids fill it), and 1e6 for a young track with too few hits next to a tracked player."""
    c, edges = ctx.config, ctx.edges
    ybox = np.array([t.last_box for t in young])
    thr = regain_thresholds(infos, c.wide_regain_threshold if edges else c.regain_threshold,
                            c.edge_regain_threshold if edges else None)
    if c.roster_size > 0 and held >= c.roster_size:
        # every person on the team sheet has an id: a young track is one of them, most likely one lost or
        # gone out near it
        p = np.array([lt.box[:2] for lt in infos]).reshape(-1, 2)
        near = np.hypot(ybox[:, None, 0] - p[None, :, 0], ybox[:, None, 1] - p[None, :, 1]) <= c.roster_near_m
        thr = np.where(near, np.minimum(thr, c.roster_regain_threshold)[None, :], thr[None, :])
    cost = regain_costs(s, thr, ybox, infos, c.edge_rank_per_m if edges else 0.0)
    if c.duplicate_radius_m > 0 and c.duplicate_hits > 1 and len(active_xy):
        # a young track next to a player tracked in this frame may be a split detection of him: it waits
        near = np.hypot(ybox[:, None, 0] - active_xy[None, :, 0],
                        ybox[:, None, 1] - active_xy[None, :, 1]).min(axis=1) < c.duplicate_radius_m
        wait = (near & (np.array([t.hits for t in young]) < c.duplicate_hits))[:, None] & ~_hidden(ybox, infos, c)
        cost[wait] = 1e6
    return cost


def _hidden(ybox: np.ndarray, infos: list[LostInfo], c) -> np.ndarray:
    """(Y, L) True where a young track's box is within ``duplicate_lost_m`` of a lost track's last match,
    lost at most ``duplicate_lost_s`` ago: a player hidden beside another, not a split box (all False when off)."""
    if c.duplicate_lost_s <= 0 or not infos:
        return np.zeros((len(ybox), len(infos)), dtype=bool)
    p = np.array([lt.box[:2] for lt in infos]).reshape(-1, 2)
    recent = np.array([lt.lost_s for lt in infos]) <= c.duplicate_lost_s
    d = np.hypot(ybox[:, None, 0] - p[None, :, 0], ybox[:, None, 1] - p[None, :, 1])
    return (d <= c.duplicate_lost_m) & recent[None, :]


def _out_of_reach(young: list[TrackRecord], lost: list[TrackRecord], ctx: RegainContext) -> np.ndarray:
    """(Y, L) True where a young track is farther from a lost track's last match than a player can have run
    since (``regain_reach_mps`` x seconds since that match + ``regain_reach_margin_m``); all False when off."""
    c = ctx.config
    if c.regain_reach_mps <= 0:
        return np.zeros((len(young), len(lost)), dtype=bool)
    ybox = np.array([t.last_box[:2] for t in young]).reshape(-1, 2)
    lbox = np.array([t.last_box[:2] for t in lost]).reshape(-1, 2)
    lost_s = (ctx.fid - np.array([t.last_frame for t in lost])) * ctx.dt
    dist = np.hypot(ybox[:, None, 0] - lbox[None, :, 0], ybox[:, None, 1] - lbox[None, :, 1])
    return dist > c.regain_reach_mps * lost_s[None, :] + c.regain_reach_margin_m


def _take_over(old: TrackRecord, y: TrackRecord, ctx: RegainContext, gap_fills: dict, merged: dict) -> RegainEvent:
    """The old id takes the young track's state; its gap (in the field) and the young track's tentative
    frames become the old id's gap fills."""
    c, fid, dt = ctx.config, ctx.fid, ctx.dt
    lost_frames = fid - old.last_frame
    if old.exit_edge < 0 and 1 < lost_frames and lost_frames * dt <= c.interpolate_max_s:
        gap_fills[old.track_id] = interpolate_gap(old.last_box, old.last_frame, y.last_box, fid)
    if y.hits > 1 or y.state is not Life.TENTATIVE:
        merged[y.track_id] = old.track_id
    if y.track_id in gap_fills:  # its tentative frames: the old id's, before any interpolation
        early = gap_fills.pop(y.track_id)
        gap_fills[old.track_id] = np.concatenate([early, gap_fills.get(old.track_id, np.zeros((0, 8)))])
    event = RegainEvent(fid, old.track_id, lost_frames, old.exit_edge, y.track_id if y.track_id in merged else -1)
    old.x, old.P, old.size = y.x.copy(), y.P.copy(), y.size.copy()
    if ctx.edges and c.regain_seed_velocity and y.hits < 3 and lost_frames * dt <= c.interpolate_max_s:
        old.x[3:5] = (y.last_box[:2] - old.last_box[:2]) / (lost_frames * dt)  # young: no velocity yet
    old.bank.merge(y.bank)
    old.hits += y.hits
    old.misses = 0
    old.score = y.score
    old.last_box, old.last_frame, old.det_index = y.last_box, fid, y.det_index
    old.feature, old.feature_frame = y.feature, y.feature_frame
    old.move(Life.REGAINED)
    old.exit_edge = -1
    old.regained = True
    y.move(Life.REMOVED)
    return event


def regain(trks: list[TrackRecord], ctx: RegainContext, gap_fills: dict, merged: dict) -> tuple[list[TrackRecord],
                                                                                                  list[RegainEvent]]:
    """Young tracks take the ids of lost ones they score high enough against (module docstring).

    Args:
        trks: every track record (the absorbed young ones are left out of the returned list).
        ctx: the frame and the tracker's settings.
        gap_fills: this frame's gap fills (track id -> (G, 8)); regained gaps are added, a young track's moved.
        merged: this frame's merges (young id -> old id); filled.

    Returns:
        (the track records kept, the regain events of this frame).
    """
    lost, young = _candidates(trks, ctx)
    if not lost or not young:
        return trks, []
    infos, moved = _lost_infos(lost, ctx)
    young_ids = {id(t) for t in young}
    active_xy = np.array([t.x[:2] for t in trks if t.misses == 0 and t.state in REPORTED
                          and id(t) not in young_ids]).reshape(-1, 2)
    s = _scores(young, lost, infos, moved, active_xy, ctx)
    held = sum(t.state in HELD and id(t) not in young_ids for t in trks) if ctx.config.roster_size > 0 else 0
    cost = _costs(s, young, infos, active_xy, held, ctx)
    cost[_out_of_reach(young, lost, ctx)] = 1e6
    rows, cols = linear_sum_assignment(cost)
    events = [_take_over(lost[q], young[r], ctx, gap_fills, merged)
              for r, q in zip(rows, cols, strict=True) if cost[r, q] < 1e5]
    if not events:
        return trks, events
    return [t for t in trks if t.state is not Life.REMOVED], events
