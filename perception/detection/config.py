"""Configuration of the detection stage (a section of `perception.config.CourtsideConfig`)."""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["DetectionConfig"]


@dataclass
class DetectionConfig:
    """Settings of the detection stage; every field has a default."""
