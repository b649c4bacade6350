"""3D pose per player: PointVoxel (points + back-projected 2D heatmaps in a voxel cube), its unsupervised
adaptation, and confidence-weighted RANSAC triangulation.

    from perception.pose import make_pose_estimator
    est = make_pose_estimator(config.pose, rig, checkpoint=None, variant="fast")
    poses = est.step(frame, tracks, detections)

Imports are lazy so that ``perception.pose.config`` stays light (no torch).
"""

from __future__ import annotations

__all__ = ["make_pose_estimator", "PoseEstimator"]


def __getattr__(name: str):
    if name in __all__:
        from perception.pose import estimator

        return getattr(estimator, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
