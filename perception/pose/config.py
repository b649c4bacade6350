"""Configuration of the pose stage (a section of `perception.config.CourtsideConfig`)."""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["PoseConfig"]


@dataclass
class PoseConfig:
    """Settings of the pose stage; every field has a default."""
