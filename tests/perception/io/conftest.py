"""Tiny synthetic rigs, frames and ground truth for the io tests (no simulator)."""

from __future__ import annotations

import numpy as np
import pytest

from perception.geometry.camera import Camera, look_at_rotation
from perception.types import GroundTruth, LidarNode, Rig, SensorFrame


def _yaw(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def make_rig() -> Rig:
    nodes = (LidarNode("node0", _yaw(0.3), np.array([-16.0, -9.0, 4.0])),
             LidarNode("node1", _yaw(np.pi + 0.3), np.array([16.0, 9.0, 4.0]), model="mid40", units=1))
    cams = []
    for cid, eye in (("cam0", (-16.0, -10.0, 5.0)), ("cam1", (16.0, 10.0, 5.0))):
        eye = np.array(eye)
        R = look_at_rotation(eye, np.array([0.0, 0.0, 1.0]))
        K = np.array([[600.0, 0.0, 320.0], [0.0, 610.0, 240.0], [0.0, 0.0, 1.0]])
        cams.append(Camera(cid, K, R, -R @ eye, 640, 480, np.array([-0.05, 0.01, 0.001, -0.0005, 0.0])))
    return Rig("test-rig", "basketball", nodes, tuple(cams), 10.0)


def make_frame(rig: Rig, i: int, rng: np.random.Generator) -> tuple[SensorFrame, GroundTruth]:
    clouds = {}
    labels = {}
    for k, node in enumerate(rig.nodes):
        n = 500 + 37 * k + i
        pts = np.c_[rng.uniform(-20, 20, (n, 3)), rng.uniform(0, 255, n)].astype(np.float32)
        clouds[node.node_id] = pts
        labels[node.node_id] = rng.choice([-1, -2, 3, 7], n).astype(np.int32)
    images = {c.camera_id: rng.integers(0, 255, (c.height, c.width, 3), dtype=np.uint8) for c in rig.cameras}
    ids = np.array([3, 7], np.int64)
    centres = np.array([[2.0 + 0.1 * i, 1.0, 0.9], [-3.0, -2.0 - 0.1 * i, 0.95]])
    boxes = np.c_[centres, np.full(2, 0.6), np.full(2, 0.5), np.array([1.8, 1.9]), np.array([0.1, -0.4])]
    joints = centres[:, None, :] + rng.normal(0, 0.3, (2, 15, 3))
    pose2d = {c.camera_id: np.concatenate([rng.uniform(0, 600, (2, 15, 2)), rng.uniform(0, 1, (2, 15, 1))],
                                          axis=2) for c in rig.cameras}
    pose2d_ids = {c.camera_id: np.array([3, -1], np.int64) for c in rig.cameras}
    frame = SensorFrame(frame_id=100 + i, t_capture_us=1_700_000_000_000_000 + 100_000 * i, clouds=clouds,
                        images=images, rig=rig, pose2d=pose2d, pose2d_ids=pose2d_ids)
    gt = GroundTruth(frame_id=100 + i, t_capture_us=frame.t_capture_us, player_ids=ids, boxes=boxes, joints=joints,
                     on_court=np.array([True, False]),
                     boxes2d={c.camera_id: rng.uniform(0, 500, (2, 4)) for c in rig.cameras},
                     visibility={c.camera_id: rng.uniform(0, 1, 2) for c in rig.cameras}, point_labels=labels,
                     teams=np.array([0, 1], np.int64))
    return frame, gt


@pytest.fixture
def rig() -> Rig:
    return make_rig()


@pytest.fixture
def frames(rig):
    rng = np.random.default_rng(5)
    return [make_frame(rig, i, rng) for i in range(3)]


@pytest.fixture
def sequence_dir(tmp_path, rig, frames):
    from perception.io.sequence import SequenceWriter

    out = tmp_path / "seq"
    with SequenceWriter(out, rig, meta={"seed": 5, "motion": "test"}, image_ext=".png") as writer:
        for frame, gt in frames:
            writer.write(frame, gt)
    return out
