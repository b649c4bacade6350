"""The multi-player tracker: a short pipeline of named phases over the track records.

    tracker = Tracker(TrackingConfig(), rig, court)
    tracks = tracker.step(detections, frame)     # frame gives the images for appearance; None -> geometry only

Per frame (``perception.tracking.phases``; each phase is a function of its own):

1. **predict** every live track with its Kalman filter (``perception.tracking.kalman``); a lost track is
   extrapolated for at most ``predict_lost_s`` and then stays where it was;
2. **appearance**: detection features per valid view (given in ``Detections.features`` or computed from the
   frame's images by the encoder);
3. **associate** detections with tentative / confirmed / recently lost tracks: ``S = alpha S_ge +
   (1 - alpha) S_ap`` inside the BEV gate, Hungarian assignment (``scipy.optimize.linear_sum_assignment``),
   matches below ``match_threshold`` rejected;
4. **update** matched tracks (filter, box size, memory bank); a reported track matched again after missing
   1-3 frames, and a track confirmed in this frame, report the frames since their last match (or their
   tentative frames) as ``gap_fills``;
5. **follow off the court**: a confirmed track left unmatched that is near one of the detector's outer-band
   boxes (``Detections.outside_boxes``, people just beyond the court margin) within ``follow_gate_m`` of
   its prediction is updated with it and becomes FOLLOWED (LEFT on the wire, ``time_since_update`` 0; band
   boxes never start a track, so spectators never get an id);
6. **mark unmatched**: the other unmatched confirmed tracks become LOST, or LEFT when last seen leaving;
7. **birth** new tentative tracks (confirmed after ``birth_hits`` matches);
8. **regain** (``perception.tracking.regain_phase``): young tracks are scored against the lost / left /
   followed ones; above the threshold they take the old id and the in-field gap is interpolated;
9. **prune** dead ones.

The life cycle (tentative, confirmed, regained, lost, left, followed, removed) is the state machine of
``perception.tracking.lifecycle``.

**For an identity layer above the tracker ids** (the interface, nothing more): after each ``step``,
``Tracker.regained_from`` maps every id that a regain gave back in that frame to the young id it absorbed
(``-1`` when the young track was still tentative and never reported); ``Tracks.merged`` maps the reported
young ids to the old ones; ``Tracker.events`` holds every ``RegainEvent`` so far; ``Tracker.embeddings()``
gives each live track's appearance embedding (the unit mean of its memory bank, None before it holds a
feature).
"""

from __future__ import annotations

import numpy as np

from perception.errors import PipelineError
from perception.geometry.courts import Court, get_court
from perception.tracking import kernels, phases
from perception.tracking.config import TrackingConfig
from perception.tracking.kalman import KalmanModel
from perception.tracking.lifecycle import Life, TrackRecord
from perception.tracking.memory import FeatureBank
from perception.tracking.regain import edge_rules_active
from perception.tracking.regain_phase import RegainContext, RegainEvent, regain
from perception.types import Detections, Rig, SensorFrame, Track, Tracks

__all__ = ["Tracker", "RegainEvent"]


class Tracker:
    """Multi-player 3D tracker with appearance and trajectory regain (see the module docstring).

    Args:
        config: the tracking section of the config.
        rig: the sensors (cameras for appearance; ``rate_hz`` for the default time step).
        court: the playing area (a Court or a court name).

    Attributes:
        events: every regain so far (``RegainEvent``).
        regained_from: this frame's regains, old (given back) id -> the young id it absorbed, -1 when that
            young track was never reported (still tentative).

    Raises:
        ConfigError: when ``config`` is invalid.
    """

    def __init__(self, config: TrackingConfig, rig: Rig | None, court: Court | str, device="cpu"):
        kernels.warm_up()  # compiled now, not on the first frames of a stream
        self.config = config.validate()
        self.device = device  # torch device of the re-id CNN encoder
        self.rig = rig
        self.court = get_court(court) if isinstance(court, str) else court
        self._edges = config.regain and config.regain_geometry and edge_rules_active(config.edge_rules, self.court)
        self._rate = float(rig.rate_hz) if rig is not None else 10.0
        self._models: dict[int, KalmanModel] = {}
        self._tracks: list[TrackRecord] = []
        self._next_id = 1
        self._last_t_us: int | None = None
        self._encoder = None
        self.events: list[RegainEvent] = []
        self.regained_from: dict[int, int] = {}
        self.frames = 0
        if self.config.affinity != "3d" and self.config.encoder == "histogram":
            self._get_encoder().warm_up()  # its kernel too, not on the first frame with images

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
        """Unit features (N, C, D) per view of every detection and their validity (N, C), or (None, None)."""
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
        return f / np.maximum(norm, 1e-9), valid & (norm[..., 0] > 1e-9)

    def _frame_input(self, detections: Detections, frame: SensorFrame | None) -> phases.FrameInput:
        """Check the detections and the capture time; the phases' view of this frame.

        Raises:
            PipelineError: when the boxes are malformed or time runs backwards.
        """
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
        keep = np.asarray(detections.scores, dtype=np.float64) >= self.config.min_score if len(boxes) \
            else np.zeros(0, bool)
        det_idx = np.nonzero(keep)[0]
        scores = np.asarray(detections.scores, dtype=np.float64)[det_idx] if len(det_idx) else np.zeros(0)
        feats, fvalid = self._features(detections, frame)
        if feats is not None:
            feats, fvalid = feats[det_idx], fvalid[det_idx]
        return phases.FrameInput(int(detections.frame_id), dt, self._model(dt), boxes[det_idx], scores, det_idx,
                                 feats, fvalid)

    def _band(self, detections: Detections, fid: int) -> np.ndarray | None:
        """The outer-band boxes (M, 7) to follow players with, or None.

        Raises:
            PipelineError: when they are malformed.
        """
        band = detections.outside_boxes
        if not self.config.follow_outside or band is None or not len(band):
            return None
        band = np.asarray(band, dtype=np.float64)
        if band.ndim != 2 or band.shape[1] != 7 or not np.all(np.isfinite(band)):
            raise PipelineError("tracking", f"frame {fid}: outside boxes must be finite (M, 7), got shape {band.shape}")
        return band

    def _birth(self, frame: phases.FrameInput, matched_det: set[int]) -> list[TrackRecord]:
        """A new tentative track (confirmed at once when ``birth_hits`` is 1) per unmatched detection."""
        c, out = self.config, []
        for r in range(len(frame.boxes)):
            if r in matched_det:
                continue
            box, feats = frame.boxes[r], None if frame.feats is None else frame.feats[r][frame.fvalid[r]]
            x, P = frame.model.initiate(box[None, :3])
            dim = feats.shape[-1] if feats is not None else 1
            trk = TrackRecord(self._next_id, x[0], P[0], np.array(box[3:7], dtype=np.float64),
                              FeatureBank(c.bank_size, dim, c.bank_frames), score=float(frame.scores[r]),
                              last_box=np.array(box, dtype=np.float64), last_frame=frame.fid, born_frame=frame.fid)
            if c.birth_hits <= 1:
                trk.state = Life.CONFIRMED
            else:
                trk.early.append((frame.fid, trk.last_box))
            self._next_id += 1
            if feats is not None and len(feats):
                trk.bank.add(feats, frame.fid)
            trk.det_index = int(frame.det_idx[r])
            out.append(trk)
        return out

    def step(self, detections: Detections, frame: SensorFrame | None = None) -> Tracks:
        """Track one frame: the phases of the module docstring, in order.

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
        inp = self._frame_input(detections, frame)
        band = self._band(detections, inp.fid)
        self.frames += 1
        trks = self._tracks
        phases.predict(trks, inp, c)
        pool = phases.association_pool(trks, inp.dt, c)
        matches = phases.associate(trks, pool, inp, c)
        gap_fills = phases.update(trks, matches, pool, inp, c)
        matched = {k for _, k in matches}
        if band is not None:
            matched |= phases.follow(trks, band, matched, inp, c, self.court)
        phases.mark_unmatched(trks, matched, inp, c, self.court, self._edges)
        trks = trks + self._birth(inp, {r for r, _ in matches})
        merged: dict[int, int] = {}
        events: list[RegainEvent] = []
        if c.regain:
            ctx = RegainContext(inp.fid, inp.dt, inp.feats is not None, c, self.court, self._edges)
            trks, events = regain(trks, ctx, gap_fills, merged)
        self.events.extend(events)
        self.regained_from = {e.track_id: e.absorbed for e in events}
        self._tracks = phases.prune(trks, inp.dt, c)
        feats = {t.track_id: t.feature for t in self._tracks if t.feature_frame == inp.fid and t.feature is not None}
        return Tracks(inp.fid, int(detections.t_capture_us), self._report(inp.fid), gap_fills, merged, feats)

    def _report(self, fid: int) -> list[Track]:
        """The live tracks of frame ``fid`` (the centre: ``tracking.report_detection_weight``)."""
        alive = self._tracks
        if not alive:
            return []
        xs = np.array([t.x[:6] for t in alive])
        centre = xs[:, :3].copy()
        w = self.config.report_detection_weight
        if w > 0:  # a track matched this frame reports its centre moved toward the matched box's
            now = np.array([t.misses == 0 and t.last_frame == fid for t in alive])
            if now.any():
                seen = np.array([t.last_box[:3] for t in alive])
                centre[now] += w * (seen[now] - centre[now])
        bx = np.concatenate([centre, np.array([t.size for t in alive])], axis=1)
        return [Track(t.track_id, bx[i], xs[i, 3:6], t.state.status, t.score, t.hits, t.age, t.misses, t.det_index)
                for i, t in enumerate(alive)]

    def embeddings(self) -> dict[int, np.ndarray | None]:
        """Each live track's appearance embedding: the unit mean of the features in its memory bank (every
        filled slot, however old), or None while it holds none."""
        out: dict[int, np.ndarray | None] = {}
        for t in self._tracks:
            filled = t.bank.filled()
            if not filled.any():
                out[t.track_id] = None
                continue
            mean = t.bank.features[filled].astype(np.float64).mean(axis=0)
            norm = float(np.linalg.norm(mean))
            out[t.track_id] = mean / norm if norm > 1e-9 else None
        return out
