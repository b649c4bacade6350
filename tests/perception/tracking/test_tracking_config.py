import pytest

from perception.config import from_dict, load_config
from perception.errors import ConfigError
from perception.tracking.config import ABLATIONS, TrackingConfig, ablation_config


def test_yaml_section_and_unknown_key(tmp_path):
    p = tmp_path / "c.yaml"
    p.write_text("tracking:\n  alpha: 0.7\n  motion: ca\n")
    cfg = load_config(p)
    assert cfg.tracking.alpha == 0.7 and cfg.tracking.motion == "ca"
    with pytest.raises(ConfigError, match="tracking.gamma"):
        from_dict(type(cfg), {"tracking": {"gamma": 1}})


def test_ablations_are_the_table_rows():
    assert list(ABLATIONS) == ["3d", "2d", "2d+3d", "2d+3d+regain", "full"]
    assert ablation_config("3d").affinity == "3d" and not ablation_config("3d").regain
    full = ablation_config("full")
    assert full.regain and full.regain_geometry and full.affinity == "2d+3d"
    with pytest.raises(ConfigError, match="unknown ablation"):
        ablation_config("4d")


@pytest.mark.parametrize("field,value", [("alpha", 1.5), ("motion", "jerk"), ("encoder", "sift"), ("bank_size", 0),
                                         ("appearance_floor", 1.0)])
def test_validate_names_the_field(field, value):
    with pytest.raises(ConfigError, match=f"tracking.{field}"):
        TrackingConfig(**{field: value}).validate()


@pytest.mark.parametrize("key", ["fill_births", "fill_short_gaps", "interpolate_gaps", "tentative_max_misses",
                                 "appearance_center_rate"])
def test_a_retired_switch_in_a_config_file_is_refused_naming_the_key(tmp_path, key):
    from perception.tracking.config import RETIRED_KEYS

    assert key in RETIRED_KEYS and not hasattr(TrackingConfig(), key)
    p = tmp_path / "c.yaml"
    p.write_text(f"tracking:\n  {key}: 1\n")
    with pytest.raises(ConfigError, match=f"tracking.{key}'"):
        load_config(p)


@pytest.mark.parametrize("text,field", [("tracking:\n  refollow_s: -1\n", "tracking.refollow_s"),
                                        ("pose:\n  consistency:\n    inlier: -1\n", "pose.consistency.inlier")])
def test_a_value_out_of_range_is_refused_when_the_file_is_read(tmp_path, text, field):
    """`courtside config --config` and every command that loads a YAML refuse it there, naming the field."""
    p = tmp_path / "c.yaml"
    p.write_text(text)
    with pytest.raises(ConfigError, match=field):
        load_config(p)
