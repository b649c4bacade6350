"""Training options: what the ``courtside train`` commands read, kept apart from the runtime config.

``courtside train detector --config FILE`` reads a YAML of this shape (unknown keys refused)::

    detection:
      bev: {...}     # the network to train (BevConfig; stored in the checkpoint it writes)
      train: {...}   # how to train it (BevTrainConfig)

``courtside train pose`` takes its options as flags; they fill ``UnsupConfig`` and ``PriorConfig``
(``perception.pose.config``), listed with the rest in docs/config.md.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from perception.config import from_dict, read_yaml
from perception.detection.config import BevConfig, BevTrainConfig

__all__ = ["DetectionTraining", "TrainingConfig", "load_training_config"]


@dataclass
class DetectionTraining:
    """`courtside train detector`: the BEV network's shape and the optimisation."""

    bev: BevConfig = field(default_factory=BevConfig)
    train: BevTrainConfig = field(default_factory=BevTrainConfig)


@dataclass
class TrainingConfig:
    """Everything a training command reads from its YAML."""

    detection: DetectionTraining = field(default_factory=DetectionTraining)


def load_training_config(path: str | Path | None = None) -> TrainingConfig:
    """Load a training YAML (None -> defaults). Raises ConfigError naming the file or the key."""
    if path is None:
        return TrainingConfig()
    return from_dict(TrainingConfig, read_yaml(path, preset_dir=None))
