"""H.264 cameras through PyAV: the virtual camera (RTSP, MPEG-TS over TCP) -> AvReader -> rig-clock times;
files paced by their PTS; unreachable streams and absent devices counted, never a crash."""

from __future__ import annotations

import threading
import time

import numpy as np
import pytest

from perception.live.av_camera import AvImage, AvReader
from perception.live.camera import OpenCvReader, free_port, open_camera
from perception.live.virtual_h264 import VirtualH264Camera, nal_units, rtp_packets

LEVELS = [20 + 9 * k for k in range(25)]  # a frame's index in its brightness (H.264 keeps flat grey to ±2)


def _striped(k: int, h: int = 96, w: int = 128) -> np.ndarray:
    """An image showing ``k`` (0..63) in six stripes, dark for 0 and light for 1 (any codec keeps them)."""
    bits = [(k >> b) & 1 for b in range(6)]
    rows = np.repeat(np.array([220 if v else 30 for v in bits], np.uint8), h // 6)
    return np.repeat(rows[:, None], w, axis=1)[:, :, None].repeat(3, axis=2)


def _wait(cond, timeout=8.0):
    end = time.time() + timeout
    while time.time() < end and not cond():
        time.sleep(0.02)
    return cond()


def _index(image: np.ndarray) -> int:
    """The number ``_striped`` drew."""
    h = image.shape[0] // 6
    return sum(int(image[b * h:(b + 1) * h].mean() > 125) << b for b in range(6))


@pytest.mark.parametrize("protocol", ["rtsp", "http"])  # (tcp:// is the same MPEG-TS path as http)
def test_h264_frames_keep_their_capture_time_on_the_rig_clock(protocol):
    cam = VirtualH264Camera(protocol=protocol, fps=10)
    got = []
    reader = open_camera("cam0", cam.url, lambda c, t, im: got.append((t, im)))
    assert isinstance(reader, AvReader)
    reader.start()
    stamps: list[int] = []

    def send():
        for k in range(60):
            if len(got) >= 15 or cam.closed:
                return
            t = time.time_ns() - 20_000_000  # captured 20 ms before it is sent
            stamps.append(t // 1000)
            cam.publish(_striped(k), t)
            time.sleep(0.1)
    th = threading.Thread(target=send, daemon=True)
    th.start()
    try:
        assert _wait(lambda: len(got) >= 15, timeout=9), (len(got), reader.health)
    finally:
        reader.stop()
        cam.close()
        th.join()
    assert isinstance(got[0][1], AvImage) and got[0][1].decode().shape == (96, 128, 3)
    ks = [_index(im.decode()) for _t, im in got]
    assert ks == sorted(ks) and len(set(ks)) == len(ks)
    err = np.array([t - stamps[k] for (t, _im), k in zip(got, ks, strict=True)]) / 1000.0
    # PTS origin is the stream's own; the least latency is the offset: frames agree with capture to ms
    assert np.all(np.abs(err - np.median(err)) < 15), err
    assert abs(float(np.median(err))) < 40, err
    assert reader.health.errors == 0 and reader.health.frames == len(got) and reader.cpu_s > 0


@pytest.mark.parametrize("url", ["rtsp://127.0.0.1:{port}/stream", "tcp://127.0.0.1:{port}"])
def test_unreachable_stream_is_counted_and_logged_once(caplog, url):
    reader = open_camera("cam7", url.format(port=free_port()), lambda *a: None, retry_s=0.05)
    reader.start()
    assert _wait(lambda: reader.health.errors >= 3)
    reader.stop()
    assert not reader.health.connected and reader.health.frames == 0
    msgs = [r.getMessage() for r in caplog.records if "cam7" in r.getMessage()]
    assert len(msgs) == 1 and "\n" not in msgs[0] and "cannot open" in msgs[0]


def test_absent_v4l2_device_is_one_clear_line(caplog):
    reader = open_camera("cam8", "/dev/video97", lambda *a: None, retry_s=0.05)
    assert isinstance(reader, OpenCvReader)
    reader.start()
    assert _wait(lambda: reader.health.errors >= 2)
    reader.stop()
    msgs = [r.getMessage() for r in caplog.records if "cam8" in r.getMessage()]
    assert len(msgs) == 1 and "no such video device /dev/video97" in msgs[0]


def test_a_video_file_is_paced_by_its_pts(tmp_path):
    import av

    path = tmp_path / "clip.mp4"
    with av.open(str(path), "w") as out:
        s = out.add_stream("libx264", rate=20)
        s.width, s.height, s.pix_fmt = 64, 48, "yuv420p"
        for k in range(8):
            frame = av.VideoFrame.from_ndarray(np.full((48, 64, 3), LEVELS[k], np.uint8), format="bgr24")
            frame.pts = k
            out.mux(s.encode(frame))
        out.mux(s.encode(None))
    got = []
    reader = open_camera("cam9", str(path), lambda c, t, im: got.append((t, time.time())))
    reader.start()
    assert _wait(lambda: len(got) >= 8)
    reader.stop()
    t = np.array([g[0] for g in got[:8]]) / 1e6
    wall = np.array([g[1] for g in got[:8]])
    np.testing.assert_allclose(np.diff(t), 0.05, atol=0.002)  # 20 frames/s of PTS
    assert wall[-1] - wall[0] > 0.3  # sent at its own pace, not as fast as it reads


def test_rtp_packetisation_fragments_and_marks_the_access_unit():
    big = bytes([0x65]) + bytes(range(256)) * 12  # an IDR slice of 3,073 bytes
    au = b"\x00\x00\x00\x01" + bytes([0x67, 1, 2]) + b"\x00\x00\x01" + big
    nals = nal_units(au)
    assert [len(n) for n in nals] == [3, len(big)]
    pkts = rtp_packets(nals, seq=65535, ts=90_000, ssrc=7, mtu=1400)
    assert len(pkts) == 1 + 3
    assert [int.from_bytes(p[2:4], "big") for p in pkts] == [65535, 0, 1, 2]  # the sequence wraps
    assert [p[1] & 0x80 for p in pkts] == [0, 0, 0, 0x80]  # the marker on the unit's last packet
    fu = pkts[1:]
    assert all(p[12] == (0x65 & 0xE0) | 28 for p in fu)
    assert [p[13] & 0xC0 for p in fu] == [0x80, 0, 0x40] and all(p[13] & 0x1F == 5 for p in fu)
    assert b"".join(p[14:] for p in fu) == big[1:]


def test_rig_emulator_h264_cameras_land_in_their_windows():
    from perception.geometry.camera import Camera
    from perception.live.rig_emulator import RigEmulator
    from perception.live.rigconfig import live_from_dict
    from perception.live.source import LiveRig
    from perception.types import Rig, SensorFrame

    cam = Camera("cam0", np.array([[100.0, 0, 32], [0, 100.0, 24], [0, 0, 1]]), np.eye(3), np.zeros(3), 64, 48,
                 np.zeros(5))
    rig = Rig("cam-only", "basketball", (), (cam,), 10.0)
    import cv2

    frames = iter([(SensorFrame(k, 0, {}, {}, rig),
                    {"cam0": cv2.imencode(".jpg", _striped(k, 48, 64))[1].tobytes()})
                   for k in range(30)])
    emu = RigEmulator(rig, frames, lidar=False, t0_s=time.time() + 1.2, camera_protocol="rtsp")
    data = emu.live_section(free_port())
    data["latency_ms"] = 250
    live = LiveRig(rig, live_from_dict(data, rig))
    live.start()
    th = threading.Thread(target=emu.run, daemon=True)
    th.start()
    try:
        windows = list(live.windows(until_s=emu.t0_ns / 1e9 + 3.2))
    finally:
        live.stop()
        emu.close()
    seen = []
    for w in windows:
        k = emu.frame_index(w.t_start_us)
        if "cam0" in w.images and 0 <= k < 30:
            img = live.to_frame(w).images["cam0"]
            assert img.shape == (48, 64, 3) and _index(img) == k  # the image of that window, no other
            seen.append(k)
    # the stream's first second goes to FFmpeg's probe and the clock's warm-up; then every window has its image
    assert len(seen) >= 16 and set(range(14, 30)) <= set(seen), seen
