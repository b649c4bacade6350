"""Trajectory regain: scoring unmatched detections against lost tracks under geometry constraints.

A lost track is either

* **left** — last seen leaving the field across edge e (0 = -x end, 1 = +x end, 2 = -y side, 3 = +y side):
  only a detection entering across the same edge (within ``entry_margin_m`` of it, or outside beyond it)
  may take its id; score = appearance A;
* **lost inside the field** at position p, t seconds ago: only a detection within the local radius
  ``r(t) = min(r0 + growth * t, r_max)`` of p, and only while the number of players in that circle is
  consistent (the players tracked there now plus the detection are no more than the players there when it
  was lost, itself included); score = ``alpha * G + (1 - alpha) * A`` (G = DIoU with its last box).

A failed constraint scores -1. Without the geometry switch every pair scores ``alpha * G + (1 - alpha) * A``.
A falls back to G where appearance is undefined (no valid view or too few bank features).

**Edge rules for a rig that does not see its edges** (``TrackingConfig.edge_rules``: "auto" = on for the
courts in ``WIDE_COURTS``, the football pitch, off on basketball; "always" / "never" force it;
``edge_rules_active``). A player near the touchline of the 105 m pitch is detected in a fraction of his
frames, so the track is lost metres before the edge and the re-entry is first seen metres inside it. With
the rules on:

* a young track up to ``entry_far_m`` inside an edge (or ``entry_back_s`` times its inward speed, if more)
  whose velocity has a component of at least ``entry_inward_mps`` into the field from that edge also enters
  across it (same-edge and exit-radius rule);
* a track lost inside whose velocity would carry it across an edge within ``exit_horizon_s``
  (``exit_time``) counts as left across it once that time is up and it has not been seen again (tracker);
* a left track needs ``edge_regain_threshold``, an in-field one ``wide_regain_threshold``
  (``regain_thresholds``), and among left tracks a detection prefers the nearer exit point
  (``regain_costs``, ``edge_rank_per_m``);
* the tracker scores an in-field lost track at its filter prediction (``regain_at_prediction``) and gives a
  track regained from a young track with too few hits the gap's mean velocity (``regain_seed_velocity``);
* for ``recent_exit_s`` after its last match a track that left is scored like one lost inside (local
  radius, count check, ``alpha * G + (1 - alpha) * A``, the in-field threshold), the better of its exit point
  and where its velocity at the loss carried it (at most ``edge_margin_m`` off the field; tracker): a
  goalkeeper stepping over his goal line and straight back is the same player, even when his appearance
  score is low.

**The team sheet** (any court; ``TrackingConfig.roster_size`` > 0, tracker): once the tracker holds as many
ids as there are people on the sheet, a young track's threshold to a lost / left track last seen within
``roster_near_m`` of it is at most ``roster_regain_threshold`` (``regain_costs`` takes per-pair thresholds).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from perception.geometry.courts import EDGE_INWARD, Court
from perception.tracking.affinity import diou_pairs

__all__ = ["LostInfo", "edge_distance", "regain_scores", "regain_thresholds", "regain_costs", "edge_rules_active",
           "exit_time", "interpolate_gap", "WIDE_COURTS"]

# courts whose rigs see the edges poorly by default: the edge rules are on for them with edge_rules "auto"
WIDE_COURTS = ("football",)


@dataclass
class LostInfo:
    """What the regain module needs of one lost track."""

    box: np.ndarray  # (7,) last matched box
    lost_s: float  # seconds since the last match
    exit_edge: int  # -1 = lost inside the field, else the edge it left across
    neighbours: np.ndarray  # (Q, 2) BEV positions of the other confirmed tracks when it was lost


def edge_distance(court: Court, xy: np.ndarray, edge: int | np.ndarray) -> np.ndarray:
    """Signed distance (N,) from points (N, 2) to a court edge, positive inside the court."""
    d = court.edge_distances(xy)
    edge = np.broadcast_to(np.asarray(edge), (len(d),))
    return d[np.arange(len(xy)), edge]


def edge_rules_active(mode: str, court: Court) -> bool:
    """Whether the edge rules apply: ``mode`` "always", or "auto" on a court in ``WIDE_COURTS``."""
    return mode == "always" or (mode == "auto" and court.name in WIDE_COURTS)


def exit_time(court: Court, xy: np.ndarray, velocity: np.ndarray, min_speed_mps: float = 0.5) -> tuple[int, float]:
    """The edge a player at ``xy`` (inside) moving with ``velocity`` crosses first, and in how many seconds;
    (-1, inf) when he moves out across no edge at ``min_speed_mps`` or more."""
    d = court.edge_distances(xy)[0]
    out = -(EDGE_INWARD @ np.asarray(velocity, dtype=np.float64).reshape(2))  # outward speed per edge
    t = np.where(out >= min_speed_mps, np.maximum(d, 0.0) / np.maximum(out, 1e-9), np.inf)
    e = int(np.argmin(t))
    return (e, float(t[e])) if np.isfinite(t[e]) else (-1, float("inf"))


def regain_thresholds(lost: list[LostInfo], threshold: float, edge_threshold: float | None) -> np.ndarray:
    """(L,) score a detection must reach to take each lost track's id: ``edge_threshold`` for a track that
    left across an edge (when given), else ``threshold``."""
    edge = np.array([lt.exit_edge >= 0 for lt in lost], dtype=bool)
    if edge_threshold is None:
        return np.full(len(lost), float(threshold))
    return np.where(edge, float(edge_threshold), float(threshold))


def regain_costs(scores: np.ndarray, thresholds: np.ndarray, det_boxes: np.ndarray, lost: list[LostInfo],
                 edge_rank_per_m: float = 0.0) -> np.ndarray:
    """Assignment cost (U, L) of the regain scores: ``1 - score`` where the score reaches the lost track's
    threshold ((L,), or (U, L) per pair), 1e6 elsewhere. With ``edge_rank_per_m`` > 0 (edge rules) an
    across-edge pair costs this much more per metre (up to 20 m) between the detection and the track's exit point: the score decides whether
    a detection may take the id, the distance only which of several left tracks of about the same
    appearance it takes (a player comes back near where he left)."""
    thr = np.asarray(thresholds, dtype=np.float64)
    cost = np.where(scores >= (thr if thr.ndim == 2 else thr[None, :]), 1.0 - scores, 1e6)
    if edge_rank_per_m > 0 and cost.size:
        edge = np.array([lt.exit_edge >= 0 for lt in lost], dtype=bool)
        p = np.array([lt.box[:2] for lt in lost], dtype=np.float64).reshape(-1, 2)
        xy = np.asarray(det_boxes, dtype=np.float64)[:, :2]
        d = np.minimum(np.hypot(xy[:, None, 0] - p[None, :, 0], xy[:, None, 1] - p[None, :, 1]), 20.0)
        cost = np.where((cost < 1e5) & edge[None, :], cost + edge_rank_per_m * d, cost)
    return cost


def regain_scores(det_boxes: np.ndarray, appearance: np.ndarray | Callable[[np.ndarray], np.ndarray], lost: list[LostInfo], active_xy: np.ndarray,
                  court: Court, *, alpha: float, geometry: bool, radius_m: float, growth_mps: float,
                  radius_max_m: float, entry_margin_m: float, exit_radius_m: float = 0.0,
                  exit_growth_mps: float = 0.0, entry_far_m: float = 0.0, entry_inward_mps: float = 0.5,
                  entry_back_s: float = 0.0, det_velocity: np.ndarray | None = None,
                  count_radius_m: float = 0.0) -> np.ndarray:
    """Regain score (U, L) of unmatched detections vs lost tracks; -1 where a constraint fails.

    Args:
        det_boxes: (U, 7) unmatched detection boxes.
        appearance: (U, L) appearance affinity A (NaN = undefined: G is used), or a function of the (U, L)
            bool mask of the pairs the constraints allow returning that matrix (so a frame where no pair is
            allowed costs no appearance matching).
        lost: the L lost tracks.
        active_xy: (Q, 2) BEV positions of the currently confirmed (matched) tracks.
        court: the playing area.
        alpha: weight of the geometry term.
        geometry: apply the edge / radius / count constraints.
        radius_m, growth_mps, radius_max_m: the local radius r(t).
        entry_margin_m: how far inside an edge an entering detection may be.
        exit_radius_m: > 0 also lets a left track be regained by an entering detection across another edge
            within ``min(exit_radius_m + exit_growth_mps * t, max(radius_max_m, exit_radius_m))`` of its exit
            point, t = seconds since it left (0 = only the issue's same-edge rule).
        exit_growth_mps: growth of that radius per second out.
        entry_far_m: > entry_margin_m (edge rules): a detection up to this far inside edge e whose velocity
            has a component of at least ``entry_inward_mps`` into the field from e also enters across e.
        entry_inward_mps: see ``entry_far_m``.
        entry_back_s: > 0 (edge rules): the ``entry_far_m`` test also passes up to ``entry_back_s`` times the
            inward speed inside the edge (a fast runner first seen far inside crossed it that long ago).
        det_velocity: (U, 2) BEV velocities of the detections (their young tracks); needed for ``entry_far_m``.

    Returns:
        (U, L) float64.
    """
    u, n_lost = len(det_boxes), len(lost)
    out = np.full((u, n_lost), -1.0)
    if u == 0 or n_lost == 0:
        return out
    lost_boxes = np.array([lt.box for lt in lost], dtype=np.float64).reshape(n_lost, 7)
    allowed = np.ones((u, n_lost), dtype=bool)
    edge_only = np.zeros(n_lost, dtype=bool)
    if geometry:  # vectorised over detections x lost tracks (one frame may hold dozens of lost tracks)
        edge_only = np.array([lt.exit_edge >= 0 for lt in lost], dtype=bool)
        p = lost_boxes[:, :2]
        lost_s = np.array([lt.lost_s for lt in lost], dtype=np.float64)
        dist = np.hypot(det_boxes[:, None, 0] - p[None, :, 0], det_boxes[:, None, 1] - p[None, :, 1])  # (U, L)
        left_ok = in_ok = np.zeros((u, n_lost), dtype=bool)
        if edge_only.any():
            left_ok = _entering_ok(det_boxes[:, :2], lost, dist, lost_s, court, entry_margin_m, exit_radius_m,
                                   exit_growth_mps, radius_max_m, entry_far_m, entry_inward_mps, entry_back_s,
                                   det_velocity)
        if not edge_only.all():
            in_ok = _inside_ok(lost, p, dist, lost_s, active_xy, radius_m, growth_mps, radius_max_m, count_radius_m)
        allowed = np.where(edge_only[None, :], left_ok, in_ok)
    return _pair_scores(out, allowed, edge_only, det_boxes, lost_boxes, appearance, alpha)


def _pair_scores(out: np.ndarray, allowed: np.ndarray, edge_only: np.ndarray, det_boxes: np.ndarray,
                 lost_boxes: np.ndarray, appearance: np.ndarray | Callable[[np.ndarray], np.ndarray],
                 alpha: float) -> np.ndarray:
    """``out`` (U, L) with the ``allowed`` pairs scored: A for a track that left across an edge
    (``edge_only``), ``alpha * G + (1 - alpha) * A`` otherwise (A falls back to G where undefined)."""
    ii, jj = np.nonzero(allowed)
    if len(ii) == 0:
        return out
    if callable(appearance):  # computed only now, for the pairs the constraints allow
        appearance = appearance(allowed)
    a = appearance[ii, jj]
    need_g = ~edge_only[jj] | ~np.isfinite(a)  # an edge pair with an appearance score needs no G
    g = np.zeros(len(ii))
    if need_g.any():
        g[need_g] = diou_pairs(det_boxes[ii[need_g]], lost_boxes[jj[need_g]])
    a = np.where(np.isfinite(a), a, g)
    out[ii, jj] = np.where(edge_only[jj], a, alpha * g + (1.0 - alpha) * a)
    return out


def _entering_ok(det_xy: np.ndarray, lost: list[LostInfo], dist: np.ndarray, lost_s: np.ndarray, court: Court,
                 entry_margin_m: float, exit_radius_m: float, exit_growth_mps: float, radius_max_m: float,
                 entry_far_m: float, entry_inward_mps: float, entry_back_s: float,
                 det_velocity: np.ndarray | None) -> np.ndarray:
    """(U, L) bool for the tracks that left across edge e: the detection enters across e (within
    ``entry_margin_m`` of it, or, edge rules, further inside but moving into the field from it), or, with
    ``exit_radius_m``, across another edge near the exit point (see ``regain_scores``)."""
    u = len(det_xy)
    edge_d = court.edge_distances(det_xy)  # (U, 4)
    near_edge = np.argmin(edge_d, axis=1)
    exit_edge = np.array([lt.exit_edge for lt in lost], dtype=np.int64)
    e = np.where(exit_edge >= 0, exit_edge, 0)
    left_ok = (edge_d[:, e] <= entry_margin_m) & (near_edge[:, None] == e[None, :])
    entering = (edge_d <= entry_margin_m).any(axis=1)  # (U,) enters across some edge
    if entry_far_m > entry_margin_m and det_velocity is not None:
        inward = np.asarray(det_velocity, dtype=np.float64).reshape(u, 2) @ EDGE_INWARD.T  # (U, 4)
        reach = np.maximum(entry_far_m, inward * entry_back_s)  # (U, 4)
        far = (edge_d <= reach) & (inward >= entry_inward_mps)
        left_ok |= far[:, e]
        entering |= far.any(axis=1)
    if exit_radius_m > 0:
        r_exit = np.minimum(exit_radius_m + exit_growth_mps * lost_s, max(radius_max_m, exit_radius_m))
        left_ok |= (dist <= r_exit[None, :]) & entering[:, None]
    return left_ok


def _inside_ok(lost: list[LostInfo], p: np.ndarray, dist: np.ndarray, lost_s: np.ndarray, active_xy: np.ndarray,
               radius_m: float, growth_mps: float, radius_max_m: float, count_radius_m: float = 0.0) -> np.ndarray:
    """(U, L) bool: the detection is within the local radius r(t) of where the track was lost, and the
    player count in that circle is consistent (now, with the detection, no more than at the loss)."""
    r = np.minimum(radius_m + growth_mps * lost_s, radius_max_m)
    rc = np.minimum(r, count_radius_m) if count_radius_m > 0 else r  # the circle players are counted in
    n_lost = len(lost)
    q_max = max((len(lt.neighbours) for lt in lost), default=0)
    neigh = np.full((n_lost, max(q_max, 1), 2), np.inf)
    for j, lt in enumerate(lost):
        if len(lt.neighbours):
            neigh[j, :len(lt.neighbours)] = lt.neighbours
    before = 1 + np.sum(np.hypot(neigh[..., 0] - p[:, None, 0], neigh[..., 1] - p[:, None, 1]) <= rc[:, None],
                        axis=1)
    active_xy = np.asarray(active_xy, dtype=np.float64).reshape(-1, 2)
    now = 1 + np.sum(np.hypot(active_xy[:, None, 0] - p[None, :, 0], active_xy[:, None, 1] - p[None, :, 1])
                     <= rc[None, :], axis=0)
    return (dist <= r[None, :]) & (now <= before)[None, :]


def interpolate_gap(box0: np.ndarray, frame0: int, box1: np.ndarray, frame1: int) -> np.ndarray:
    """Linearly interpolated boxes for the frames strictly between frame0 and frame1, (G, 8):
    frame_id then the 7 box values (yaw interpolated the short way round)."""
    frames = np.arange(frame0 + 1, frame1)
    if len(frames) == 0:
        return np.zeros((0, 8))
    w = ((frames - frame0) / (frame1 - frame0))[:, None]
    b0, b1 = np.asarray(box0, dtype=np.float64), np.asarray(box1, dtype=np.float64)
    boxes = b0[None] * (1 - w) + b1[None] * w
    dyaw = (b1[6] - b0[6] + np.pi) % (2 * np.pi) - np.pi
    boxes[:, 6] = b0[6] + w[:, 0] * dyaw
    return np.concatenate([frames[:, None].astype(np.float64), boxes], axis=1)
