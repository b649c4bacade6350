"""Which estimate each player gets, from the evidence it has this frame (``Pose.state``).

A player is *seen in the images* when its associated 2D poses have at least ``pose.min_2d_joints``
detected joints over all views, and *has points* when its crop holds at least ``pose.min_points`` LiDAR
points. The main estimator's input mode (the checkpoint's ``NetConfig.mode``; ``None`` for triangulation)
then picks a route per player:

| main mode | images + points | images only | points only | neither |
|---|---|---|---|---|
| both | main → ESTIMATED | triangulation → IMAGES_ONLY | points model → POINTS_ONLY | NOT_ESTIMATED |
| heatmaps | main → IMAGES_ONLY | main → IMAGES_ONLY | points model → POINTS_ONLY | NOT_ESTIMATED |
| points | main → POINTS_ONLY | triangulation → IMAGES_ONLY | main → POINTS_ONLY | NOT_ESTIMATED |
| triangulation | triangulation → ESTIMATED | triangulation → ESTIMATED | points model → POINTS_ONLY | NOT_ESTIMATED |

"points model" is the points-only checkpoint (``pose.points_checkpoint`` or the shipped
``weights/points.pt``); without one those players are NOT_ESTIMATED. With a heatmaps-only checkpoint
(``pose.heatmaps_checkpoint`` or the shipped ``weights/heatmaps.pt``) it replaces triangulation in the
"images only" column. A triangulated pose with fewer than
``pose.min_placed_joints`` placed joints becomes NOT_ESTIMATED too.

``check_inputs`` refuses a checkpoint whose input mode the rig cannot feed at all (a points-only model on
a rig without LiDAR, a heatmaps-only model on a rig without cameras).
"""

from __future__ import annotations

import logging
from pathlib import Path

import numpy as np

from perception.errors import ConfigError
from perception.types import PoseState, Rig

__all__ = ["ROUTE_MAIN", "ROUTE_POINTS", "ROUTE_TRIANGULATE", "ROUTE_IMAGES", "ROUTE_NONE", "route_players",
           "check_inputs",
           "warn_frame_inputs"]

log = logging.getLogger(__name__)

ROUTE_NONE, ROUTE_MAIN, ROUTE_POINTS, ROUTE_TRIANGULATE, ROUTE_IMAGES = 0, 1, 2, 3, 4


def route_players(mode: str | None, seen2d: np.ndarray, has_points: np.ndarray, points_model: bool,
                  images_model: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """Route (P,) and state (P,) of each player (module docstring's table).

    Args:
        mode: the main estimator's input mode ("both" | "heatmaps" | "points"), None for triangulation.
        seen2d: (P,) whether the player is seen in the images.
        has_points: (P,) whether it has LiDAR points.
        points_model: whether a points-only checkpoint is loaded.
        images_model: whether a heatmaps-only checkpoint is loaded: it replaces triangulation for the
            players seen only in the images (state IMAGES_ONLY).
    """
    seen2d, has_points = np.asarray(seen2d, bool), np.asarray(has_points, bool)
    routes = np.full(len(seen2d), ROUTE_NONE)
    states = np.full(len(seen2d), int(PoseState.NOT_ESTIMATED))

    def put(mask, route, state):
        free = mask & (routes == ROUTE_NONE)
        routes[free] = route
        states[free] = int(state)

    images = ROUTE_IMAGES if images_model else ROUTE_TRIANGULATE
    if mode is None:
        put(seen2d, ROUTE_TRIANGULATE, PoseState.ESTIMATED)
    elif mode == "both":
        put(seen2d & has_points, ROUTE_MAIN, PoseState.ESTIMATED)
        put(seen2d, images, PoseState.IMAGES_ONLY)
    elif mode == "heatmaps":
        put(seen2d, ROUTE_MAIN, PoseState.IMAGES_ONLY)
    elif mode == "points":
        put(has_points, ROUTE_MAIN, PoseState.POINTS_ONLY)
        put(seen2d, images, PoseState.IMAGES_ONLY)
    else:
        raise ValueError(f"unknown input mode '{mode}'")
    if points_model:
        put(has_points, ROUTE_POINTS, PoseState.POINTS_ONLY)
    return routes, states


def check_inputs(mode: str, rig: Rig, path: str | Path | None) -> None:
    """Refuse a checkpoint the rig cannot feed.

    Raises:
        ConfigError: a points-only checkpoint on a rig without LiDAR nodes, or a heatmaps-only one on a
            rig without cameras (names the checkpoint file).
    """
    name = str(path) if path else "the checkpoint"
    if mode == "points" and not rig.nodes:
        raise ConfigError("pose.checkpoint", f"{name} is a points-only model (input mode 'points') but rig "
                          f"'{rig.name}' has no LiDAR nodes; use a heatmaps or both checkpoint, or triangulation")
    if mode == "heatmaps" and not rig.cameras:
        raise ConfigError("pose.checkpoint", f"{name} is a heatmaps-only model (input mode 'heatmaps') but rig "
                          f"'{rig.name}' has no cameras; use a points checkpoint")
    if mode == "both" and not rig.nodes:
        log.warning("%s needs LiDAR points and 2D poses (input mode 'both') but rig '%s' has no LiDAR nodes: "
                    "every player is triangulated (IMAGES_ONLY)", name, rig.name)


def warn_frame_inputs(mode: str | None, path: str | Path | None, has_clouds: bool, has_pose2d: bool,
                      warned: set[str]) -> None:
    """Log once per kind when a frame lacks a modality the checkpoint uses (``warned`` remembers)."""
    name = str(path) if path else "the estimator"
    needs = {"points": mode in ("both", "points"), "pose2d": mode in ("both", "heatmaps", None)}
    for kind, has in (("points", has_clouds), ("pose2d", has_pose2d)):
        if needs[kind] and not has and kind not in warned:
            warned.add(kind)
            what = "LiDAR points" if kind == "points" else "2D poses"
            log.warning("%s (input mode '%s') gets frames without %s: those players are estimated from what "
                        "remains or reported NOT_ESTIMATED", name, mode or "triangulation", what)
