"""Configuration of the tracking stage (a section of `perception.config.CourtsideConfig`)."""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["TrackingConfig"]


@dataclass
class TrackingConfig:
    """Settings of the tracking stage; every field has a default."""
