"""Multi-player tracking: Kalman motion, DIoU + appearance memory-bank association, trajectory regain.

    from perception.tracking import Tracker, TrackingConfig
    tracker = Tracker(TrackingConfig(), rig, court)
    tracks = tracker.step(detections, frame)

See docs/tracking.md.
"""

from __future__ import annotations

__all__ = ["Tracker", "TrackingConfig", "ABLATIONS", "ablation_config"]


def __getattr__(name: str):
    # lazy: perception.config imports perception.tracking.config, which should not pull in scipy / filterpy
    if name == "Tracker":
        from perception.tracking.tracker import Tracker

        return Tracker
    if name in ("TrackingConfig", "ABLATIONS", "ablation_config"):
        from perception.tracking import config

        return getattr(config, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
