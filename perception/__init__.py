"""Courtside perception: sensors -> detections -> tracks -> poses -> stats."""

__version__ = "0.1.0"
