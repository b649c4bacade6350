"""Player analytics: the live stats engine, the batch path, smoothing, heatmaps and the readers.

    from perception.analytics import StatsEngine, batch_stats, load_source

Names are imported lazily (``perception.config`` imports this package for its config section, and
that should not pull in pandas).
"""

from __future__ import annotations

import importlib

__all__ = ["AnalyticsConfig", "StatsEngine", "TrackFrame", "batch_stats", "StatsResult", "make_smoother",
           "Smoother", "load_source", "Samples", "stats_frame", "team_frame", "export_frame", "stats_json"]

_WHERE = {"AnalyticsConfig": "config", "StatsEngine": "engine", "TrackFrame": "engine", "batch_stats": "batch",
          "StatsResult": "batch", "make_smoother": "smoothing", "Smoother": "smoothing", "load_source": "sources",
          "Samples": "sources", "stats_frame": "tables", "team_frame": "tables", "export_frame": "tables",
          "stats_json": "tables"}


def __getattr__(name: str):
    if name in _WHERE:
        return getattr(importlib.import_module(f"perception.analytics.{_WHERE[name]}"), name)
    raise AttributeError(f"module 'perception.analytics' has no attribute {name!r}")
