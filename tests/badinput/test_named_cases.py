"""Every bad input the issue names ends in one stderr line naming the argument / file / field, exit 1 or 2."""

from __future__ import annotations

import socket

import numpy as np
import pytest
from badinput_helpers import assert_json, assert_one_line, run_cli

from perception.errors import CalibrationError
from perception.io.basketball import read_calibration
from perception.io.pcd import write_pcd
from perception.io.rigfile import read_rig
from perception.jsonout import dumps

pytestmark = pytest.mark.timeout(60)


def _recording(tmp_path):
    from server import codec
    from server.hub import Published
    from server.recorder import Recorder
    from server.source import SimulatedSource

    path = tmp_path / "r.csrec"
    src = SimulatedSource(players=2, seconds=0.5, backend="walkers")
    with Recorder(path, codec.make_hello(game_id="bad")) as rec:
        for st in src.states():
            f = codec.encode_frame(st.tracks, st.poses)
            rec.write_published(Published(st.frame_id, st.t_capture_us, f, f.SerializeToString()))
    return path


def test_replay_of_a_missing_file_or_a_directory(tmp_path):
    line = assert_one_line(*_rc_err(["replay", str(tmp_path / "nope.csrec")]), "nope.csrec", codes=(1,))
    assert "No such file" in line
    assert_one_line(*_rc_err(["replay", str(tmp_path)]), str(tmp_path), "directory", codes=(1,))
    assert_one_line(*_rc_err(["recording", "check", str(tmp_path / "nope")]), "nope", codes=(1,))


def _rc_err(argv):
    rc, _out, err = run_cli(argv)
    return rc, err


def test_port_in_use_and_out_of_range(tmp_path):
    rec = _recording(tmp_path)
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen()
        port = s.getsockname()[1]
        assert_one_line(*_rc_err(["replay", str(rec), "--port", str(port)]), "--port", "in use", codes=(1,))
    for bad in ("99999", "-1", "http", "1e3"):
        assert_one_line(*_rc_err(["replay", str(rec), "--port", bad]), "--port", codes=(2,))


def test_record_into_a_missing_directory(tmp_path):
    target = tmp_path / "missing" / "x.csrec"
    assert_one_line(*_rc_err(["serve", "--sim-backend", "walkers", "--port", "0", "--record", str(target)]),
                    str(target), codes=(1,))


@pytest.mark.parametrize("speed", ["0", "-5", "nan", "inf", "17", "1e-30", "fast"])
def test_replay_speed(tmp_path, speed):
    assert_one_line(*_rc_err(["replay", str(tmp_path / "r.csrec"), "--speed", speed]), "--speed", codes=(2,))


@pytest.mark.parametrize("width", ["0", "-3", "100000000", "wide"])
def test_view_tile_width(tmp_path, width):
    assert_one_line(*_rc_err(["view", str(tmp_path), "--out", str(tmp_path / "v.png"), "--tile-width", width]),
                    "--tile-width", codes=(2,))


def test_pcd_with_nan_points(tmp_path):
    from perception.io.cloud import read_points

    pts = np.random.default_rng(0).normal(size=(100, 4)).astype(np.float32)
    pts[::7, 0] = np.nan
    pts[::11, 2] = np.inf
    for data in ("ascii", "binary", "binary_compressed"):
        path = tmp_path / f"nan_{data}.pcd"
        write_pcd(path, pts, data=data)
        got = read_points(path)
        assert np.isfinite(got).all() and len(got) == int(np.isfinite(pts[:, :3]).all(axis=1).sum())


def test_nan_points_in_our_own_sequence_are_refused(tmp_path):
    from perception.io.dataset import open_dataset
    from perception.io.sequence import SequenceWriter
    from perception.types import LidarNode, Rig, SensorFrame

    rig = Rig("nan", "basketball", (LidarNode("n0", np.eye(3), np.zeros(3)),), ())
    seq = tmp_path / "seq"
    pts = np.zeros((10, 4), np.float32)
    pts[3, 1] = np.nan
    with SequenceWriter(seq, rig) as w:
        w.write(SensorFrame(0, 0, {"n0": pts}, {}, rig))
    with pytest.raises(Exception) as info:
        open_dataset(seq).frame(0)
    assert "non-finite" in str(info.value) and "000000.pcd" in str(info.value)
    line = assert_one_line(*_rc_err(["view", str(seq), "--out", str(tmp_path / "v.png")]), "000000.pcd",
                           codes=(1,))
    assert "non-finite" in line


@pytest.mark.parametrize("suffix", [".json", ".yaml"])
def test_100000_deep_calibration(tmp_path, suffix):
    path = tmp_path / f"rig{suffix}"
    path.write_text("[" * 100_000 + "]" * 100_000)
    with pytest.raises(CalibrationError, match="nested too deeply|not valid"):
        read_rig(path)
    cal = tmp_path / "calibration.json"
    cal.write_text('{"0": ' + "[" * 100_000 + "]" * 100_000 + "}")
    with pytest.raises(CalibrationError, match="nested too deeply"):
        read_calibration(cal)
    seq = tmp_path / "seq"
    seq.mkdir()
    (seq / "rig.json").write_text("[" * 100_000 + "]" * 100_000)
    (seq / "meta.json").write_text('{"format": "courtside-sequence"}')
    assert_one_line(*_rc_err(["dataset", "info", str(seq)]), "rig.json", codes=(1,))


@pytest.mark.parametrize("value", [".nan", ".inf", "-.inf", "0", "-10", "fast", "[1]"])
def test_rate_hz_not_a_positive_finite_number(tmp_path, value):
    path = tmp_path / "rig.yaml"
    path.write_text(f"name: r\ncourt: basketball\nrate_hz: {value}\nnodes: []\ncameras: []\n")
    with pytest.raises(CalibrationError, match="rate_hz") as info:
        read_rig(path)
    assert str(path) in str(info.value)


def test_json_output_never_holds_nan(tmp_path, monkeypatch, capsys):
    import perception.tools.io.cli as io_cli

    assert dumps({"a": float("nan"), "b": [np.float32("inf"), 1.5], "c": np.array([np.nan, 2.0])}) == \
        '{"a": null, "b": [null, 1.5], "c": [null, 2.0]}'
    monkeypatch.setattr(io_cli, "open_dataset", lambda d: object())
    monkeypatch.setattr(io_cli, "dataset_info", lambda ds: {"frames": 3, "floor_rms_m": float("nan"),
                                                            "span": float("inf")})
    rc, out, _err = run_cli(["dataset", "info", str(tmp_path), "--json"])
    assert rc == 0 and assert_json(out) == {"frames": 3, "floor_rms_m": None, "span": None}


def test_eval_detection_json_uses_the_safe_writer():
    import inspect

    from perception.evaluation import detection

    src = inspect.getsource(detection)
    assert "jsonout.dumps(out" in src and "json.dumps(out" not in src


def test_verbose_shows_the_traceback(tmp_path):
    rc, _out, err = run_cli(["-v", "replay", str(tmp_path / "nope.csrec")])
    assert rc == 1 and "Traceback" in err and err.strip().splitlines()[-1].startswith("courtside: error:")
