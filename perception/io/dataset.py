"""The common base of every dataset reader, and ``open_dataset`` that picks the reader by layout.

A Dataset is a random-access sequence of frames: ``frame(i)`` reads one ``SensorFrame`` (raising a
typed error for a bad file), ``iter_frames()`` walks them all and, like the perception loop, logs, counts
and skips a bad frame instead of stopping.
"""

from __future__ import annotations

import logging
from abc import ABC, abstractmethod
from collections.abc import Iterator
from pathlib import Path

from perception.errors import CourtsideError, SensorFileError
from perception.types import GroundTruth, Rig, SensorFrame

__all__ = ["Dataset", "open_dataset", "detect_format"]

log = logging.getLogger(__name__)


class Dataset(ABC):
    """Frames of one recording (ours, the paper's BasketBall layout, ...).

    Attributes:
        format: "courtside" | "basketball".
        rig: every sensor's calibration, in the court frame.
        root: the dataset directory.
        errors: bad frames skipped by ``iter_frames`` so far (a list of the errors raised).
    """

    format: str = ""

    def __init__(self, root: str | Path, rig: Rig):
        self.root = Path(root)
        self.rig = rig
        self.errors: list[CourtsideError] = []

    @abstractmethod
    def __len__(self) -> int:
        """The number of frames."""

    @abstractmethod
    def frame(self, i: int) -> SensorFrame:
        """Frame ``i`` (0-based).

        Raises:
            IndexError: ``i`` is out of range.
            SensorFileError: one of its files is missing or bad (naming the file).
        """

    def ground_truth(self, i: int) -> GroundTruth | None:
        """Ground truth of frame ``i``, or None when the dataset has none."""
        return None

    @property
    def has_ground_truth(self) -> bool:
        return False

    def frame_time_us(self, i: int) -> int:
        """Capture time of frame ``i`` (int64 µs) without reading its sensor files (default: reads it)."""
        return self.frame(i).t_capture_us

    def point_counts(self, i: int) -> dict[str, int]:
        """Points per node in frame ``i`` (readers override this with a header-only count)."""
        return {k: int(len(v)) for k, v in self.frame(i).clouds.items()}

    def _check_index(self, i: int) -> int:
        n = len(self)
        if not -n <= i < n:
            raise IndexError(f"frame {i} is out of range: {self.root} has {n} frames")
        return i % n

    def __iter__(self) -> Iterator[tuple[SensorFrame, GroundTruth | None]]:
        return self.iter_frames()

    def iter_frames(self) -> Iterator[tuple[SensorFrame, GroundTruth | None]]:
        """Every frame with its ground truth; a bad frame is logged, appended to ``errors`` and skipped."""
        for i in range(len(self)):
            try:
                frame = self.frame(i)
                gt = self.ground_truth(i)
            except SensorFileError as exc:
                log.warning("skipping frame %d: %s", i, exc)
                self.errors.append(exc)
                continue
            yield frame, gt


def detect_format(path: str | Path) -> str:
    """Which reader a path needs: "courtside" (rig.yaml + meta.json) or "basketball"
    (calibration.json + points_pcd_roi/ or images/camera/), "mcap" (a ROS 2 bag: ``FILE.mcap`` or ``mcap:FILE``).

    Raises:
        SensorFileError: the path is not a directory or matches no known layout.
    """
    from perception.io.mcap_bag import is_mcap_path

    if is_mcap_path(path):
        return "mcap"
    p = Path(path)
    if not p.is_dir():
        raise SensorFileError(p, "not a dataset directory (does not exist or is a file)")
    if (p / "meta.json").is_file() and ((p / "rig.yaml").is_file() or (p / "rig.json").is_file()):
        return "courtside"
    if (p / "calibration.json").is_file() and ((p / "points_pcd_roi").is_dir() or (p / "images").is_dir()):
        return "basketball"
    raise SensorFileError(p, "unknown dataset layout: expected rig.yaml + meta.json (Courtside) or "
                          "calibration.json + points_pcd_roi/ (the paper's BasketBall layout)")


def open_dataset(path: str | Path) -> Dataset:
    """Open a dataset directory (or a ROS 2 MCAP bag file), detecting its format.

    Raises:
        SensorFileError / CalibrationError: unknown layout, or a bad rig / calibration / meta file.
    """
    fmt = detect_format(path)
    if fmt == "mcap":
        from perception.io.mcap_bag import McapDataset

        return McapDataset(path)
    if fmt == "courtside":
        from perception.io.sequence import SequenceDataset

        return SequenceDataset(path)
    from perception.io.basketball import BasketballDataset

    return BasketballDataset(path)
