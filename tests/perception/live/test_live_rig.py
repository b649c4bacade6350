"""A recorded sequence -> emulated units and a virtual camera on loopback -> LiveRig / serve's live source."""

from __future__ import annotations

import socket
import threading
import time

import numpy as np
import pytest
import yaml

from perception.errors import ConfigError
from perception.geometry.camera import Camera, look_at_rotation
from perception.io.rigfile import rig_to_dict
from perception.io.sequence import SequenceWriter
from perception.live.rig_emulator import RigEmulator, dataset_frames
from perception.live.rigconfig import live_from_dict
from perception.live.source import LiveRig
from perception.types import LidarNode, Rig, SensorFrame


def _rig() -> Rig:
    eye = np.array([-10.0, -8.0, 4.0])
    R = look_at_rotation(eye, np.array([0.0, 0.0, 1.0]))
    K = np.array([[200.0, 0.0, 80.0], [0.0, 200.0, 60.0], [0.0, 0.0, 1.0]])
    cam = Camera("cam0", K, R, -R @ eye, 160, 120, np.zeros(5))
    nodes = (LidarNode("node0", np.eye(3), np.array([-10.0, -8.0, 4.0]), model="mid100", units=2),
             LidarNode("node1", np.eye(3), np.array([10.0, 8.0, 4.0]), model="mid40", units=1))
    return Rig("tiny-live", "basketball", nodes, (cam,), 10.0)


@pytest.fixture(scope="module")
def sequence(tmp_path_factory):
    root = tmp_path_factory.mktemp("live") / "seq"
    rig = _rig()
    rng = np.random.default_rng(0)
    with SequenceWriter(root, rig) as w:
        for i in range(12):
            clouds = {"node0": np.c_[rng.uniform(-20, 20, (430 + i, 3)), rng.uniform(0, 1, 430 + i)].astype(np.float32),
                      "node1": np.c_[rng.uniform(-20, 20, (250, 3)), rng.uniform(0, 1, 250)].astype(np.float32)}
            img = np.full((120, 160, 3), 20 * i, np.uint8)
            w.write(SensorFrame(i, 1_700_000_000_000_000 + 100_000 * i, clouds, {"cam0": img}, rig))
    return root


def _port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_windows_hold_the_recorded_frames(sequence):
    rig, frames = dataset_frames(sequence)
    port = _port()
    emu = RigEmulator(rig, frames, discovery=("127.0.0.1", port), t0_s=time.time() + 1.5)
    data = emu.live_section(port)
    data["latency_ms"] = 300
    live = LiveRig(rig, live_from_dict(data, rig))
    live.start()
    th = threading.Thread(target=emu.run, daemon=True)
    th.start()
    try:
        windows = list(live.windows(until_s=emu.t0_ns / 1e9 + 1.6))
    finally:
        live.stop()
        emu.close()
    from perception.io.dataset import open_dataset

    ds = open_dataset(sequence)
    got = {emu.frame_index(w.t_start_us): w for w in windows}
    assert all(k in got for k in range(12))  # every window released, in order
    exact = 0
    for k in range(12):
        w, ref = got[k], ds.frame(k)
        assert set(w.clouds) <= {"node0", "node1"}
        if all(n in w.clouds and len(w.clouds[n]) == len(ref.clouds[n]) for n in ref.clouds):
            exact += 1
            # mm and 1/255 quantisation, the node's points in the recorded order
            np.testing.assert_allclose(w.clouds["node1"][:, :3], ref.clouds["node1"][:, :3], atol=6e-4)
            np.testing.assert_allclose(w.clouds["node1"][:, 3], ref.clouds["node1"][:, 3], atol=2.5e-3)
        if "cam0" in w.images:  # kept as JPEG until the window becomes a frame
            img = live.to_frame(w).images["cam0"]
            assert img.shape == (120, 160, 3)
            assert abs(float(img.mean()) - 20 * k) < 3
    assert exact >= 10  # a loaded machine may make a window late; none is ever mixed
    assert sum("cam0" in got[k].images for k in range(12)) >= 10
    health = {(n, lab.get("sensor", "")): v for n, lab, v in live.health()}
    assert health[("live_sensor_connected", "cam0")] == 1.0 or health[("live_sensor_frames_total", "cam0")] >= 10
    assert health[("live_windows_total", "")] >= 12


def _rig_file(tmp_path, live: dict) -> str:
    data = rig_to_dict(_rig())
    data["live"] = live
    p = tmp_path / "rig.yaml"
    p.write_text(yaml.safe_dump(data))
    return str(p)


@pytest.mark.parametrize("live,field", [
    ({"units": [{"serial": "A", "node": "node0", "colour": 1}]}, "live.units[0].colour"),
    ({"bind": "10.0.0.300"}, "live.bind"),
    ({"discovery_port": 70000}, "live.discovery_port"),
    ({"units": [{"serial": "A", "node": "node9"}]}, "live.units[0].node"),
    ({"units": [{"serial": "A", "node": "node0"}, {"serial": "A", "node": "node1"}]}, "live.units[1].serial"),
    ({"cameras": [{"id": "cam0", "url": "http://:80/x"}]}, "live.cameras[0].url"),
    ({"cameras": [{"id": "cam0", "url": "ftp://host/x"}]}, "live.cameras[0].url"),
    ({"cameras": [{"id": "cam0", "url": "tcp://10.0.0.5"}]}, "live.cameras[0].url"),
    ({"cameras": [{"id": "camX", "url": "http://h/x"}]}, "live.cameras[0].id"),
    ({"latency": 1}, "live.latency"),
])
def test_bad_live_section_names_the_field(tmp_path, live, field):
    from server.source import make_source

    with pytest.raises(ConfigError) as exc:
        make_source(f"live:{_rig_file(tmp_path, live)}")
    msg = str(exc.value)
    assert field in msg and "\n" not in msg
    with pytest.raises(ConfigError):
        live_from_dict(live, _rig())


def test_serve_live_source_runs_perception_and_publishes_health(tmp_path, sequence):
    from server.metrics import Metrics
    from server.source import make_source

    rig, frames = dataset_frames(sequence, loop=True)
    port = _port()
    emu = RigEmulator(rig, frames, discovery=("127.0.0.1", port), t0_s=time.time() + 1.0)
    section = emu.live_section(port)
    src = make_source(f"live:{_rig_file(tmp_path, section)}")
    metrics = Metrics()
    src.attach_metrics(metrics)
    th = threading.Thread(target=emu.run, kwargs={"seconds": 3.0}, daemon=True)
    th.start()
    try:
        states = src.states()
        got = [next(states) for _ in range(8)]
    finally:
        src.close()
        emu.close()
    ids = [s.frame_id for s in got]
    # in order and never repeated; the source hands perception the latest window only, so a step slowed by a
    # loaded machine skips windows (counted in the metrics) instead of lagging behind the sensors
    assert len(ids) == 8 and np.all(np.diff(ids) > 0), ids
    assert np.all(np.diff([s.t_capture_us for s in got]) > 0)
    text = metrics.render()
    assert 'live_sensor_packets_total{kind="lidar",sensor="EMU00U000000000"}' in text.replace(", ", ",")
    assert "live_windows_total" in text


def test_record_raw_writes_a_sequence_and_lvx(tmp_path, sequence):
    import argparse

    from perception.io.dataset import open_dataset
    from perception.io.lvx import read_lvx
    from perception.tools.live.cli_record import rpy_deg
    from perception.tools.live.cli_record import run as record

    r = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])  # yaw +90 deg
    np.testing.assert_allclose(rpy_deg(r), (0.0, 0.0, 90.0), atol=1e-9)
    rig, frames = dataset_frames(sequence, loop=True)
    port = _port()
    emu = RigEmulator(rig, frames, discovery=("127.0.0.1", port), t0_s=time.time() + 0.5)
    path = _rig_file(tmp_path, {**emu.live_section(port), "latency_ms": 300})
    th = threading.Thread(target=emu.run, kwargs={"seconds": 2.5}, daemon=True)
    th.start()
    out = tmp_path / "rec"
    try:
        assert record(argparse.Namespace(rig=path, out=str(out), seconds=2.0, no_lvx=False, json=False)) == 0
    finally:
        emu.stop()
        th.join(timeout=5)
        emu.close()
    ds = open_dataset(out)
    lvx = read_lvx(out / "lidar.lvx")
    assert len(ds) >= 15 and len(lvx.frames) == len(ds)
    full = [i for i in range(len(ds)) if set(ds.point_counts(i)) == {"node0", "node1"}]
    assert len(full) >= 5  # the units connect within about a second of the first broadcast
    i = full[-1]
    np.testing.assert_allclose(lvx.frames[i].points[1][:, :3], ds.frame(i).clouds["node1"][:, :3], atol=6e-4)
