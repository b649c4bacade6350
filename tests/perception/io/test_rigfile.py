import json

import numpy as np
import pytest

from perception.errors import CalibrationError
from perception.io.rigfile import read_rig, rig_from_dict, rig_to_dict, write_rig


def _same(a, b):
    assert (a.name, a.court, a.rate_hz) == (b.name, b.court, b.rate_hz)
    for x, y in zip(a.nodes, b.nodes, strict=True):
        assert (x.node_id, x.model, x.units) == (y.node_id, y.model, y.units)
        np.testing.assert_array_equal(x.rotation, y.rotation)
        np.testing.assert_array_equal(x.translation, y.translation)
    for x, y in zip(a.cameras, b.cameras, strict=True):
        assert (x.camera_id, x.width, x.height) == (y.camera_id, y.width, y.height)
        for f in ("K", "R", "T", "dist"):
            np.testing.assert_array_equal(getattr(x, f), getattr(y, f))


@pytest.mark.parametrize("suffix", [".yaml", ".json"])
def test_round_trip_is_exact(tmp_path, rig, suffix):
    p = tmp_path / f"rig{suffix}"
    write_rig(p, rig)
    _same(read_rig(p), rig)


def test_bad_fields_are_named(tmp_path, rig):
    base = rig_to_dict(rig)
    cases = [
        (lambda d: d["cameras"][1].pop("K"), "cameras[1].K"),
        (lambda d: d["cameras"][0].__setitem__("R", [[1, 0, 0], [0, 1, 0], [0, 0, 2]]), "cameras[0].R"),
        (lambda d: d["cameras"][0].__setitem__("dist", [0.1, 0.2]), "cameras[0].dist"),
        (lambda d: d["cameras"][0].__setitem__("width", -5), "cameras[0].width"),
        (lambda d: d["nodes"][1].__setitem__("translation", [1, 2, "x"]), "nodes[1].translation"),
        (lambda d: d["nodes"][0].__setitem__("rotation", [[float("nan")] * 3] * 3), "nodes[0].rotation"),
        (lambda d: d.pop("court"), "court"),
        (lambda d: d["cameras"][1].__setitem__("id", "cam0"), "cameras"),
    ]
    for mutate, field in cases:
        data = json.loads(json.dumps(base))
        mutate(data)
        with pytest.raises(CalibrationError) as err:
            rig_from_dict(data, "rig.yaml")
        assert field in str(err.value) and err.value.path == "rig.yaml"


def test_unreadable_files(tmp_path):
    with pytest.raises(CalibrationError, match="no such"):
        read_rig(tmp_path / "missing.yaml")
    p = tmp_path / "bad.yaml"
    p.write_text("name: [unclosed\n")
    with pytest.raises(CalibrationError, match="YAML"):
        read_rig(p)
    p = tmp_path / "bad.json"
    p.write_text("{")
    with pytest.raises(CalibrationError, match="JSON"):
        read_rig(p)
