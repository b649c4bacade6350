"""Configuration of the analytics stage (a section of `perception.config.CourtsideConfig`)."""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["AnalyticsConfig"]


@dataclass
class AnalyticsConfig:
    """Settings of the analytics stage; every field has a default."""
