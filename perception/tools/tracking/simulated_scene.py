"""Simulated tracking scenes: players on a court with noisy detections and simulated appearance features.

A stand-in for the full simulator in tests and quick evaluation: no images, just ground-truth boxes,
detections (GT plus centre noise, misses, false positives) and per-view appearance features (a team
vector shared by teammates plus a smaller individual part plus view noise, so teammates look alike).
Players wander (Ornstein-Uhlenbeck velocities, bounded speed) and some leave across an edge and come back
after a few seconds.

    scene = simulated_scene(SceneSpec(players=10, seconds=30, seed=1))
    for det, gt in scene: tracker.step(det)
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from perception.geometry.courts import Court, get_court
from perception.types import Detections, GroundTruth

__all__ = ["SceneSpec", "simulated_scene", "player_box"]

_SIZE = np.array([0.55, 0.45, 1.85])  # l, w, h of a player's box


@dataclass
class SceneSpec:
    """Parameters of a simulated scene."""

    players: int = 10
    seconds: float = 30.0
    seed: int = 0
    court: str = "basketball"
    rate_hz: float = 10.0
    speed_mps: float = 3.0  # typical running speed (OU velocity std)
    max_speed_mps: float = 7.5
    noise_m: float = 0.05  # detection centre noise std
    miss_rate: float = 0.03  # per player-frame
    false_positives: float = 0.05  # mean false detections per frame
    exits: int = 2  # players who leave across an edge and come back
    exit_away_s: float = 5.0
    views: int = 4
    view_valid: float = 0.7  # probability a view sees the player unhidden
    feature_dim: int = 32
    team_weight: float = 1.0  # size of the team part of a feature
    individual_weight: float = 0.6  # size of the individual part
    view_noise: float = 0.35  # per-view feature noise


def player_box(xy: np.ndarray, height: float = _SIZE[2], yaw: float = 0.0) -> np.ndarray:
    """A (7,) player box standing at ``xy``."""
    return np.array([xy[0], xy[1], height / 2, _SIZE[0], _SIZE[1], height, yaw])


def _trajectories(spec: SceneSpec, court: Court, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Positions (T, P, 2) and presence (T, P) of every player."""
    steps = int(round(spec.seconds * spec.rate_hz))
    dt = 1.0 / spec.rate_hz
    hl, hw = court.half_length - 0.5, court.half_width - 0.5
    xy = np.c_[rng.uniform(-hl, hl, spec.players), rng.uniform(-hw, hw, spec.players)]
    v = rng.normal(0, spec.speed_mps / 2, (spec.players, 2))
    pos = np.zeros((steps, spec.players, 2))
    present = np.ones((steps, spec.players), dtype=bool)
    theta = 0.7  # OU mean reversion, 1/s
    # exits: player, start step, edge
    plans = []
    for e in range(min(spec.exits, spec.players)):
        start = int(rng.uniform(0.15, 0.5) * steps)
        plans.append((e, start, int(rng.integers(0, 4))))
    for t in range(steps):
        v += -theta * v * dt + spec.speed_mps * np.sqrt(2 * theta * dt) * rng.normal(size=v.shape)
        sp = np.linalg.norm(v, axis=1, keepdims=True)
        v = np.where(sp > spec.max_speed_mps, v / sp * spec.max_speed_mps, v)
        for p, start, edge in plans:
            # walk out across the edge, stay away, come back in across the same edge
            away = int(spec.exit_away_s * spec.rate_hz)
            target = np.array([[-hl - 3, xy[p, 1]], [hl + 3, xy[p, 1]], [xy[p, 0], -hw - 3], [xy[p, 0], hw + 3]])[edge]
            if start <= t < start + away // 2:
                d = target - xy[p]
                v[p] = d / max(np.linalg.norm(d), 1e-9) * 4.0
            elif start + away // 2 <= t < start + away:
                inward = -np.array([[-1, 0], [1, 0], [0, -1], [0, 1]], dtype=float)[edge]
                v[p] = inward * 4.0 if t >= start + away - 10 else 0.0 * v[p]
        xy = xy + v * dt
        for p in range(spec.players):
            exiting = any(pp == p and start <= t < start + int(spec.exit_away_s * spec.rate_hz)
                          for pp, start, _ in plans)
            if not exiting:
                for k, lim in ((0, hl), (1, hw)):
                    if abs(xy[p, k]) > lim:
                        xy[p, k] = np.sign(xy[p, k]) * lim
                        v[p, k] = -v[p, k]
        pos[t] = xy
        present[t] = court.contains(xy, margin=1.0)
    return pos, present


def simulated_scene(spec: SceneSpec) -> list[tuple[Detections, GroundTruth]]:
    """Detections and ground truth of every frame of a simulated scene (see the module docstring)."""
    rng = np.random.default_rng(spec.seed)
    court = get_court(spec.court)
    pos, present = _trajectories(spec, court, rng)
    n_team = 2
    team_of = np.arange(spec.players) % n_team
    team_vec = rng.normal(size=(n_team, spec.feature_dim))
    team_vec /= np.linalg.norm(team_vec, axis=1, keepdims=True)
    ind = rng.normal(size=(spec.players, spec.feature_dim))
    ind /= np.linalg.norm(ind, axis=1, keepdims=True)
    identity = spec.team_weight * team_vec[team_of] + spec.individual_weight * ind
    heights = rng.uniform(1.7, 2.05, spec.players)
    out = []
    t0 = 1_700_000_000_000_000
    cams = tuple(f"cam{i}" for i in range(spec.views))
    for t in range(len(pos)):
        t_us = t0 + int(round(t * 1e6 / spec.rate_hz))
        ids = np.arange(spec.players, dtype=np.int64) + 1
        gt_boxes = np.stack([player_box(pos[t, p], heights[p]) for p in range(spec.players)])
        on = court.contains(pos[t])
        keep = present[t]
        gt = GroundTruth(t, t_us, ids[keep], gt_boxes[keep], np.zeros((int(keep.sum()), 15, 3)), on[keep],
                         teams=team_of[keep].astype(np.int64))
        seen = keep & (rng.random(spec.players) > spec.miss_rate)
        det = gt_boxes[seen].copy()
        det[:, :2] += rng.normal(0, spec.noise_m, (len(det), 2))
        det[:, 2] += rng.normal(0, spec.noise_m / 2, len(det))
        det[:, 6] = rng.uniform(-np.pi, np.pi, len(det))
        feats = identity[seen][:, None, :] + spec.view_noise * rng.normal(size=(len(det), spec.views,
                                                                                spec.feature_dim))
        valid = rng.random((len(det), spec.views)) < spec.view_valid
        n_fp = rng.poisson(spec.false_positives)
        if n_fp:
            fp = np.stack([player_box(np.array([rng.uniform(-court.half_length, court.half_length),
                                                rng.uniform(-court.half_width, court.half_width)]))
                           for _ in range(n_fp)])
            det = np.concatenate([det, fp])
            feats = np.concatenate([feats, rng.normal(size=(n_fp, spec.views, spec.feature_dim))])
            valid = np.concatenate([valid, rng.random((n_fp, spec.views)) < 0.3])
        scores = np.clip(rng.normal(0.8, 0.1, len(det)), 0.05, 1.0)
        out.append((Detections(t, t_us, det, scores, cams, None, valid, feats.astype(np.float32)), gt))
    return out
