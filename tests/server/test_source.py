"""Live sources, ground truth -> tracks, events, basic stats, and a bad sensor file in the stream."""

from __future__ import annotations

import asyncio
import urllib.request

import numpy as np
import pytest

from perception.types import GroundTruth, LidarNode, Rig, SensorFrame, Track, Tracks, TrackStatus
from proto import courtside_pb2 as pb
from server.client import StreamClient
from server.events import EventDetector
from server.livestats import BasicStats
from server.local import LocalStream
from server.source import DatasetSource, GroundTruthConverter, SimulatedSource


def _gt(fid: int, t_us: int, xs) -> GroundTruth:
    p = len(xs)
    boxes = np.zeros((p, 7))
    boxes[:, 0] = xs
    boxes[:, 2] = 0.9
    return GroundTruth(fid, t_us, np.arange(1, p + 1), boxes, np.zeros((p, 15, 3)), np.ones(p, bool))


def test_ground_truth_converter_velocity_and_status():
    conv = GroundTruthConverter()
    conv.convert(_gt(0, 0, [0.0, 1.0]))
    tracks, poses = conv.convert(_gt(1, 100_000, [0.5, 1.0]))
    assert tracks.tracks[0].velocity[0] == pytest.approx(5.0) and tracks.tracks[1].velocity[0] == 0
    assert all(t.status == TrackStatus.CONFIRMED for t in tracks.tracks) and set(poses.poses) == {1, 2}


def test_event_detector_sequence():
    det = EventDetector()

    def step(statuses):
        tl = [Track(i, np.zeros(7), np.zeros(3), TrackStatus(s)) for i, s in statuses.items()]
        return [(e.type, e.player_id) for e in det.step(Tracks(0, 0, tl))]

    assert step({1: 0}) == []
    assert step({1: 1, 2: 1}) == [(pb.EVENT_TYPE_ENTERED, 1), (pb.EVENT_TYPE_ENTERED, 2)]
    assert step({1: 2, 2: 1}) == [(pb.EVENT_TYPE_LOST, 1)]
    assert step({1: 3, 2: 4}) == [(pb.EVENT_TYPE_REGAINED, 1), (pb.EVENT_TYPE_LEFT, 2)]
    assert step({2: 4}) == [(pb.EVENT_TYPE_LEFT, 1)]


def test_basic_stats_distance_and_speed():
    stats = BasicStats()
    for k in range(11):  # 1 m/s along x for 1 s
        box = np.array([k * 0.1, 0, 0.9, 0.5, 0.5, 1.8, 0])
        out = stats.step(Tracks(k, k * 100_000, [Track(3, box, np.zeros(3), TrackStatus.CONFIRMED)]))
    s = out[3]
    assert s.distance_m == pytest.approx(1.0) and s.playing_time_s == pytest.approx(1.0)
    assert s.top_speed_mps == pytest.approx(1.0) and s.mean_position[0] == pytest.approx(0.5)


def test_simulated_walkers_are_deterministic_and_on_court():
    a = [s.tracks.tracks[0].box.copy() for s in SimulatedSource(players=4, seconds=2, backend="walkers").states()]
    b = [s.tracks.tracks[0].box.copy() for s in SimulatedSource(players=4, seconds=2, backend="walkers").states()]
    assert len(a) == 20 and np.array_equal(np.stack(a), np.stack(b))
    assert np.all(np.abs(np.stack(a)[:, 0]) <= 14) and np.all(np.abs(np.stack(a)[:, 1]) <= 7.5)


def test_auto_backend_yields_players():
    src = SimulatedSource(players=4, seconds=1, backend="auto")
    states = list(src.states())
    assert states and len(states[-1].tracks.tracks) >= 1
    assert states[-1].poses.poses and next(iter(states[-1].poses.poses.values())).joints.shape == (15, 3)


def _write_sequence(root, frames: int = 8):
    from perception.io.sequence import SequenceWriter

    rig = Rig("test", "basketball", (LidarNode("n1", np.eye(3), np.zeros(3)),), (), rate_hz=10.0)
    rng = np.random.default_rng(0)
    with SequenceWriter(root, rig) as w:
        for k in range(frames):
            frame = SensorFrame(k, 1_000_000 + k * 100_000, {"n1": rng.normal(size=(50, 4)).astype(np.float32)},
                                {}, rig)
            w.write(frame, _gt(k, frame.t_capture_us, [float(k) * 0.1, -3.0]))


def test_bad_sensor_file_is_counted_in_metrics_and_skipped(tmp_path):
    root = tmp_path / "seq"
    _write_sequence(root)
    (root / "clouds" / "n1" / "000003.pcd").write_bytes(b"VERSION .7\nthis is not a pcd file\n")

    async def main():
        src = DatasetSource(root)
        src.info.rate_hz = 20.0
        async with LocalStream(src, keep=True) as s:
            async with StreamClient(s.url) as c:
                got = []
                try:
                    while True:
                        got.append((await c.next_frame(timeout=1.0)).frame.frame_id)
                except asyncio.TimeoutError:
                    pass
                while s.runner.alive:
                    await asyncio.sleep(0.02)
                text = await asyncio.to_thread(lambda: urllib.request.urlopen(s.http + "/metrics").read().decode())
        assert "courtside_bad_inputs_total 1" in text
        assert src.errors == 1 and len(s.published) == 7  # 8 frames, one skipped, the stream went on
        assert len(got) >= 3
        return got

    got = asyncio.run(main())
    assert got == sorted(got)


def test_a_source_slower_than_real_time_keeps_its_capture_intervals(tmp_path):
    # frames 100 ms apart, each taking 250 ms to make (a perception loop slower than real time): the stamped
    # capture times stay 100 ms apart, or speeds and distances of the recording would shrink 2.5x
    import time

    root = tmp_path / "seq"
    _write_sequence(root, frames=5)

    class SlowSource(DatasetSource):
        def states(self):
            for st in super().states():
                time.sleep(0.25)
                yield st

    async def main():
        src = SlowSource(root)
        async with LocalStream(src, keep=True) as s:
            while s.runner.alive:
                await asyncio.sleep(0.02)
            return [s.published[k].t_capture_us for k in sorted(s.published)]

    t = asyncio.run(main())
    assert len(t) == 5
    assert np.diff(t).tolist() == [100_000] * 4
    assert abs(t[0] - time.time() * 1e6) < 10e6  # on the wall clock (Unix epoch), not the sequence's clock


@pytest.mark.slow
def test_perception_source_streams_pipeline_output():
    from server.source import PerceptionSource

    src = PerceptionSource(players=4, seconds=1.0)
    states = list(src.states())
    assert len(states) + src.errors == 10 and states
    assert all(st.tracks.frame_id == st.frame_id for st in states)


def test_a_config_file_reaches_the_perception_loop():
    from perception.config import load_config
    from server.source import make_source

    src = make_source("sim", perception=True, seconds=1.0, config=load_config("tracking-cnn"))
    assert src.pipeline.config.tracking.encoder == "cnn"
    assert src.pipeline.config.tracking.bank_hold_m == 0.3
    assert make_source("sim", perception=True, seconds=1.0).pipeline.config.tracking.encoder == "histogram"


def test_the_simulated_team_sheet_reaches_the_tracker_unless_the_config_gives_one():
    import dataclasses

    from perception.config import CourtsideConfig
    from server.source import make_source

    src = make_source("sim", perception=True, seconds=1.0, players=6)
    assert src.pipeline.config.tracking.roster_size == 6 == len(src.sim.source.players)
    cfg = CourtsideConfig()
    cfg = dataclasses.replace(cfg, tracking=dataclasses.replace(cfg.tracking, roster_size=9))
    assert make_source("sim", perception=True, seconds=1.0, config=cfg).pipeline.config.tracking.roster_size == 9
    assert cfg.tracking.roster_size == 9 and CourtsideConfig().tracking.roster_size == 0  # nothing mutated
