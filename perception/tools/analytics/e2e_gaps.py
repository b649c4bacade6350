"""What the stats do while a player is untracked: the gaps in an identity's samples, against the truth.

An identity's samples have gaps where no track held it (the person missed by detection or tracking, or
held by no track until the identity layer gave them back). The batch stats engine fills a gap up to its
``max_gap_s`` with a straight line between the two ends (``bridged``) and ends the trajectory at a longer
one (``dropped``: the distance run in it is not counted at all). ``gap_figures`` measures both per identity
and, from the simulator's truth, the distance the person really covered in those gaps, so that a row shows
how much of its distance is a straight line and what that line missed. It also counts, over all the gaps,
the seconds the truth had the person off the court (``off_court_s``: outside the playing area or not in the
truth at all), out of every sensor (``unseen_s``: no LiDAR point of theirs in any node and nothing of them
visible in any camera) and either (``hidden_s``): a miss there no identity fix can mend, only a longer or better bridge.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

__all__ = ["gap_figures"]


def _truth_tracks(gts: list, rate_hz: float) -> dict[int, tuple[np.ndarray, np.ndarray]]:
    """Person id -> (frames, (N, 2) positions) of the ground truth."""
    per: dict[int, list[tuple[int, float, float]]] = {}
    for k, gt in enumerate(gts):
        for p, b in zip(gt.player_ids, gt.boxes, strict=True):
            per.setdefault(int(p), []).append((k, float(b[0]), float(b[1])))
    return {p: (np.array([r[0] for r in v]), np.array([r[1:] for r in v])) for p, v in per.items()}


def _unobserved(gts: list) -> dict[int, dict[int, tuple[bool, bool]]]:
    """Person id -> frame -> (off the court, out of every sensor) by the truth (frames they are in it)."""
    out: dict[int, dict[int, tuple[bool, bool]]] = {}
    for k, gt in enumerate(gts):
        pids = np.asarray(gt.player_ids, np.int64)
        seen = np.zeros(len(pids), bool)
        for labels in (gt.point_labels or {}).values():
            seen |= np.isin(pids, np.asarray(labels))
        for vis in (gt.visibility or {}).values():
            seen |= np.asarray(vis, np.float64)[: len(pids)] > 0
        on = np.asarray(gt.on_court, bool) if gt.on_court is not None else np.ones(len(pids), bool)
        sensed = bool(gt.point_labels or gt.visibility)
        for j, p in enumerate(pids.tolist()):
            out.setdefault(p, {})[k] = (not bool(on[j]), sensed and not bool(seen[j]))
    return out


def _hidden_s(marks: dict[int, tuple[bool, bool]] | None, f0: int, f1: int, rate_hz: float) -> tuple[float, ...]:
    """(off the court, out of every sensor, either) seconds of the frames strictly between f0 and f1; a frame
    the person is missing from the truth counts as off the court."""
    if marks is None:
        return 0.0, 0.0, 0.0
    got = [marks.get(g, (True, False)) for g in range(f0 + 1, f1)]
    return tuple(sum(v) / rate_hz for v in ([m[0] for m in got], [m[1] for m in got], [any(m) for m in got]))


def _path_m(truth: tuple[np.ndarray, np.ndarray] | None, f0: int, f1: int) -> float:
    """The distance the person covered between frames f0 and f1 (truth frames inside, both ends included)."""
    if truth is None:
        return 0.0
    frames, xy = truth
    sel = (frames >= f0) & (frames <= f1)
    return float(np.linalg.norm(np.diff(xy[sel], axis=0), axis=1).sum()) if sel.sum() > 1 else 0.0


def gap_figures(samples: pd.DataFrame, gts: list, rate_hz: float, gap_s: float,
                person_of: dict[int, int]) -> dict[int, dict]:
    """identity -> {bridged_s, bridged_line_m, bridged_truth_m, dropped_s, dropped_truth_m, off_court_s,
    unseen_s, hidden_s (either)} over the identity's gaps (more than one frame between two samples; ``gap_s``: the longest
    bridged), the truth figures those of ``person_of[identity]``, the person the identity follows most."""
    truth = _truth_tracks(gts, rate_hz)
    hidden = _unobserved(gts)
    out: dict[int, dict] = {}
    for ident, g in samples.groupby("player_id"):
        f = np.round(g["t"].to_numpy() * rate_hz).astype(np.int64)
        order = np.argsort(f)
        f, xy = f[order], g[["x", "y"]].to_numpy()[order]
        fig = dict.fromkeys(("bridged_s", "bridged_line_m", "bridged_truth_m", "dropped_s", "dropped_truth_m",
                             "off_court_s", "unseen_s", "hidden_s"), 0.0)
        person = truth.get(person_of.get(int(ident), -1))
        marks = hidden.get(person_of.get(int(ident), -1))
        for k in np.flatnonzero(np.diff(f) > 1):
            span_s = (f[k + 1] - f[k]) / rate_hz
            off, unseen, either = _hidden_s(marks, int(f[k]), int(f[k + 1]), rate_hz)
            fig["off_court_s"] += off
            fig["unseen_s"] += unseen
            fig["hidden_s"] += either
            walked = _path_m(person, int(f[k]), int(f[k + 1]))
            if span_s <= gap_s + 1e-9:
                fig["bridged_s"] += span_s
                fig["bridged_line_m"] += float(np.linalg.norm(xy[k + 1] - xy[k]))
                fig["bridged_truth_m"] += walked
            else:
                fig["dropped_s"] += span_s
                fig["dropped_truth_m"] += walked
        out[int(ident)] = {k: round(v, 2) for k, v in fig.items()}
    return out
