"""Typed errors of Courtside.

The tree::

    CourtsideError                 root of everything we raise on purpose
    ├── ConfigError                a config file or key is wrong (field, reason)
    ├── SensorFileError            a sensor / dataset file is unreadable (path, reason)
    │   ├── TruncatedFileError     the file ends before its header says it should
    │   └── CalibrationError       a calibration file or field is wrong
    ├── DataSourceError            a motion / tracking source cannot be loaded (source, reason)
    ├── PipelineError              a stage got input it cannot process (stage, reason)
    └── ProtocolError              a wire message is malformed (field, reason)

Every error carries the file or field it is about and a sentence a user can act on.
"""

from __future__ import annotations

from pathlib import Path

__all__ = [
    "CourtsideError",
    "ConfigError",
    "SensorFileError",
    "TruncatedFileError",
    "CalibrationError",
    "DataSourceError",
    "PipelineError",
    "ProtocolError",
]


class CourtsideError(Exception):
    """Root of Courtside's own errors."""


class ConfigError(CourtsideError):
    """A configuration value is missing, unknown or out of range."""

    def __init__(self, field: str, reason: str):
        self.field = field
        self.reason = reason
        super().__init__(f"config field '{field}': {reason}")


class SensorFileError(CourtsideError):
    """A sensor or dataset file cannot be read."""

    def __init__(self, path: str | Path, reason: str):
        self.path = str(path)
        self.reason = reason
        super().__init__(f"{self.path}: {reason}")


class TruncatedFileError(SensorFileError):
    """The file ends before the data its header announces."""


class CalibrationError(SensorFileError):
    """A calibration file or one of its fields is wrong."""


class DataSourceError(CourtsideError):
    """A motion or tracking data source cannot be loaded."""

    def __init__(self, source: str, reason: str):
        self.source = source
        self.reason = reason
        super().__init__(f"{source}: {reason}")


class PipelineError(CourtsideError):
    """A pipeline stage received input it cannot process."""

    def __init__(self, stage: str, reason: str):
        self.stage = stage
        self.reason = reason
        super().__init__(f"stage '{stage}': {reason}")


class ProtocolError(CourtsideError):
    """A wire message is malformed."""

    def __init__(self, field: str, reason: str):
        self.field = field
        self.reason = reason
        super().__init__(f"message field '{field}': {reason}")
