"""Scripted tracking scenes: hand-made player paths run through the tracker (simulated detections).

A scene is a list of frames, each ``{player: (x, y)}`` (a player absent from a frame is not detected).
Each detection gets a player box with centre noise and one simulated appearance feature per view: a kit
vector shared by all players plus a smaller individual part plus view noise, so teammates look alike.
The tests of the tracker's id keeping (crossings, exits, re-entries, newcomers) are written with it::

    ident = teammate_features(3, seed=5)
    out, tracker = run_scripted(ablation_config("full"), frames, ident, "basketball")
    first, last = first_last_ids(out, 0)  # the track ids player 0 had first and last
"""

from __future__ import annotations

import numpy as np

from perception.tools.tracking.simulated_scene import player_box
from perception.tracking.config import TrackingConfig
from perception.tracking.tracker import Tracker
from perception.types import Detections, TrackStatus

__all__ = ["teammate_features", "scripted_detections", "run_scripted", "first_last_ids"]

_T0_US = 1_700_000_000_000_000


def teammate_features(n: int, dim: int = 16, seed: int = 0) -> np.ndarray:
    """(n, dim) simulated appearance of n teammates: one shared unit kit vector plus 0.6 x a unit individual part."""
    rng = np.random.default_rng(seed)
    kit = rng.normal(size=dim)
    kit /= np.linalg.norm(kit)
    ind = rng.normal(size=(n, dim))
    ind /= np.linalg.norm(ind, axis=1, keepdims=True)
    return kit[None] + 0.6 * ind


def scripted_detections(frame: int, positions: dict, ident: np.ndarray, rng: np.random.Generator, views: int = 3,
                        noise: float = 0.03, rate_hz: float = 10.0) -> tuple[Detections, list]:
    """One frame's detections of the players in ``positions`` (player -> xy), in sorted player order.

    Returns:
        the Detections (every view valid, features ``ident[p]`` plus 0.1 noise per view) and the player of
        each detection.
    """
    ps = sorted(positions)
    dim = ident.shape[1]
    boxes = np.stack([player_box(np.asarray(positions[p]) + rng.normal(0, noise, 2)) for p in ps]).reshape(-1, 7)
    feats = np.stack([ident[p][None] + 0.1 * rng.normal(size=(views, dim)) for p in ps]).reshape(-1, views, dim)
    det = Detections(frame, _T0_US + int(frame * 1e6 / rate_hz), boxes, np.full(len(ps), 0.9),
                     tuple(f"c{i}" for i in range(views)), None, np.ones((len(ps), views), dtype=bool),
                     feats.astype(np.float32))
    return det, ps


def run_scripted(cfg: TrackingConfig, frames: list[dict], ident: np.ndarray, court: str = "basketball",
                 seed: int = 0, rate_hz: float = 10.0) -> tuple[list[dict], Tracker]:
    """Track a scripted scene.

    Returns:
        per frame ``{player: track_id}`` of the confirmed or regained tracks matched to a player's detection,
        and the tracker (for its regain events).
    """
    rng = np.random.default_rng(seed)
    tracker = Tracker(cfg, None, court)
    out = []
    for f, pos in enumerate(frames):
        det, ps = scripted_detections(f, pos, ident, rng, rate_hz=rate_hz)
        tracks = tracker.step(det)
        out.append({ps[t.detection_index]: t.track_id for t in tracks.tracks
                    if t.detection_index >= 0 and t.status in (TrackStatus.CONFIRMED, TrackStatus.REGAINED)})
    return out, tracker


def first_last_ids(out: list[dict], player) -> tuple[int, int]:
    """The first and the last track id ``player`` had in a ``run_scripted`` result."""
    ids = [m[player] for m in out if player in m]
    return ids[0], ids[-1]
