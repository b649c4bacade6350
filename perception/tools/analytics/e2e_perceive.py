"""Perception for the end-to-end stats check: a simulated game through detection and tracking, cached.

``perceive`` runs the simulator (``sim:RIG:PLAYERS:MOTION:SECONDS:SEED``), the geometric detector and the
appearance encoder once and keeps the result in a pickle under ``cache_dir`` (the slow part: soccer-16 runs
at about 2 frames/s on a 2-core machine); ``track`` runs our tracker on it (fast) and returns the
per-frame tracks.
"""

from __future__ import annotations

from collections.abc import Callable

from perception.tools.tracking.benchmark import SequenceRun, cached_source
from perception.tracking.config import TrackingConfig
from perception.types import Tracks

__all__ = ["perceive", "track"]


def perceive(source: str, cache_dir: str | None, progress: Callable[[str], None] | None = None,
             detector: str = "geometric", image_scale: float = 0.25, encoder: str = "histogram") -> SequenceRun:
    """Simulate, detect and encode appearance for ``source`` (through the on-disk cache when set;
    ``encoder="none"``: no camera images rendered, the tracker on geometry alone)."""
    return cached_source(cache_dir, source, detector=detector, encoder=encoder, progress=progress,
                         image_scale=image_scale)


def track(run: SequenceRun, config: TrackingConfig | None = None) -> list[Tracks]:
    """Our tracker over a perceived sequence: one ``Tracks`` per frame."""
    from perception.geometry.courts import get_court
    from perception.tracking.tracker import Tracker

    tracker = Tracker(config or TrackingConfig(), run.rig, get_court(run.court))
    return [tracker.step(det, None) for det in run.detections]
