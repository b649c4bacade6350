import struct

import numpy as np
import pytest

from perception.errors import SensorFileError, TruncatedFileError
from perception.io.lvx import LVX_MAGIC, LvxDevice, LvxFrame, read_lvx, write_lvx


def _frames(rng, n_frames=3):
    frames = []
    for i in range(n_frames):
        a = np.c_[rng.uniform(-60, 60, (250, 3)), rng.integers(0, 256, 250)]  # 2.5 packages
        b = np.c_[rng.uniform(-5, 5, (300, 3)), rng.integers(0, 256, 300)]
        a[0, :3] = [-0.001, -12.345, -1.5]  # small negative values (the PyPI reader reads them unsigned)
        frames.append(LvxFrame(i, {0: a, 3: b}, timestamp_ns=1_000_000_000 + 50_000_000 * i))
    return frames


@pytest.fixture
def lvx_file(tmp_path):
    devices = [LvxDevice(0, "0TFDG3B006H2Z11", device_type=1, extrinsic_enable=True, rpy_deg=(1.0, -2.0, 90.0),
                         xyz_m=(1.0, 2.0, 3.5)), LvxDevice(3, "1HDDG8M00100191")]
    frames = _frames(np.random.default_rng(2))
    p = tmp_path / "fixture.lvx"
    write_lvx(p, devices, frames, frame_duration_ms=50)
    return p, devices, frames


def test_layout_is_the_sdk_one(lvx_file):
    p, devices, frames = lvx_file
    blob = p.read_bytes()
    assert blob[:16] == b"livox_tech".ljust(16, b"\0")
    assert tuple(blob[16:20]) == (1, 1, 0, 0)
    assert struct.unpack_from("<I", blob, 20)[0] == LVX_MAGIC
    assert struct.unpack_from("<IB", blob, 24) == (50, 2)
    first_frame = 24 + 5 + 2 * 59
    cur, nxt, idx = struct.unpack_from("<3Q", blob, first_frame)
    assert (cur, idx) == (first_frame, 0)
    # frame 0: device 0 -> 3 packages, device 3 -> 3 packages, each 19 + 100 * 13 bytes
    assert nxt - cur == 24 + 6 * (19 + 1300)
    dev, _, _, _, _, err, ts_type, data_type = struct.unpack_from("<5BI2B", blob, first_frame + 24)
    assert (dev, err, ts_type, data_type) == (0, 0, 0, 0)
    x, y, z, r = struct.unpack_from("<3iB", blob, first_frame + 24 + 19)
    np.testing.assert_array_equal([x, y, z, r], np.r_[np.round(frames[0].points[0][0, :3] * 1000),
                                                      frames[0].points[0][0, 3]])
    assert len(blob) == struct.unpack_from("<3Q", blob, cur + (nxt - cur) * 2)[1]


def test_round_trip(lvx_file):
    p, devices, frames = lvx_file
    f = read_lvx(p)
    assert f.frame_duration_ms == 50
    assert f.devices == tuple(devices)
    assert [fr.frame_index for fr in f.frames] == [0, 1, 2]
    for got, want in zip(f.frames, frames, strict=True):
        assert got.timestamp_ns == want.timestamp_ns
        assert sorted(got.points) == [0, 3]
        for dev in (0, 3):
            np.testing.assert_allclose(got.points[dev][:, :3], want.points[dev][:, :3], atol=0.0005 + 1e-6)
            np.testing.assert_array_equal(got.points[dev][:, 3], want.points[dev][:, 3])
    neg = f.frames[0].points[0][0]
    np.testing.assert_allclose(neg[:3], [-0.001, -12.345, -1.5], atol=1e-6)


def test_padding_kept_when_asked(lvx_file):
    p, _, _ = lvx_file
    f = read_lvx(p, drop_zeros=False)
    assert len(f.frames[0].points[0]) == 300 and not np.any(f.frames[0].points[0][250:, :3])


def test_mixed_data_types_slow_path(tmp_path):
    """A frame with a data_type 2 package (96 points, 14 B) and an IMU package (skipped)."""
    hdr = struct.pack("<16s4BI", b"livox_tech", 1, 1, 0, 0, LVX_MAGIC) + struct.pack("<IB", 50, 1)
    hdr += struct.pack("<16s16s3B6f", b"A", b"", 0, 1, 0, 0, 0, 0, 0, 0, 0)
    pts = np.zeros(96, [("x", "<i4"), ("y", "<i4"), ("z", "<i4"), ("r", "u1"), ("tag", "u1")])
    pts["x"], pts["y"], pts["z"], pts["r"] = np.arange(96) + 1, -np.arange(96) - 5, 7, 9
    body = struct.pack("<5BI2B8s", 0, 5, 0, 0, 0, 0, 0, 2, (123).to_bytes(8, "little")) + pts.tobytes()
    body += struct.pack("<5BI2B8s", 0, 5, 0, 0, 0, 0, 0, 6, bytes(8)) + bytes(24)
    start = len(hdr)
    blob = hdr + struct.pack("<3Q", start, start + 24 + len(body), 0) + body
    p = tmp_path / "mixed.lvx"
    p.write_bytes(blob)
    f = read_lvx(p)
    got = f.frames[0].points[0]
    assert len(got) == 96 and f.frames[0].timestamp_ns == 123
    np.testing.assert_allclose(got[:3, :3], [[0.001, -0.005, 0.007], [0.002, -0.006, 0.007], [0.003, -0.007, 0.007]])


def test_truncated_raises(lvx_file):
    p, _, _ = lvx_file
    blob = p.read_bytes()
    for cut in (10, 26, 24 + 5 + 40, len(blob) - 500, len(blob) - 1):
        p.write_bytes(blob[:cut])
        with pytest.raises(TruncatedFileError) as err:
            read_lvx(p)
        assert err.value.path == str(p) and err.value.reason


def test_corrupt_raises(lvx_file):
    p, _, _ = lvx_file
    blob = bytearray(p.read_bytes())
    bad = bytearray(blob)
    bad[:10] = b"velodyne!!"
    p.write_bytes(bytes(bad))
    with pytest.raises(SensorFileError, match="signature"):
        read_lvx(p)
    bad = bytearray(blob)
    bad[20:24] = b"\0\0\0\0"
    p.write_bytes(bytes(bad))
    with pytest.raises(SensorFileError, match="magic"):
        read_lvx(p)
    bad = bytearray(blob)
    bad[16:18] = bytes([1, 0])
    p.write_bytes(bytes(bad))
    with pytest.raises(SensorFileError, match="version"):
        read_lvx(p)
    bad = bytearray(blob)
    first = 24 + 5 + 2 * 59
    bad[first + 24 + 10] = 42  # data_type of the first package
    p.write_bytes(bytes(bad))
    with pytest.raises(SensorFileError, match="data_type 42"):
        read_lvx(p)
    bad = bytearray(blob)
    bad[first:first + 8] = struct.pack("<Q", 7)
    p.write_bytes(bytes(bad))
    with pytest.raises(SensorFileError, match="starts at byte 7"):
        read_lvx(p)


def test_writer_refuses_unknown_device(tmp_path):
    with pytest.raises(ValueError, match="device 5"):
        write_lvx(tmp_path / "x.lvx", [LvxDevice(0)], [LvxFrame(0, {5: np.zeros((3, 4))})])
