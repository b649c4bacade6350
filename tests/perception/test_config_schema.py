"""The generated config reference (docs/config.md, `courtside config --schema`) and the runtime / training split."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import pytest

from perception.cli import main
from perception.config import CHECKPOINT_OWNED, CourtsideConfig, load_config
from perception.config_schema import field_docs, render_markdown, schema
from perception.config_train import load_training_config
from perception.detection.config import GeometricConfig
from perception.errors import ConfigError

DOC = Path(__file__).resolve().parents[2] / "docs" / "config.md"


def test_docs_config_md_is_fresh():
    assert DOC.read_text() == render_markdown(schema()), (
        "docs/config.md is stale: python -m perception.cli config --schema --markdown > docs/config.md")


def _leaves(cls, prefix=""):
    for f in dataclasses.fields(cls):
        sub = f.default_factory() if f.default_factory is not dataclasses.MISSING else None
        if sub is not None and dataclasses.is_dataclass(sub):
            yield from _leaves(type(sub), f"{prefix}{f.name}.")
        else:
            yield prefix + f.name


def test_every_runtime_field_is_in_the_schema_once():
    keys = [r.key for r in schema() if r.section == "Runtime config"]
    assert sorted(keys) == sorted(_leaves(CourtsideConfig)) and len(set(keys)) == len(keys)


def test_field_docs_take_the_comment_beside_and_above():
    docs = field_docs(GeometricConfig)
    assert docs["z_max_m"] == "points higher than this above the floor are dropped (backboards, rims)"
    assert docs["floor_band_m"].startswith("floor: robust plane fit") and "initial band" in docs["floor_band_m"]
    assert docs["floor_iterations"].startswith("least-squares refits")  # the block above went to floor_band_m
    assert docs["split_valley"].startswith("a split stands only") and docs["split_valley"].endswith("0: no valley test")


def test_schema_json_and_owners(capsys):
    assert main(["config", "--schema", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    rows = {r["key"]: r for r in out if r["section"] == "Runtime config"}
    rows.update({r["key"]: r for r in out if r["section"] != "Runtime config" and r["key"] not in rows})
    assert rows["detection.bev.voxel_m"]["owner"] == "checkpoint"
    assert rows["detection.bev.score_threshold"]["owner"] == "runtime"
    assert rows["pose.net.mode"]["owner"] == "checkpoint"
    assert rows["tracking.alpha"]["default"] == dataclasses.asdict(CourtsideConfig())["tracking"]["alpha"]
    assert rows["detection.train.epochs"]["owner"] == "training" and rows["pose.unsup.w2d"]["owner"] == "training"
    assert sum(r["key"].startswith("detection.bev.") and r["owner"] == "checkpoint" for r in rows.values()) == 13


@pytest.mark.parametrize("yaml_text, key", [
    ("detection:\n  bev:\n    voxel_m: 0.1\n", "detection.bev.voxel_m"),
    ("pose:\n  net:\n    mode: points\n", "pose.net"),
    ("detection:\n  train:\n    epochs: 3\n", "detection.train"),
    ("pose:\n  unsup:\n    w2d: 0.1\n", "pose.unsup"),
])
def test_runtime_yaml_refuses_checkpoint_and_training_keys(tmp_path, yaml_text, key):
    p = tmp_path / "c.yaml"
    p.write_text(yaml_text)
    with pytest.raises(ConfigError) as err:
        load_config(p)
    assert err.value.field == key and "\n" not in str(err.value)


def test_runtime_yaml_keeps_the_decoding_thresholds(tmp_path):
    p = tmp_path / "c.yaml"
    p.write_text("detection:\n  bev:\n    score_threshold: 0.5\n")
    assert load_config(p).detection.bev.score_threshold == 0.5
    assert "detection.bev.score_threshold" not in CHECKPOINT_OWNED


def test_training_yaml_sets_the_network_and_the_optimiser(tmp_path):
    p = tmp_path / "t.yaml"
    p.write_text("detection:\n  bev:\n    voxel_m: 0.1\n  train:\n    epochs: 3\n")
    cfg = load_training_config(p)
    assert cfg.detection.bev.voxel_m == 0.1 and cfg.detection.train.epochs == 3
    p.write_text("detection:\n  geometric:\n    margin_m: 1\n")
    with pytest.raises(ConfigError, match="detection.geometric"):
        load_training_config(p)


def test_config_command_prints_the_effective_yaml(capsys):
    assert main(["config", "--config", "pose-recorded"]) == 0
    assert "tta: d4" in capsys.readouterr().out
    for preset in Path(__file__).resolve().parents[2].joinpath("perception", "presets").glob("*.yaml"):
        load_config(preset)  # every shipped preset is a valid runtime config


# fields still without a comment, in a section another change is reworking; remove each once documented
UNDOCUMENTED = {"tracking.regain_radius_max_m", "tracking.roster_regain_threshold", "tracking.roster_near_m"}


def test_every_field_has_a_doc():
    missing = sorted({r.key for r in schema() if not r.doc} - UNDOCUMENTED)
    assert not missing, f"give these config fields a comment beside them in their dataclass: {missing}"
