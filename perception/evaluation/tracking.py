"""Tracking evaluation: our GroundTruth / Tracks frames -> TrackEval metrics, plus regain statistics.

Which players count: ground-truth players on the court are evaluated; players in the scene but off the
court (benches, run-off, an exit in progress) are *distractors*: a tracker box matched to one of them
(similarity >= 0.5, Hungarian) is removed from the frame instead of counting as a false positive, as
TrackEval's MOT17 preprocessing does for distractor classes. Tracker boxes are the confirmed / regained
tracks; gap fills and merges from regains are applied first (``apply_regain_fills``).

Similarities: ``"distance"`` = ``max(0, 1 - d / 1 m)`` of the BEV centre distance d (the default),
``"iou3d"`` = 3D IoU of the boxes (paper-compatible).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy.optimize import linear_sum_assignment

from perception.errors import PipelineError
from perception.evaluation.hota import SequenceData
from perception.geometry.boxes import iou3d_matrix
from perception.types import GroundTruth, Tracks, TrackStatus

__all__ = ["similarity_matrix", "OutputFrame", "outputs_from_tracks", "tracking_sequence", "RegainStats",
           "regain_statistics", "ExitRecord", "exit_records", "oracle_ids", "SIMILARITIES"]

SIMILARITIES = ("distance", "iou3d")


def similarity_matrix(gt_boxes: np.ndarray, trk_boxes: np.ndarray, kind: str = "distance") -> np.ndarray:
    """(G, T) similarity in [0, 1] of ground-truth and tracker boxes (N, 7).

    Raises:
        PipelineError: for an unknown similarity kind.
    """
    g = np.asarray(gt_boxes, dtype=np.float64).reshape(-1, 7)
    t = np.asarray(trk_boxes, dtype=np.float64).reshape(-1, 7)
    if kind == "distance":
        d = np.hypot(g[:, None, 0] - t[None, :, 0], g[:, None, 1] - t[None, :, 1])
        return np.maximum(0.0, 1.0 - d / 1.0)
    if kind == "iou3d":
        return iou3d_matrix(g, t)
    raise PipelineError("evaluation", f"unknown similarity '{kind}'; known: {', '.join(SIMILARITIES)}")


@dataclass
class OutputFrame:
    """A tracker's reported boxes in one frame."""

    frame_id: int
    ids: np.ndarray  # (T,) int64
    boxes: np.ndarray  # (T, 7)


def outputs_from_tracks(tracks: Sequence[Tracks]) -> list[OutputFrame]:
    """Reported (confirmed / regained) boxes per frame, with regain merges and gap fills applied to the
    earlier frames (a merged young id is renamed to the old id; interpolated boxes fill missing frames)."""
    frames: dict[int, dict[int, np.ndarray]] = {}
    order = []
    for tr in tracks:
        cur = {t.track_id: np.asarray(t.box, dtype=np.float64) for t in tr.tracks
               if t.status in (TrackStatus.CONFIRMED, TrackStatus.REGAINED)}
        frames[tr.frame_id] = cur
        order.append(tr.frame_id)
        for young, old in tr.merged.items():
            for f in frames.values():
                if young in f:
                    box = f.pop(young)
                    f.setdefault(old, box)
        for tid, rows in tr.gap_fills.items():
            for row in np.asarray(rows).reshape(-1, 8):
                f = frames.get(int(row[0]))
                if f is not None and tid not in f:
                    f[tid] = row[1:8].copy()
    out = []
    for fid in order:
        f = frames[fid]
        ids = np.array(sorted(f), dtype=np.int64)
        out.append(OutputFrame(fid, ids, np.array([f[i] for i in ids]).reshape(-1, 7)))
    return out


def _match(sim: np.ndarray, threshold: float = 0.5) -> list[tuple[int, int]]:
    if sim.size == 0:
        return []
    r, c = linear_sum_assignment(-sim)
    return [(i, j) for i, j in zip(r, c, strict=True) if sim[i, j] >= threshold]


def oracle_ids(gts: Sequence[GroundTruth], outputs: Sequence[OutputFrame], similarity: str = "distance") -> list[OutputFrame]:
    """The same boxes with every id replaced by the ground-truth person's it is assigned to in its frame (a
    Hungarian assignment on ``similarity`` > 0, i.e. within 1 m), and a box assigned to nobody given an id of
    its own for that frame: what a tracker with perfect association would score on these boxes. The
    difference to the real ids is the association still to be won; the rest is detection and localisation.
    """
    out, spare = [], 1 + max((int(np.max(g.player_ids)) for g in gts if len(g.player_ids)), default=0)
    for gt, frame in zip(gts, outputs, strict=True):
        ids = np.full(len(frame.ids), -1, dtype=np.int64)
        sim = similarity_matrix(np.asarray(gt.boxes, dtype=np.float64).reshape(-1, 7), frame.boxes, similarity)
        for i, j in _match(sim, threshold=1e-9):
            ids[j] = int(gt.player_ids[i])
        lone = np.nonzero(ids < 0)[0]
        ids[lone] = spare + np.arange(len(lone))
        spare += len(lone)
        out.append(OutputFrame(frame.frame_id, ids, frame.boxes.copy()))
    return out


def tracking_sequence(name: str, gts: Sequence[GroundTruth], outputs: Sequence[OutputFrame],
                      similarity: str = "distance") -> SequenceData:
    """A SequenceData for the metric classes (on-court players; off-court players are distractors).

    Raises:
        PipelineError: when the two lists have different lengths or frame ids.
    """
    if len(gts) != len(outputs):
        raise PipelineError("evaluation", f"sequence '{name}': {len(gts)} ground-truth frames but "
                            f"{len(outputs)} tracker frames")
    seq = SequenceData(name)
    for gt, out in zip(gts, outputs, strict=True):
        if gt.frame_id != out.frame_id:
            raise PipelineError("evaluation", f"sequence '{name}': frame ids differ ({gt.frame_id} vs {out.frame_id})")
        on = np.asarray(gt.on_court, dtype=bool)
        boxes = np.asarray(gt.boxes, dtype=np.float64).reshape(-1, 7)
        keep_t = np.ones(len(out.ids), dtype=bool)
        off = np.nonzero(~on)[0]
        if len(off) and len(out.ids):
            sim_all = similarity_matrix(boxes, out.boxes, similarity)
            # a tracker box belongs to a distractor when the joint assignment gives it to an off-court player
            for i, j in _match(sim_all):
                if not on[i]:
                    keep_t[j] = False
        g_boxes = boxes[on]
        t_boxes = out.boxes[keep_t]
        seq.append(np.asarray(gt.player_ids)[on], out.ids[keep_t], similarity_matrix(g_boxes, t_boxes, similarity))
    return seq


@dataclass
class RegainStats:
    """Court exits and re-entries of ground-truth players and how many kept their tracker id."""

    exits: int = 0  # a player left the court and came back (complete exit/re-entry pairs)
    kept: int = 0  # ... and the tracker id before the exit equals the id after the re-entry
    unmatched: int = 0  # pairs where the player was not tracked just before or after

    @property
    def kept_fraction(self) -> float:
        return self.kept / self.exits if self.exits else float("nan")


def _first_matched_return(flags: list[bool], assigned: list[dict[int, int]], p: int, t: int,
                          window: int) -> tuple[int | None, list[int]]:
    """From an exit at frame ``t``: the return frame and the ids of the first ``window`` matched on-court
    frames after it, skipping returns in which the player is never matched before leaving again.
    (None, []) when he never comes back, or comes back fewer than ``window`` frames before the sequence
    ends and is not matched in them (too late to judge); (back, []) when he comes back but is never
    matched again."""
    back = None
    while True:
        nxt = next((u for u in range(t, len(flags)) if flags[u]), None)
        if nxt is None:
            return back, []
        back, after, u = nxt, [], nxt
        while u < len(flags) and flags[u] and len(after) < window:
            if assigned[u].get(p) is not None:
                after.append(assigned[u][p])
            u += 1
        if not after and u >= len(flags) and u - back < window:
            return None, []  # back in the sequence's last frames, not yet matched: an exit it does not close
        if after or u >= len(flags) or flags[u]:
            return back, after
        t = u  # never matched in this stint, which ended with another exit: the excursion goes on


@dataclass
class ExitRecord:
    """One court exit and re-entry of a ground-truth player (``exit_records``)."""

    player: int
    exit_frame: int  # first frame off the court
    back_frame: int  # first frame back on it (of the return that closes the excursion)
    exit_xy: np.ndarray  # (2,) where he was in the last frame before the exit
    before: int | None  # the tracker id before the exit (None: not matched in that stint)
    after: int | None  # the tracker id after the re-entry (None: never matched again)

    @property
    def kept(self) -> bool:
        return self.before is not None and self.before == self.after


def _most_frequent(ids: list[int]) -> int | None:
    return max(set(ids), key=ids.count) if ids else None


def exit_records(gts: Sequence[GroundTruth], outputs: Sequence[OutputFrame], window: int = 20) -> list[ExitRecord]:
    """Every exit / re-entry of a ground-truth player and the tracker ids around it: the id matched
    (distance similarity >= 0.5) most often in his last 5 matched frames of the stint on court before the
    exit (however long before it; until session 8 only within ``window`` frames of it) and in the first
    ``window`` frames after the re-entry in which he is matched, on court, before the next exit. A player
    back on court but not yet detected is judged by the id the tracker gives once he is; a return during
    which he is never matched before he leaves again is no re-entry the tracker saw, so that excursion goes
    on to his next return (one exit, not two); a return in the sequence's last ``window`` frames without a
    match is left out (the sequence ends before it can be judged)."""
    assigned: list[dict[int, int]] = []
    on_court: list[dict[int, bool]] = []
    where: list[dict[int, np.ndarray]] = []
    for gt, out in zip(gts, outputs, strict=True):
        sim = similarity_matrix(gt.boxes, out.boxes, "distance")
        ids = np.asarray(gt.player_ids)
        assigned.append({int(ids[i]): int(out.ids[j]) for i, j in _match(sim)})
        on_court.append({int(p): bool(o) for p, o in zip(ids, gt.on_court, strict=True)})
        where.append({int(p): b[:2] for p, b in zip(ids, np.asarray(gt.boxes).reshape(-1, 7), strict=True)})
    records = []
    for p in sorted({p for f in on_court for p in f}):
        flags = [f.get(p, False) for f in on_court]
        t = 0
        while t < len(flags):
            if t > 0 and flags[t - 1] and not flags[t]:
                s = t - 1  # the stint on court that this exit ends began at frame s
                while s > 0 and flags[s - 1]:
                    s -= 1
                before = [b for b in (assigned[u].get(p) for u in range(s, t)) if b is not None][-5:]
                back, after = _first_matched_return(flags, assigned, p, t, window)
                if back is None:
                    break
                records.append(ExitRecord(p, t, back, where[t - 1][p], _most_frequent(before), _most_frequent(after)))
                t = back
            t += 1
    return records


def regain_statistics(gts: Sequence[GroundTruth], outputs: Sequence[OutputFrame], window: int = 20) -> RegainStats:
    """Exit / re-entry statistics over ``exit_records``: exits, how many kept their id, and how many had
    no matched id before or after (``unmatched``, not kept)."""
    stats = RegainStats()
    for r in exit_records(gts, outputs, window):
        stats.exits += 1
        if r.before is None or r.after is None:
            stats.unmatched += 1
        elif r.kept:
            stats.kept += 1
    return stats
