"""The detector factory: a name -> an object with ``step(frame: SensorFrame) -> Detections``."""

from __future__ import annotations

from pathlib import Path
from typing import Protocol

from perception.detection.config import DetectionConfig, GeometricConfig
from perception.errors import ConfigError
from perception.geometry.courts import Court, get_court
from perception.types import Detections, Rig, SensorFrame

__all__ = ["Detector", "make_detector", "DETECTORS"]

DETECTORS = ("geometric", "bev")


class Detector(Protocol):
    """What the pipeline calls: one frame in, the detections out."""

    name: str

    def step(self, frame: SensorFrame) -> Detections: ...


def make_detector(name: str, rig: Rig, court: Court | str | None = None,
                  config: DetectionConfig | GeometricConfig | None = None,
                  checkpoint: str | Path | None = None, device="cpu") -> Detector:
    """Build a detector.

    Args:
        name: "geometric" (no weights) or "bev" (the multimodal BEV network).
        rig: the rig the frames come from.
        court: a `Court`, a court name, or None for ``rig.court``.
        config: the detection section (or just its geometric part); defaults when None.
        checkpoint: BEV network weights; None -> ``config.checkpoint`` or the shipped checkpoint.
        device: torch device of the BEV network (the geometric detector has none).

    Returns:
        An object with ``step(frame) -> Detections``.

    Raises:
        ConfigError: an unknown detector name ('detection.detector').
        SensorFileError: the checkpoint cannot be read (BEV).
    """
    if court is None:
        court = rig.court
    if isinstance(court, str):
        court = get_court(court)
    if isinstance(config, GeometricConfig):
        config = DetectionConfig(geometric=config)
    config = config or DetectionConfig()
    if name == "geometric":
        from perception.detection.geometric import GeometricDetector

        return GeometricDetector(rig, court, config.geometric)
    if name == "bev":
        from perception.detection.bev.detector import BevDetector

        ckpt = checkpoint or config.checkpoint or None
        return BevDetector(rig, court, checkpoint=ckpt, config=config, device=device)
    raise ConfigError("detection.detector", f"unknown detector '{name}'; known: {', '.join(DETECTORS)}")
