"""One typed configuration for Courtside, loaded from YAML, refusing unknown keys.

Each stage owns its section's dataclass (``perception/<stage>/config.py``); this module composes them
and gives the strict loader. Presets live in ``perception/presets/*.yaml``. This is the runtime config (what
``serve --config`` reads); training options are in ``perception.config_train``, and the fields a checkpoint
owns are refused here (``CHECKPOINT_OWNED``). Every field is listed in docs/config.md
(``courtside config --schema``).

    cfg = load_config("my.yaml")            # or load_config(None) for the defaults
    cfg.tracking.alpha                      # typed access
"""

from __future__ import annotations

import dataclasses
import types
import typing
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from perception.analytics.config import AnalyticsConfig
from perception.analytics.teams_live_config import LiveTeamsConfig
from perception.detection.config import DetectionConfig
from perception.errors import ConfigError
from perception.pose.config import PoseConfig
from perception.tracking.config import TrackingConfig

__all__ = ["CourtsideConfig", "load_config", "from_dict", "to_dict", "read_yaml", "check_runtime_keys", "PRESET_DIR",
           "CHECKPOINT_OWNED", "TRAINING_ONLY"]

PRESET_DIR = Path(__file__).parent / "presets"


@dataclass
class CourtsideConfig:
    """Everything a perception run needs besides the rig."""

    detection: DetectionConfig = field(default_factory=DetectionConfig)
    tracking: TrackingConfig = field(default_factory=TrackingConfig)
    pose: PoseConfig = field(default_factory=PoseConfig)
    analytics: AnalyticsConfig = field(default_factory=AnalyticsConfig)
    teams: LiveTeamsConfig = field(default_factory=LiveTeamsConfig)


def _coerce_sequence(tp: Any, origin: Any, value: Any, where: str) -> Any:
    if not isinstance(value, (list, tuple)):
        raise ConfigError(where, f"expected a list, got {type(value).__name__}")
    args = typing.get_args(tp)
    if origin is tuple and len(args) == 2 and args[1] is Ellipsis:
        return tuple(_coerce(args[0], v, f"{where}[{i}]") for i, v in enumerate(value))
    if origin is tuple and args:
        if len(args) != len(value):
            raise ConfigError(where, f"expected {len(args)} values, got {len(value)}")
        return tuple(_coerce(a, v, f"{where}[{i}]") for i, (a, v) in enumerate(zip(args, value, strict=True)))
    inner = args[0] if args else Any
    return [_coerce(inner, v, f"{where}[{i}]") for i, v in enumerate(value)]


def _coerce_scalar(tp: Any, value: Any, where: str) -> Any:
    if tp is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigError(where, f"expected a number, got {value!r}")
        return float(value)
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(where, f"expected an integer, got {value!r}")
        return value
    expected = {bool: ("true or false", bool), str: ("a string", str)}.get(tp)
    if expected is not None and not isinstance(value, expected[1]):
        raise ConfigError(where, f"expected {expected[0]}, got {value!r}")
    return value


def _coerce(tp: Any, value: Any, where: str) -> Any:
    origin = typing.get_origin(tp)
    if dataclasses.is_dataclass(tp):
        if not isinstance(value, dict):
            raise ConfigError(where, f"expected a mapping, got {type(value).__name__}")
        return from_dict(tp, value, where)
    if origin in (typing.Union, types.UnionType):
        args = [a for a in typing.get_args(tp) if a is not type(None)]
        if value is None:
            return None
        return _coerce(args[0], value, where)
    if origin in (tuple, list):
        return _coerce_sequence(tp, origin, value, where)
    if origin is dict:
        if not isinstance(value, dict):
            raise ConfigError(where, f"expected a mapping, got {type(value).__name__}")
        return dict(value)
    return _coerce_scalar(tp, value, where)


def from_dict(cls: type, data: dict, where: str = "") -> Any:
    """Build dataclass ``cls`` from ``data``; unknown keys and wrong types raise ConfigError."""
    hints = typing.get_type_hints(cls)
    names = {f.name for f in dataclasses.fields(cls)}
    unknown = sorted(set(data) - names)
    if unknown:
        prefix = f"{where}." if where else ""
        raise ConfigError(prefix + unknown[0], f"unknown key; known keys are: {', '.join(sorted(names))}")
    kwargs = {}
    for key, value in data.items():
        kwargs[key] = _coerce(hints[key], value, f"{where}.{key}" if where else key)
    return cls(**kwargs)


def to_dict(obj: Any) -> dict:
    """A dataclass config as plain YAML-able data."""
    return dataclasses.asdict(obj)


# A runtime YAML may not set these: the checkpoint stores them and its own values win (the network's shape).
CHECKPOINT_OWNED = tuple(f"detection.bev.{k}" for k in (
    "voxel_m", "x_range", "y_range", "z_range", "pillar_channels", "backbone_channels", "up_channels",
    "image_branch", "image_channels", "image_width", "image_size", "max_views", "heatmap_sigma_m")) + ("pose.net",)
# Training options live in the training config (perception.config_train), not in what `serve --config` reads.
TRAINING_ONLY = {
    "detection.train": "a training option of `courtside train detector` (its --config, docs/config.md)",
    "pose.unsup": "a training option of `courtside train pose` (its flags, docs/config.md)",
    "pose.prior": "a training option of `courtside train pose` (its flags, docs/config.md)",
}


def _set_keys(data: dict, prefix: str = "") -> list[str]:
    keys = []
    for k, v in data.items():
        key = f"{prefix}{k}"
        keys.append(key)
        if isinstance(v, dict):
            keys.extend(_set_keys(v, key + "."))
    return keys


def check_runtime_keys(data: dict) -> None:
    """Refuse, naming the key, a runtime YAML that sets a checkpoint-owned field or a training option."""
    for key in _set_keys(data):
        if key in TRAINING_ONLY:
            raise ConfigError(key, f"not a runtime setting: {TRAINING_ONLY[key]}")
        owned = next((o for o in CHECKPOINT_OWNED if key == o or key.startswith(o + ".")), None)
        if owned:
            raise ConfigError(key, "owned by the checkpoint (stored in it, and its value wins); set it when "
                                   "training (docs/config.md), or remove it")


def read_yaml(path: str | Path, preset_dir: Path | None = PRESET_DIR) -> dict:
    """A YAML mapping of sections; a name without a suffix is looked up in ``preset_dir``."""
    p = Path(path)
    if preset_dir is not None and not p.suffix and not p.exists():
        p = preset_dir / f"{path}.yaml"
    try:
        data = yaml.safe_load(p.read_text()) or {}
    except FileNotFoundError:
        raise ConfigError(str(path), "no such config file or preset") from None
    except yaml.YAMLError as exc:
        raise ConfigError(str(path), f"not valid YAML: {exc}") from None
    if not isinstance(data, dict):
        raise ConfigError(str(path), "the top level must be a mapping of sections")
    return data


def load_config(path: str | Path | None = None) -> CourtsideConfig:
    """Load a runtime YAML config (None -> defaults). A name without a suffix is looked up in the presets.

    Raises:
        ConfigError: unreadable file, unknown key, wrong type, a value its section's ``validate`` refuses, or a
            key the runtime config does not own (``check_runtime_keys``).
    """
    if path is None:
        return CourtsideConfig()
    data = read_yaml(path)
    check_runtime_keys(data)
    return validate_sections(from_dict(CourtsideConfig, data))


def validate_sections(obj: Any) -> Any:
    """Run every nested section's own ``validate()`` (ranges, choices), so a bad value is refused at load time.

    The stages validate again where they are built; this only moves the one-line error to the moment the file is read.
    """
    for f in dataclasses.fields(obj):
        value = getattr(obj, f.name)
        if dataclasses.is_dataclass(value) and not isinstance(value, type):
            validate_sections(value)
    check = getattr(obj, "validate", None)
    if callable(check):
        check()
    return obj
