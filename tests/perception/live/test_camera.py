"""The virtual MJPEG camera and the readers: camera time onto the rig clock, bad streams counted and retried."""

from __future__ import annotations

import socket
import threading
import time

import cv2
import numpy as np

from perception.live.av_camera import AvReader
from perception.live.camera import MjpegReader, VirtualCamera, free_port, open_camera


def _jpeg(v: int) -> bytes:
    return cv2.imencode(".jpg", np.full((48, 64, 3), v, np.uint8))[1].tobytes()


def _wait(cond, timeout=5.0):
    end = time.time() + timeout
    while time.time() < end and not cond():
        time.sleep(0.02)
    return cond()


def test_mjpeg_frames_carry_camera_time_onto_the_rig_clock():
    cam = VirtualCamera()
    got = []
    reader = open_camera("cam0", cam.url, lambda c, t, im: got.append((c, t, im)))
    assert isinstance(reader, MjpegReader)
    reader.start()
    try:
        assert _wait(lambda: cam.clients == 1)
        stamps = []
        for k in range(6):
            t = time.time_ns() - 30_000_000  # each frame was captured 30 ms before it is sent
            stamps.append(t // 1000)
            cam.publish(_jpeg(40 * k), t)
            time.sleep(0.06)
        assert _wait(lambda: len(got) == 6)
    finally:
        reader.stop()
        cam.close()
    # the parts come as JPEG, decoded when needed
    assert [round(float(im.decode().mean()) / 40) for _c, _t, im in got] == list(range(6))
    # the offset is measured from the least latency: frame times agree with their capture to a few ms
    err = np.array([t for _c, t, _im in got]) - np.array(stamps)
    assert np.all(np.abs(err - err[0]) < 20_000) and reader.health.frames == 6 and reader.health.errors == 0


def test_unreachable_and_broken_streams_are_counted_and_retried(caplog):
    dead = MjpegReader("cam1", f"http://127.0.0.1:{free_port()}/stream.mjpg", lambda *a: None, retry_s=0.05)
    dead.start()
    assert _wait(lambda: dead.health.errors >= 3)
    dead.stop()
    assert not dead.health.connected
    assert sum("cam1" in r.getMessage() for r in caplog.records) == 1  # logged once, counted every time

    srv = socket.socket()
    srv.bind(("127.0.0.1", 0))
    srv.listen(4)
    port = srv.getsockname()[1]

    def serve():  # not MJPEG, then a stream cut inside a frame
        for reply in (b"HTTP/1.0 200 OK\r\nContent-Type: text/html\r\n\r\nhello",
                      b"HTTP/1.0 200 OK\r\nContent-Type: multipart/x-mixed-replace; boundary=x\r\n\r\n"
                      b"--x\r\nContent-Type: image/jpeg\r\nContent-Length: 5000\r\n\r\n" + _jpeg(9)[:100]):
            try:
                conn, _ = srv.accept()
            except OSError:
                return
            conn.recv(4096)
            conn.sendall(reply)
            conn.close()
    th = threading.Thread(target=serve, daemon=True)
    th.start()
    bad = MjpegReader("cam2", f"http://127.0.0.1:{port}/stream.mjpg", lambda *a: None, retry_s=0.05)
    bad.start()
    assert _wait(lambda: bad.health.errors >= 2)
    bad.stop()
    srv.close()
    assert bad.health.frames == 0


def test_a_video_file_is_read_through_pyav(tmp_path):
    from perception.io.images import write_video

    path = tmp_path / "clip.avi"
    write_video(path, [np.full((48, 64, 3), 30 * k, np.uint8) for k in range(5)], fps=10)
    got = []
    reader = open_camera("cam3", str(path), lambda c, t, im: got.append(t))
    assert isinstance(reader, AvReader)
    reader.start()
    assert _wait(lambda: len(got) >= 4)
    reader.stop()
    assert reader.health.frames >= 4


def test_jpeg_kept_encoded_and_a_bad_one_left_out_of_its_frame():
    from perception.live.assembler import AssembledWindow
    from perception.live.camera import JpegImage
    from perception.live.rigconfig import CameraStream, LiveConfig
    from perception.live.source import LiveRig
    from perception.types import Rig

    good = _jpeg(80)
    assert JpegImage.looks_whole(good) and not JpegImage.looks_whole(good[: len(good) // 2])
    rig = Rig("r", "basketball", (), ())
    live = LiveRig(rig, LiveConfig(units=(), cameras=(CameraStream("cam0", "http://127.0.0.1:9/x"),
                                                      CameraStream("cam1", "http://127.0.0.1:9/y"))))
    bad = JpegImage(b"\xff\xd8" + b"\x00" * 64 + b"\xff\xd9")  # the markers of a JPEG, nothing inside
    w = AssembledWindow(0, 0, {}, {"cam0": JpegImage(good), "cam1": bad}, {"cam0": 0, "cam1": 0})
    frame = live.to_frame(w)
    assert list(frame.images) == ["cam0"] and round(float(frame.images["cam0"].mean()) / 40) == 2
    assert live.cameras[1].health.errors == 1 and live.decode_cpu_s > 0
