"""The multi-player tracker: predict, associate, update, regain, birth, prune.

    tracker = Tracker(TrackingConfig(), rig, court)
    tracks = tracker.step(detections, frame)     # frame gives the images for appearance; None -> geometry only

Per frame:

1. **predict** every live track with its Kalman filter (``perception.tracking.kalman``); a lost track is
   extrapolated for at most ``predict_lost_s`` and then stays where it was;
2. **appearance**: detection features per valid view (given in ``Detections.features`` or computed from the
   frame's images by the encoder);
3. **associate** detections with tentative / confirmed / recently lost tracks: ``S = alpha S_ge +
   (1 - alpha) S_ap`` inside the BEV gate, Hungarian assignment (``scipy.optimize.linear_sum_assignment``),
   matches below ``match_threshold`` rejected;
4. **update** matched tracks (filter, box size, memory bank); a reported track matched again after missing
   1-3 frames, and a track confirmed in this frame, report the frames since their last match (or their
   tentative frames) as ``gap_fills`` (``fill_short_gaps``, ``fill_births``); **follow off the court**: a confirmed track
   left unmatched that is near one of the detector's outer-band boxes (``Detections.outside_boxes``,
   people just beyond the court margin) within ``follow_gate_m`` of its prediction is updated with it and
   becomes LEFT with ``time_since_update`` 0 (off the court, still followed; band boxes never start a
   track, so spectators never get an id); the other unmatched confirmed tracks become LOST, or LEFT when
   last seen leaving the field;
5. **regain** (``perception.tracking.regain``): unmatched detections and young tracks are scored against the
   lost / left tracks; above ``regain_threshold`` they take the old id and the in-field gap is interpolated;
6. **birth** new tentative tracks (confirmed after ``birth_hits`` matches), **prune** dead ones.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import linear_sum_assignment

from perception.errors import PipelineError
from perception.geometry.courts import EDGE_INWARD, Court, get_court
from perception.tracking.affinity import appearance_affinity, fuse, geometry_affinity
from perception.tracking.config import TrackingConfig
from perception.tracking.kalman import KalmanModel
from perception.tracking.memory import FeatureBank
from perception.tracking.regain import (
    LostInfo,
    edge_rules_active,
    exit_time,
    interpolate_gap,
    regain_costs,
    regain_scores,
    regain_thresholds,
)
from perception.types import Detections, Rig, SensorFrame, Track, Tracks, TrackStatus

__all__ = ["Tracker", "RegainEvent"]

_ALIVE = (TrackStatus.TENTATIVE, TrackStatus.CONFIRMED, TrackStatus.REGAINED)
_HELD = (TrackStatus.CONFIRMED, TrackStatus.REGAINED, TrackStatus.LOST, TrackStatus.LEFT)  # ids of people
_RECENT_MISSES = 3  # frames a lost track still takes part in the ordinary association


@dataclass
class RegainEvent:
    """One regain: which id came back, after how long, and how (for statistics and the wire)."""

    frame_id: int
    track_id: int
    lost_frames: int
    across_edge: int  # -1 = inside the field
    absorbed: int = -1  # id of the young track merged into it, -1 when an unmatched detection


@dataclass
class _Trk:
    track_id: int
    x: np.ndarray  # (n,) Kalman state
    P: np.ndarray  # (n, n)
    size: np.ndarray  # (4,) l, w, h, yaw (exponentially smoothed)
    bank: FeatureBank
    status: TrackStatus = TrackStatus.TENTATIVE
    hits: int = 1
    age: int = 0
    misses: int = 0  # frames since the last match
    score: float = 1.0
    last_box: np.ndarray = field(default_factory=lambda: np.zeros(7))  # last matched box
    last_frame: int = 0  # frame of the last match
    born_frame: int = 0
    exit_edge: int = -1
    neighbours: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    regained: bool = False  # ever regained or absorbed (not eligible as a "young" track)
    det_index: int = -1
    outside: bool = False  # followed off the court with the outer-band boxes (status LEFT)
    exit_due: int = -1  # edge rules: frame from which a lost track counts as left across ``due_edge``
    due_edge: int = -1
    loss_velocity: np.ndarray = field(default_factory=lambda: np.zeros(2))  # BEV velocity when it was lost
    early: list = field(default_factory=list)  # (frame, box) of its matches while tentative (fill_births)

    def box(self) -> np.ndarray:
        return np.array([self.x[0], self.x[1], self.x[2], *self.size])


def _widen(allowed: np.ndarray, cols: list[int], n: int) -> np.ndarray:
    """A (U, n) mask holding ``allowed`` (U, len(cols)) in the columns ``cols``, False elsewhere."""
    out = np.zeros((allowed.shape[0], n), dtype=bool)
    out[:, cols] = allowed
    return out


def _early_rows(early: list, box: np.ndarray, fid: int) -> np.ndarray:
    """Gap-fill rows (G, 8) of a track's tentative matches ``early`` [(frame, box)] and the frames missed
    between them and up to its confirming match ``box`` in frame ``fid``."""
    rows = []
    for k, (f, b) in enumerate(early):
        rows.append(np.concatenate([[float(f)], b]))
        nf, nb = early[k + 1] if k + 1 < len(early) else (fid, box)
        rows.extend(interpolate_gap(b, f, nb, nf))
    return np.array(rows).reshape(-1, 8)


def _smoothed_sizes(sizes: np.ndarray, boxes: np.ndarray) -> np.ndarray:
    """Tracks' sizes (M, 4: l, w, h, yaw) moved 30 % toward their matched boxes (M, 7); the yaw the short way
    round modulo a half turn (a box is symmetric under it)."""
    yaw = sizes[:, 3] + 0.3 * ((boxes[:, 6] - sizes[:, 3] + np.pi / 2) % np.pi - np.pi / 2)
    return np.concatenate([0.7 * sizes[:, :3] + 0.3 * boxes[:, 3:6], yaw[:, None]], axis=1)


class Tracker:
    """Multi-player 3D tracker with appearance and trajectory regain (see the module docstring).

    Args:
        config: the tracking section of the config.
        rig: the sensors (cameras for appearance; ``rate_hz`` for the default time step).
        court: the playing area (a Court or a court name).

    Raises:
        ConfigError: when ``config`` is invalid.
    """

    def __init__(self, config: TrackingConfig, rig: Rig | None, court: Court | str, device="cpu"):
        self.config = config.validate()
        self.device = device  # torch device of the re-id CNN encoder
        self.rig = rig
        self.court = get_court(court) if isinstance(court, str) else court
        self._edges = config.regain and config.regain_geometry and edge_rules_active(config.edge_rules, self.court)
        self._rate = float(rig.rate_hz) if rig is not None else 10.0
        self._models: dict[int, KalmanModel] = {}
        self._tracks: list[_Trk] = []
        self._next_id = 1
        self._last_t_us: int | None = None
        self._encoder = None
        self._feat_mean: np.ndarray | None = None  # running mean feature (appearance_center_rate)
        self.events: list[RegainEvent] = []  # all regains so far
        self.frames = 0

    # -- helpers ----------------------------------------------------------------------------------
    def _model(self, dt: float) -> KalmanModel:
        key = int(round(dt * 1e4))
        if key not in self._models:
            c = self.config
            self._models[key] = KalmanModel.build(c.motion, max(key, 1) / 1e4, c.process_noise,
                                                  c.measurement_noise_m)
        return self._models[key]

    def _get_encoder(self):
        if self._encoder is None:
            if self.config.encoder == "histogram":
                from perception.tracking.appearance import HistogramEncoder
                self._encoder = HistogramEncoder()
            elif self.config.encoder == "cnn":
                from perception.tracking.reid import CnnEncoder
                self._encoder = CnnEncoder.load(self.config.cnn_weights or None, device=self.device)
        return self._encoder

    def _features(self, det: Detections, frame: SensorFrame | None) -> tuple[np.ndarray | None, np.ndarray | None]:
        if self.config.affinity == "3d":
            return None, None
        if det.features is not None:
            f = np.asarray(det.features, dtype=np.float32)
            valid = (np.ones(f.shape[:2], dtype=bool) if det.valid2d is None
                     else np.asarray(det.valid2d, dtype=bool))
        elif frame is None or not frame.images or self.config.encoder == "none":
            return None, None
        else:
            from perception.tracking.appearance import detection_features
            f, valid = detection_features(det, frame, self._get_encoder())
        norm = np.linalg.norm(f, axis=2, keepdims=True)
        valid = valid & (norm[..., 0] > 1e-9)
        f = f / np.maximum(norm, 1e-9)
        rate = self.config.appearance_center_rate
        if rate > 0 and valid.any():
            # remove what everybody in view shares (court, light, the common parts of the kits): a running
            # mean of all valid features, then unit length again
            seen = f[valid].mean(axis=0)
            self._feat_mean = seen if self._feat_mean is None or self._feat_mean.shape != seen.shape \
                else (1 - rate) * self._feat_mean + rate * seen
            f = f - self._feat_mean
            norm = np.linalg.norm(f, axis=2, keepdims=True)
            f = f / np.maximum(norm, 1e-9)
        return f, valid

    def _new_track(self, box: np.ndarray, score: float, frame_id: int, model: KalmanModel,
                   feats: np.ndarray | None) -> _Trk:
        x, P = model.initiate(box[None, :3])
        dim = feats.shape[-1] if feats is not None else 1
        trk = _Trk(self._next_id, x[0], P[0], np.array(box[3:7], dtype=np.float64),
                   FeatureBank(self.config.bank_size, dim, self.config.bank_frames), score=score,
                   last_box=np.array(box, dtype=np.float64), last_frame=frame_id, born_frame=frame_id)
        if self.config.birth_hits <= 1:
            trk.status = TrackStatus.CONFIRMED
        elif self.config.fill_births:
            trk.early.append((frame_id, trk.last_box))
        self._next_id += 1
        if feats is not None and len(feats):
            trk.bank.add(feats, frame_id)
        return trk

    def _leaving(self, trk: _Trk) -> int:
        """The edge a just-lost track was seen leaving across, or -1."""
        c = self.config
        d = self.court.edge_distances(trk.last_box[:2])[0]
        edge = int(np.argmin(d))
        inside = float(d[edge])
        if inside < 0:
            return edge
        if inside <= c.edge_margin_m and float(-EDGE_INWARD[edge] @ trk.x[3:5]) > 0.2:  # moving out
            return edge
        return -1

    # -- the step -----------------------------------------------------------------------------------
    def step(self, detections: Detections, frame: SensorFrame | None = None) -> Tracks:
        """Track one frame.

        Args:
            detections: this frame's 3D boxes (optionally with per-view 2D boxes / features).
            frame: the sensor frame (images for appearance); None -> geometry only.

        Returns:
            Tracks: every live track (tentative, confirmed, regained, lost, left) after this frame, with
            ``gap_fills`` (boxes for earlier frames: a regain's in-field gap, a short miss, a new track's
            tentative frames) and ``merged`` (young id -> old id) set.

        Raises:
            PipelineError: when the boxes are malformed or time runs backwards.
        """
        c = self.config
        boxes = np.asarray(detections.boxes, dtype=np.float64)
        if boxes.ndim != 2 or (len(boxes) and boxes.shape[1] != 7) or not np.all(np.isfinite(boxes)):
            raise PipelineError("tracking", f"frame {detections.frame_id}: detection boxes must be finite (N, 7), "
                                f"got shape {boxes.shape}")
        t_us = int(detections.t_capture_us)
        if self._last_t_us is None:
            dt = 1.0 / self._rate
        else:
            dt = (t_us - self._last_t_us) * 1e-6
            if dt <= 0:
                raise PipelineError("tracking", f"frame {detections.frame_id}: capture time {t_us} µs is not after "
                                    f"the previous frame's {self._last_t_us} µs")
        self._last_t_us = t_us
        self.frames += 1
        fid = int(detections.frame_id)
        model = self._model(dt)
        keep = np.asarray(detections.scores, dtype=np.float64) >= c.min_score if len(boxes) else np.zeros(0, bool)
        det_idx = np.nonzero(keep)[0]
        boxes = boxes[det_idx]
        scores = np.asarray(detections.scores, dtype=np.float64)[det_idx] if len(det_idx) else np.zeros(0)
        feats, fvalid = self._features(detections, frame)
        if feats is not None:
            feats, fvalid = feats[det_idx], fvalid[det_idx]

        # 1. predict
        trks = self._tracks
        if trks:
            X = np.array([t.x for t in trks])
            P = np.array([t.P for t in trks])
            Xp, Pp = model.predict(X, P)
            for k, t in enumerate(trks):
                t.age += 1
                if (t.status == TrackStatus.LEFT and not t.outside) or t.misses * dt >= c.predict_lost_s:
                    t.x[3:] = 0.0  # stays where it was
                    t.P = Pp[k]
                else:
                    t.x, t.P = Xp[k], Pp[k]
                t.det_index = -1

        # 2.-3. associate with live and recently lost tracks
        pool = [k for k, t in enumerate(trks) if t.status in _ALIVE or
                (t.status == TrackStatus.LOST and t.misses <= _RECENT_MISSES) or
                (t.outside and t.misses * dt <= c.follow_lost_s)]
        n = len(boxes)
        matched_det = np.zeros(n, dtype=bool)
        matches: list[tuple[int, int]] = []
        if pool and n:
            pboxes = np.concatenate([np.array([trks[k].x[:3] for k in pool]), np.array([trks[k].size for k in pool])],
                                    axis=1)
            gate = np.array([c.gate_m + c.gate_growth_mps * trks[k].misses * dt for k in pool])
            s_ge = geometry_affinity(boxes, pboxes, gate)
            s_ap = s_ge
            if feats is not None and c.affinity != "3d":
                banks, bvalid = self._banks([trks[k] for k in pool], fid, feats.shape[-1])
                s_ap = appearance_affinity(feats, fvalid, banks, bvalid, c.top_k, np.maximum(s_ge, 0.0),
                                           pairs=s_ge >= 0, floor=c.appearance_floor)
            s = fuse(s_ge, s_ap, c.alpha, c.affinity)
            # geometry (or, appearance-only, the appearance score) decides which pairs may match; the fused
            # score ranks them, so an uninformative appearance never vetoes a plausible match
            ok = (s >= c.match_threshold) if c.affinity == "2d" else (s_ge >= c.match_threshold)
            cost = np.where(ok & (s_ge >= 0), 1.0 - s, 1e6)
            rows, cols = linear_sum_assignment(cost)
            for r, q in zip(rows, cols, strict=True):
                if cost[r, q] < 1e5:
                    matches.append((r, pool[q]))
                    matched_det[r] = True

        # 4. update matched
        gap_fills: dict[int, np.ndarray] = {}
        if matches:
            mi = [k for _, k in matches]
            X = np.array([trks[k].x for k in mi])
            P = np.array([trks[k].P for k in mi])
            Xu, Pu = model.update(X, P, boxes[[r for r, _ in matches], :3])
            crowded = self._crowded(boxes, matches, pool) if feats is not None and c.bank_hold_m > 0 else set()
            mrows = [r for r, _ in matches]
            mboxes = boxes[mrows]
            sizes = _smoothed_sizes(np.array([trks[k].size for k in mi]), mboxes)
            for i, (r, k) in enumerate(matches):
                t = trks[k]
                if (c.fill_short_gaps and t.misses > 0 and t.hits >= c.birth_hits and t.exit_edge < 0
                        and not t.outside):  # a reported track seen again: its missed frames interpolated
                    gap_fills[t.track_id] = interpolate_gap(t.last_box, t.last_frame, mboxes[i], fid)
                tentative = t.status == TrackStatus.TENTATIVE
                self._absorb_detection(trks[k], Xu[i], Pu[i], sizes[i], mboxes[i], float(scores[r]), fid,
                                       int(det_idx[r]), None if feats is None or r in crowded else feats[r][fvalid[r]])
                if tentative and t.early:
                    if t.status == TrackStatus.CONFIRMED:  # confirmed now: its tentative frames are reported too
                        gap_fills[t.track_id] = _early_rows(t.early, mboxes[i], fid)
                        t.early = []
                    else:
                        t.early.append((fid, mboxes[i]))
        matched_trk = {k for _, k in matches}
        band = detections.outside_boxes
        if c.follow_outside and band is not None and len(band):
            band = np.asarray(band, dtype=np.float64)
            if band.ndim != 2 or band.shape[1] != 7 or not np.all(np.isfinite(band)):
                raise PipelineError("tracking", f"frame {fid}: outside boxes must be finite (M, 7), "
                                    f"got shape {band.shape}")
            matched_trk |= self._follow_outside(band, matched_trk, model, fid, dt)
        confirmed_xy = np.array([trks[k].x[:2] for k in matched_trk
                                 if trks[k].status in (TrackStatus.CONFIRMED, TrackStatus.REGAINED)]).reshape(-1, 2)
        for k, t in enumerate(trks):
            if k in matched_trk:
                continue
            t.misses += 1
            if t.outside and t.misses * dt > c.follow_lost_s:
                t.outside = False  # no longer followed: an ordinary left track, waiting where it was last seen
            if t.status in (TrackStatus.CONFIRMED, TrackStatus.REGAINED):
                t.status = TrackStatus.LOST
                t.exit_edge = self._leaving(t)
                if t.exit_edge >= 0:
                    t.status = TrackStatus.LEFT
                t.neighbours = confirmed_xy.copy()
                t.loss_velocity = t.x[3:5].copy()
                t.exit_due = -1
                if self._edges and c.exit_horizon_s > 0 and t.exit_edge < 0:  # regain.py, "edge rules"
                    t.due_edge, eta = exit_time(self.court, t.last_box[:2], t.x[3:5], c.entry_inward_mps)
                    if eta <= c.exit_horizon_s:
                        t.exit_due = fid + int(np.ceil(eta / dt))
            elif t.status == TrackStatus.LOST and c.regain and c.regain_geometry and t.exit_edge < 0:
                # a lost track whose prediction carried it off the field has left across that edge
                if not self.court.contains(t.x[None, :2])[0] and t.misses * dt < c.predict_lost_s + dt:
                    t.exit_edge = int(self.court.nearest_edge(t.x[None, :2])[0])
                    t.status = TrackStatus.LEFT
                elif 0 <= t.exit_due <= fid:  # ... or whose velocity at the loss carried it across one by now
                    t.exit_edge, t.status = t.due_edge, TrackStatus.LEFT

        # 5. regain, 6. birth
        merged: dict[int, int] = {}
        unmatched = np.nonzero(~matched_det)[0]
        new_tracks: list[_Trk] = []
        for r in unmatched:
            new_tracks.append(self._new_track(boxes[r], float(scores[r]), fid, model,
                                              None if feats is None else feats[r][fvalid[r]]))
            new_tracks[-1].det_index = int(det_idx[r])
        self._tracks = trks = trks + new_tracks
        if c.regain:
            self._regain(fid, dt, feats is not None, gap_fills, merged)

        # prune
        alive = []
        for t in self._tracks:
            if t.status == TrackStatus.TENTATIVE and t.misses > c.tentative_max_misses:
                continue
            if t.status in (TrackStatus.LOST, TrackStatus.LEFT):
                limit = (c.left_max_s if t.status == TrackStatus.LEFT else c.lost_max_s) if c.regain \
                    else _RECENT_MISSES * dt
                if t.misses * dt > limit:
                    continue
            alive.append(t)
        self._tracks = alive
        out = []
        if alive:
            xs = np.array([t.x[:6] for t in alive])
            bx = np.concatenate([xs[:, :3], np.array([t.size for t in alive])], axis=1)
            out = [Track(t.track_id, bx[i], xs[i, 3:6], t.status, t.score, t.hits, t.age, t.misses, t.det_index)
                   for i, t in enumerate(alive)]
        return Tracks(fid, t_us, out, gap_fills, merged)

    def _crowded(self, boxes: np.ndarray, matches: list[tuple[int, int]], pool: list[int]) -> set[int]:
        """Matched detections too near another player to vouch for their track's appearance: within
        ``bank_hold_m`` (BEV) of another detection or of another associated track's prediction (a player
        hidden in, or merged into, this box). Their features are not added to the memory bank."""
        h = self.config.bank_hold_m
        rows = np.array([r for r, _ in matches])
        own = np.array([k for _, k in matches])
        xy = boxes[:, :2]
        d = np.hypot(xy[rows, None, 0] - xy[None, :, 0], xy[rows, None, 1] - xy[None, :, 1])  # (M, N)
        d[np.arange(len(rows)), rows] = np.inf
        near = (d < h).any(axis=1)
        others = np.array([k for k in pool if self._tracks[k].status != TrackStatus.TENTATIVE])
        if len(others):
            txy = np.array([self._tracks[k].x[:2] for k in others])
            dt = np.hypot(xy[rows, None, 0] - txy[None, :, 0], xy[rows, None, 1] - txy[None, :, 1])  # (M, T)
            near |= ((dt < h) & (others[None, :] != own[:, None])).any(axis=1)
        return set(rows[near].tolist())

    @staticmethod
    def _take_box(t: _Trk, x: np.ndarray, P: np.ndarray, box: np.ndarray, fid: int) -> None:
        """An outer-band box's update of a followed track: filter state, smoothed size (yaw kept), last box."""
        t.x, t.P = x, P
        t.size = np.array([0.7 * t.size[0] + 0.3 * box[3], 0.7 * t.size[1] + 0.3 * box[4],
                           0.7 * t.size[2] + 0.3 * box[5], t.size[3]])
        t.misses = 0
        t.last_box = np.array(box, dtype=np.float64)
        t.last_frame = fid

    def _absorb_detection(self, t: _Trk, x: np.ndarray, P: np.ndarray, size: np.ndarray, box: np.ndarray,
                          score: float, fid: int, det_index: int, feats: np.ndarray | None) -> None:
        """A matched detection's update of its track (``size``: the new smoothed size, ``_smoothed_sizes``)."""
        t.x, t.P, t.size = x, P, size
        t.misses = 0
        t.last_box = box
        t.last_frame = fid
        t.hits += 1
        t.score = score
        t.det_index = det_index
        if t.status == TrackStatus.TENTATIVE and t.hits >= self.config.birth_hits:
            t.status = TrackStatus.CONFIRMED
        elif t.status in (TrackStatus.LOST, TrackStatus.LEFT, TrackStatus.REGAINED):
            t.status = TrackStatus.CONFIRMED
        t.exit_edge = -1
        t.outside = False
        if feats is not None and len(feats):
            if t.bank.features.shape[1] != feats.shape[1]:
                t.bank = FeatureBank(self.config.bank_size, feats.shape[1], self.config.bank_frames)
            t.bank.add(feats, fid)

    def _follow_outside(self, band: np.ndarray, matched: set[int], model: KalmanModel, fid: int,
                        dt: float) -> set[int]:
        """Match unmatched confirmed (or just followed) tracks to the outer-band boxes (BEV distance to the
        prediction within ``follow_gate_m``, Hungarian) and update them as followed off the court.

        Returns:
            the indices (into the track list) of the tracks that followed a band box this frame.
        """
        c = self.config
        trks = self._tracks
        cand = [k for k, t in enumerate(trks) if k not in matched and (
                (t.outside and t.misses * dt <= c.follow_lost_s) or (t.misses <= _RECENT_MISSES and (
                    t.status in (TrackStatus.CONFIRMED, TrackStatus.REGAINED) or
                    (t.status in (TrackStatus.LOST, TrackStatus.LEFT) and t.hits >= c.birth_hits))))]
        if not cand:
            return set()
        xy = np.array([trks[k].x[:2] for k in cand])
        d = np.hypot(xy[:, None, 0] - band[None, :, 0], xy[:, None, 1] - band[None, :, 1])
        gate = np.array([c.follow_gate_m + c.gate_growth_mps * (trks[k].misses + 1) * dt for k in cand])
        cost = np.where(d <= gate[:, None], d, 1e6)
        rows, cols = linear_sum_assignment(cost)
        pairs = [(cand[r], q) for r, q in zip(rows, cols, strict=True) if cost[r, q] < 1e5]
        if not pairs:
            return set()
        X = np.array([trks[k].x for k, _ in pairs])
        P = np.array([trks[k].P for k, _ in pairs])
        Xu, Pu = model.update(X, P, band[[q for _, q in pairs], :3])
        done = set()
        for (k, q), xu, pu in zip(pairs, Xu, Pu, strict=True):
            t = trks[k]
            box = band[q]
            self._take_box(t, xu, pu, box, fid)
            t.det_index = -1
            t.status = TrackStatus.LEFT
            t.outside = True
            t.exit_edge = int(self.court.nearest_edge(box[None, :2])[0])
            done.add(k)
        return done

    def _banks(self, tracks: list[_Trk], fid: int, dim: int) -> tuple[np.ndarray, np.ndarray]:
        k = self.config.bank_size
        if all(t.bank.features.shape[1] == dim for t in tracks):
            return (np.array([t.bank.features for t in tracks]),
                    np.array([t.bank.frames for t in tracks]) > fid - self.config.bank_frames)
        banks = np.zeros((len(tracks), k, dim), dtype=np.float32)
        valid = np.zeros((len(tracks), k), dtype=bool)
        for i, t in enumerate(tracks):
            if t.bank.features.shape[1] == dim:
                banks[i] = t.bank.features
                valid[i] = t.bank.valid(fid)
        return banks, valid

    def _regain_appearance(self, young: list[_Trk], lost: list[_Trk], fid: int, allowed: np.ndarray) -> np.ndarray:
        """Appearance affinity (Y, L) of young vs lost tracks for the ``allowed`` pairs (NaN elsewhere): the
        young track's recent features play the role of the detection's views; a lost track's bank has no age
        limit for regain (every filled slot counts)."""
        c = self.config
        out = np.full(allowed.shape, np.nan)
        rows, cols = np.nonzero(allowed.any(axis=1))[0], np.nonzero(allowed.any(axis=0))[0]
        if len(rows) == 0:
            return out
        yt, lt = [young[i] for i in rows], [lost[j] for j in cols]
        dim = max(t.bank.features.shape[1] for t in yt)
        yb, yv = self._banks(yt, fid, dim)
        lb = np.array([t.bank.features if t.bank.features.shape[1] == dim else np.zeros((c.bank_size, dim), np.float32)
                       for t in lt])
        lv = np.array([t.bank.filled() if t.bank.features.shape[1] == dim else np.zeros(c.bank_size, bool)
                       for t in lt])
        sub = allowed[rows][:, cols]
        out[rows[:, None], cols[None, :]] = appearance_affinity(yb, yv, lb, lv, c.top_k, np.full(sub.shape, np.nan),
                                                                pairs=sub, floor=c.appearance_floor)
        return out

    def _regain(self, fid: int, dt: float, have_feats: bool, gap_fills: dict, merged: dict) -> None:
        """Score young tracks (seen this frame, born within the last second) against lost / left ones."""
        c = self.config
        trks = self._tracks
        lost, young = [], []
        young_frames = 1.0 / dt
        for t in trks:
            if t.misses > 0:
                if t.status == TrackStatus.LOST or t.status == TrackStatus.LEFT:
                    lost.append(t)
            elif not t.regained and fid - t.born_frame <= young_frames and t.status in _ALIVE:
                young.append(t)
        if not lost or not young:
            return
        ybox = np.array([t.last_box for t in young])
        edges = self._edges  # regain.py, "edge rules"
        app: np.ndarray | Callable[[np.ndarray], np.ndarray] = np.full((len(young), len(lost)), np.nan)
        if have_feats and c.affinity != "3d":
            def _app(allowed: np.ndarray) -> np.ndarray:
                return self._regain_appearance(young, lost, fid, allowed)

            app = _app
        at_pred = edges and c.regain_at_prediction
        recent = c.recent_exit_s if edges else -1.0  # edge rules: just left, still scored like lost inside
        infos, moved = [], []  # moved: the recently left ones at where they went on moving instead
        lim = np.array([self.court.half_length, self.court.half_width]) + c.edge_margin_m
        for t in lost:
            lost_s = (fid - t.last_frame) * dt
            box, edge = t.box() if at_pred and t.exit_edge < 0 else t.last_box, t.exit_edge
            if not c.regain_geometry:
                edge = -1
            elif edge >= 0 and lost_s <= recent:
                edge = -1
                ahead = t.last_box.copy()
                ahead[:2] = np.clip(ahead[:2] + t.loss_velocity * lost_s, -lim, lim)  # at most edge_margin_m out
                moved.append((len(infos), LostInfo(ahead, lost_s, edge, t.neighbours)))
            infos.append(LostInfo(box, lost_s, edge, t.neighbours))
        young_ids = {id(t) for t in young}
        active_xy = np.array([t.x[:2] for t in trks if t.misses == 0 and t.status in
                              (TrackStatus.CONFIRMED, TrackStatus.REGAINED) and id(t) not in young_ids]).reshape(-1, 2)
        kw = dict(alpha=c.alpha if c.affinity != "2d" else 0.0,
                  geometry=c.regain_geometry, radius_m=c.regain_radius_m,
                  growth_mps=c.regain_radius_growth_mps, radius_max_m=c.regain_radius_max_m,
                  entry_margin_m=c.entry_margin_m, exit_radius_m=c.exit_radius_m,
                  exit_growth_mps=c.exit_radius_growth_mps, count_radius_m=c.count_radius_m,
                  **(dict(entry_far_m=c.entry_far_m, entry_inward_mps=c.entry_inward_mps, entry_back_s=c.entry_back_s,
                          det_velocity=np.array([t.x[3:5] for t in young])) if edges else {}))
        s = regain_scores(ybox, app, infos, active_xy, self.court, **kw)
        if moved:  # a recently left track: the better of its exit point and where it went on moving
            cols = [j for j, _ in moved]
            if callable(app):
                def sub(allowed: np.ndarray, full=app) -> np.ndarray:
                    return full(_widen(allowed, cols, len(lost)))[:, cols]
            else:
                sub = app[:, cols]
            s[:, cols] = np.maximum(s[:, cols], regain_scores(ybox, sub, [lt for _, lt in moved], active_xy,
                                                              self.court, **kw))
        thr = regain_thresholds(infos, c.wide_regain_threshold if edges else c.regain_threshold,
                                c.edge_regain_threshold if edges else None)
        if c.roster_size > 0 and sum(t.status in _HELD and id(t) not in young_ids for t in trks) >= c.roster_size:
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
            cost[near & (np.array([t.hits for t in young]) < c.duplicate_hits)] = 1e6
        rows, cols = linear_sum_assignment(cost)
        drop: set[int] = set()
        for r, q in zip(rows, cols, strict=True):
            if cost[r, q] >= 1e5:
                continue
            y, old = young[r], lost[q]
            lost_frames = fid - old.last_frame
            if old.exit_edge < 0 and c.interpolate_gaps and 1 < lost_frames and lost_frames * dt <= c.interpolate_max_s:
                gap_fills[old.track_id] = interpolate_gap(old.last_box, old.last_frame, y.last_box, fid)
            if y.hits > 1 or y.status != TrackStatus.TENTATIVE:
                merged[y.track_id] = old.track_id
            if y.track_id in gap_fills:  # its tentative frames (fill_births): the old id's, before any interpolation
                early = gap_fills.pop(y.track_id)
                gap_fills[old.track_id] = np.concatenate([early, gap_fills.get(old.track_id, np.zeros((0, 8)))])
            self.events.append(RegainEvent(fid, old.track_id, lost_frames, old.exit_edge,
                                           y.track_id if y.track_id in merged else -1))
            old.x, old.P, old.size = y.x.copy(), y.P.copy(), y.size.copy()
            if edges and c.regain_seed_velocity and y.hits < 3 and lost_frames * dt <= c.interpolate_max_s:
                old.x[3:5] = (y.last_box[:2] - old.last_box[:2]) / (lost_frames * dt)  # young: no velocity yet
            old.bank.merge(y.bank)
            old.hits += y.hits
            old.misses = 0
            old.score = y.score
            old.last_box, old.last_frame, old.det_index = y.last_box, fid, y.det_index
            old.status = TrackStatus.REGAINED
            old.exit_edge = -1
            old.regained = True
            drop.add(id(y))
        if drop:
            self._tracks = [t for t in self._tracks if id(t) not in drop]
