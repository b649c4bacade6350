"""The tracking benchmark runner: sources -> detections (+ appearance) -> trackers -> metric rows.

Sources (``load_source``):

* a sequence directory (``perception.io.dataset.open_dataset``; needs ground truth);
* ``sim:RIG:PLAYERS:MOTION:SECONDS:SEED`` — the simulator in memory (``perception.sim.Simulator``), e.g.
  ``sim:basketball-4:10:procedural:30:1``;
* ``scene:PLAYERS:SECONDS:SEED[:COURT]`` — the simulated scene of ``perception.tools.tracking.simulated_scene``
  (detections and appearance features without images; no detector involved).

Detectors: ``gt`` (ground-truth boxes with ``gt_noise_m`` centre noise and ``gt_miss`` misses; per-view 2D
boxes and validity from the ground truth), ``geometric`` / ``bev`` (``perception.detection.make_detector``).
Appearance features are computed once per frame and shared by every ablation.
"""

from __future__ import annotations

import dataclasses
import hashlib
import pickle
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from perception.errors import DataSourceError
from perception.evaluation.hota import evaluate
from perception.evaluation.tracking import (
    OutputFrame,
    outputs_from_tracks,
    regain_statistics,
    tracking_sequence,
)
from perception.geometry.courts import get_court
from perception.tracking.config import TrackingConfig
from perception.tracking.tracker import Tracker
from perception.types import Detections, GroundTruth, Rig

__all__ = ["SequenceRun", "parse_sim_source", "load_source", "cached_source", "reencode", "make_encoder", "track_sequence", "score_rows", "gt_detections",
           "spectator_track_ids"]


@dataclass
class SequenceRun:
    """One sequence ready for tracking: per frame the detections (with features) and the ground truth."""

    name: str
    court: str
    rig: Rig | None
    detections: list[Detections] = field(default_factory=list)
    gts: list[GroundTruth] = field(default_factory=list)
    detect_ms: float = 0.0  # mean detector time per frame
    encode_ms: float = 0.0  # mean appearance time per frame (cropping + encoder)
    crop_ms: float = 0.0  # mean cropping time per frame
    encoder: str = "none"  # the encoder of the features in ``detections``
    crops: list[list[tuple[int, int, np.ndarray]]] = field(default_factory=list)  # per frame (det, view, crop)
    spectator_xy: np.ndarray | None = None  # (S, 2) where the simulator's spectators stand (they stand still)

    def roster_size(self) -> int:
        """People on the sequence's team sheet: every person of its ground truth (players and officials; the
        simulator's spectators are not in it)."""
        ids: set[int] = set()
        for gt in self.gts:
            ids.update(int(i) for i in np.asarray(gt.player_ids))
        return len(ids)


def gt_detections(gt: GroundTruth, rng: np.random.Generator, noise_m: float, miss: float,
                  min_visible: float = 0.5) -> Detections:
    """Detections made from ground truth: centre noise, random misses, per-view 2D boxes from the GT."""
    n = len(gt.player_ids)
    keep = rng.random(n) >= miss
    boxes = np.asarray(gt.boxes, dtype=np.float64)[keep].copy()
    boxes[:, :2] += rng.normal(0, noise_m, (len(boxes), 2))
    cams = tuple(sorted(gt.boxes2d))
    b2 = v2 = None
    if cams:
        b2 = np.stack([np.asarray(gt.boxes2d[c])[keep] for c in cams], axis=1)
        v2 = np.stack([np.asarray(gt.visibility.get(c, np.ones(n)))[keep] >= min_visible for c in cams], axis=1)
    return Detections(gt.frame_id, gt.t_capture_us, boxes, np.full(len(boxes), 0.9), cams, b2, v2)


def make_encoder(name: str):
    """An appearance encoder by name ("histogram", "cnn") or None for "none"."""
    if name == "histogram":
        from perception.tracking.appearance import HistogramEncoder

        return HistogramEncoder()
    if name == "cnn":
        from perception.tracking.reid import CnnEncoder

        return CnnEncoder.load(None)
    return None


def reencode(run: SequenceRun, encoder_name: str) -> SequenceRun:
    """Recompute every detection's features from the kept crops with another encoder."""
    from perception.tracking.appearance import encode_crops

    enc = make_encoder(encoder_name)
    t0 = time.perf_counter()
    dets = []
    for det, crops in zip(run.detections, run.crops, strict=True):
        if enc is None:
            dets.append(dataclasses.replace(det, features=None))
            continue
        views = det.valid2d.shape[1] if det.valid2d is not None else 0
        dets.append(dataclasses.replace(det, features=encode_crops(len(det), views, crops, enc)))
    out = dataclasses.replace(run, detections=dets, encoder=encoder_name)
    out.encode_ms = (time.perf_counter() - t0) / max(len(dets), 1) * 1e3 + run.crop_ms
    return out


def parse_sim_source(source: str) -> tuple[str, int, str, float, int]:
    """``sim:RIG:PLAYERS:MOTION:SECONDS:SEED`` -> (rig, players, motion, seconds, seed); the motion spec may
    hold colons itself (``hawkeye:<file>[:fit]``).

    Raises:
        DataSourceError: the spec is not of that form.
    """
    parts = source.split(":")[1:]
    try:
        rig_name, players, motion = parts[0], int(parts[1]), ":".join(parts[2:-2])
        seconds, sim_seed = float(parts[-2]), int(parts[-1])
        if not source.startswith("sim:") or not motion:
            raise ValueError(source)
    except (IndexError, ValueError):
        raise DataSourceError(source, "expected sim:RIG:PLAYERS:MOTION:SECONDS:SEED") from None
    return rig_name, players, motion, seconds, sim_seed


def _scene_run(source: str, limit: int | None) -> SequenceRun:
    """The simulated scene ``scene:PLAYERS:SECONDS:SEED[:COURT]`` as a run (features, no images).

    Raises:
        DataSourceError: the spec is not of that form.
    """
    from perception.tools.tracking.simulated_scene import SceneSpec, simulated_scene

    parts = source.split(":")[1:]
    try:
        spec = SceneSpec(players=int(parts[0]), seconds=float(parts[1]), seed=int(parts[2]),
                         court=parts[3] if len(parts) > 3 else ("basketball" if int(parts[0]) <= 12 else "football"))
    except (IndexError, ValueError):
        raise DataSourceError(source, "expected scene:PLAYERS:SECONDS:SEED[:COURT]") from None
    pairs = simulated_scene(spec)[:limit]
    return SequenceRun(source, spec.court, None, [d for d, _ in pairs], [g for _, g in pairs], encoder="simulated")


def _open_frames(source: str, encoder: str, image_scale: float, spectators: int):
    """(frames iterator of (SensorFrame, GroundTruth), rig, court name, spectator positions or None) of a
    ``sim:`` source or a sequence directory.

    Raises:
        DataSourceError: the simulator is missing or the source cannot be read.
    """
    if source.startswith("sim:"):
        try:
            from perception.sim import SimConfig, Simulator
        except ImportError as exc:
            raise DataSourceError(source, f"the simulator is not available: {exc}") from None
        rig_name, players, motion, seconds, sim_seed = parse_sim_source(source)
        sim = Simulator(SimConfig(rig=rig_name, players=players, seconds=seconds, seed=sim_seed, motion=motion,
                                  image_scale=image_scale, render_images=encoder != "none", pose2d=False,
                                  spectators=spectators))
        return sim.frames(), sim.rig, sim.court.name, np.asarray(sim.spectator_xy, dtype=np.float64).reshape(-1, 2)
    from perception.io.dataset import open_dataset

    ds = open_dataset(source)
    return ds.iter_frames(), ds.rig, ds.rig.court, None


def load_source(source: str, detector: str = "gt", encoder: str = "histogram", gt_noise_m: float = 0.05,
                gt_miss: float = 0.02, seed: int = 0, progress: Callable[[str], None] | None = None,
                limit: int | None = None, image_scale: float = 0.25, spectators: int = 0) -> SequenceRun:
    """Read / simulate one sequence, detect and encode appearance (``image_scale``: simulator images;
    ``spectators``: people the simulator stands outside the court margin, never players).

    Raises:
        DataSourceError: for an unknown or unreadable source or a sequence without ground truth.
    """
    rng = np.random.default_rng(seed)
    if source.startswith("scene:"):
        return _scene_run(source, limit)
    frames, rig, court_name, spectator_xy = _open_frames(source, encoder, image_scale, spectators)
    run = SequenceRun(source, court_name, rig, spectator_xy=spectator_xy)
    det_obj = None
    if detector != "gt":
        from perception.detection import detector as detmod

        det_obj = detmod.make_detector(detector, rig, court_name)
    enc = make_encoder(encoder)
    run.encoder = encoder
    t_det = t_enc = t_crop = 0.0
    for i, (frame, gt) in enumerate(frames):
        if limit is not None and i >= limit:
            break
        if gt is None:
            raise DataSourceError(source, f"frame {i} has no ground truth: tracking evaluation needs it")
        t0 = time.perf_counter()
        det = gt_detections(gt, rng, gt_noise_m, gt_miss) if det_obj is None else det_obj.step(frame)
        t1 = time.perf_counter()
        crops: list = []
        if frame.images:
            from perception.tracking.appearance import detection_crops, encode_crops

            cams, valid, crops = detection_crops(det, frame)
            crops = [(r, c, crop.copy()) for r, c, crop in crops]
            t_crop += time.perf_counter() - t1
            feats = encode_crops(len(det), len(cams), crops, enc) if enc is not None else None
            det = dataclasses.replace(det, camera_ids=cams, valid2d=valid, features=feats)
        t2 = time.perf_counter()
        t_det += t1 - t0
        t_enc += t2 - t1
        run.detections.append(det)
        run.gts.append(gt)
        run.crops.append(crops)
        if progress and (i + 1) % 50 == 0:
            progress(f"{source}: {i + 1} frames")
    n = max(len(run.gts), 1)
    run.detect_ms, run.encode_ms, run.crop_ms = t_det / n * 1e3, t_enc / n * 1e3, t_crop / n * 1e3
    return run


def cached_source(cache_dir: str | None, source: str, detector: str = "gt", encoder: str = "histogram",
                  gt_noise_m: float = 0.05, gt_miss: float = 0.02, seed: int = 0,
                  progress: Callable[[str], None] | None = None, limit: int | None = None,
                  image_scale: float = 0.25, spectators: int = 0) -> SequenceRun:
    """``load_source`` through an on-disk cache (a pickle per source and settings) when ``cache_dir`` is set."""
    if not cache_dir:
        return load_source(source, detector, encoder, gt_noise_m, gt_miss, seed, progress, limit, image_scale,
                           spectators)
    settings = (source, detector, gt_noise_m, gt_miss, seed, limit, image_scale) + ((spectators,) if spectators else ())
    key = hashlib.sha1(repr(settings).encode()).hexdigest()[:16]
    path = Path(cache_dir) / f"{key}.pkl"
    if path.exists():
        with open(path, "rb") as fh:
            run = pickle.load(fh)
        if progress:
            progress(f"{source}: {len(run.gts)} frames from the cache {path}")
        if run.encoder == encoder or not any(run.crops):
            return run
        return reencode(run, encoder)
    run = load_source(source, detector, encoder, gt_noise_m, gt_miss, seed, progress, limit, image_scale,
                      spectators)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".tmp")
    with open(tmp, "wb") as fh:
        pickle.dump(run, fh, protocol=pickle.HIGHEST_PROTOCOL)
    tmp.replace(path)
    return run


def track_sequence(run: SequenceRun, config: TrackingConfig) -> tuple[list[OutputFrame], float, Tracker]:
    """Run our tracker on a prepared sequence; returns the outputs, mean ms per step and the tracker."""
    tracker = Tracker(config, run.rig, get_court(run.court))
    tracks, total = [], 0.0
    for det in run.detections:
        t0 = time.perf_counter()
        tracks.append(tracker.step(det, None))
        total += time.perf_counter() - t0
    return outputs_from_tracks(tracks), total / max(len(run.detections), 1) * 1e3, tracker


def score_rows(runs: Sequence[SequenceRun], methods: dict[str, Callable[[SequenceRun], tuple[list[OutputFrame], float]]],
               progress: Callable[[str], None] | None = None) -> list[dict]:
    """One row per method over all runs: metrics (distance and 3D-IoU similarity), IDSW per 1,000
    player-frames, regain statistics and ms per frame."""
    rows = []
    for name, fn in methods.items():
        seq_d, seq_i, exits, kept, ms, frames, spectator_ids = [], [], 0, 0, 0.0, 0, 0
        for run in runs:
            outs, step_ms = fn(run)
            seq_d.append(tracking_sequence(run.name, run.gts, outs, "distance"))
            seq_i.append(tracking_sequence(run.name, run.gts, outs, "iou3d"))
            st = regain_statistics(run.gts, outs)
            spec = getattr(run, "spectator_xy", None)
            if spec is not None and len(spec):
                spectator_ids += spectator_track_ids(outs, spec)
            exits += st.exits
            kept += st.kept
            ms += step_ms * len(run.gts)
            frames += len(run.gts)
        d = evaluate(seq_d).combined
        i = evaluate(seq_i).combined
        row = {"method": name, **{k: round(v, 3) if isinstance(v, float) else v for k, v in d.items()}}
        row["HOTA_iou3d"] = round(i["HOTA"], 3)
        row["AssA_iou3d"] = round(i["AssA"], 3)
        row["IDSW_iou3d"] = i["IDSW"]
        row["IDSW_per_1000"] = round(1000.0 * d["IDSW"] / max(d["num_gt_dets"], 1), 3)
        row["exits"] = exits
        row["exits_kept"] = kept
        row["exits_kept_pct"] = round(100.0 * kept / exits, 1) if exits else None
        row["ms_per_frame"] = round(ms / max(frames, 1), 4)
        row["spectator_ids"] = spectator_ids
        rows.append(row)
        if progress:
            progress(f"{name}: HOTA {d['HOTA']:.1f} AssA {d['AssA']:.1f} IDSW {d['IDSW']}")
    return rows


def spectator_track_ids(outputs: Sequence[OutputFrame], spectator_xy: np.ndarray, radius_m: float = 0.5,
                        min_frames: int = 5) -> int:
    """How many reported track ids stood on a spectator (within ``radius_m`` of one) for at least
    ``min_frames`` frames: spectators must never get an id."""
    spec = np.asarray(spectator_xy, dtype=np.float64).reshape(-1, 2)
    counts: dict[int, int] = {}
    for out in outputs:
        if not len(out.ids) or not len(spec):
            continue
        d = np.hypot(out.boxes[:, None, 0] - spec[None, :, 0], out.boxes[:, None, 1] - spec[None, :, 1])
        for tid in out.ids[d.min(axis=1) <= radius_m]:
            counts[int(tid)] = counts.get(int(tid), 0) + 1
    return sum(1 for n in counts.values() if n >= min_frames)


def stderr_progress(msg: str) -> None:
    print(msg, file=sys.stderr, flush=True)
