import numpy as np
import pytest

from perception.errors import SensorFileError, TruncatedFileError
from perception.io.images import VideoReader, decode_image, image_size, read_image, write_image, write_video


@pytest.fixture
def picture():
    y, x = np.mgrid[0:120, 0:160]
    return np.stack([x % 256, y * 2 % 256, (x + y) % 256], axis=2).astype(np.uint8)


def test_png_round_trip_is_exact(tmp_path, picture):
    p = tmp_path / "a.png"
    write_image(p, picture)
    np.testing.assert_array_equal(read_image(p), picture)
    assert image_size(p) == (160, 120)


def test_jpeg_round_trip_is_close(tmp_path, picture):
    p = tmp_path / "a.jpg"
    write_image(p, picture, jpeg_quality=95)
    back = read_image(p)
    assert back.shape == picture.shape and np.abs(back.astype(int) - picture).mean() < 4
    assert image_size(p) == (160, 120)


@pytest.mark.parametrize("suffix", [".jpg", ".png"])
def test_truncated_image_raises(tmp_path, picture, suffix):
    p = tmp_path / f"t{suffix}"
    write_image(p, picture)
    blob = p.read_bytes()
    p.write_bytes(blob[: len(blob) // 2])
    with pytest.raises(TruncatedFileError) as err:
        read_image(p)
    assert err.value.path == str(p)
    p.write_bytes(b"")
    with pytest.raises(TruncatedFileError, match="empty"):
        read_image(p)


def test_corrupt_image_raises(tmp_path, picture):
    p = tmp_path / "c.jpg"
    write_image(p, picture)
    blob = bytearray(p.read_bytes())
    blob[2:200] = bytes(198)  # wipe the JPEG tables, keep SOI and EOI
    p.write_bytes(bytes(blob))
    with pytest.raises(SensorFileError, match="corrupt"):
        read_image(p)
    p.write_bytes(b"GIF89a....")
    with pytest.raises(SensorFileError, match="not a JPEG or PNG"):
        read_image(p)
    with pytest.raises(SensorFileError, match="no such"):
        read_image(tmp_path / "missing.png")
    with pytest.raises(SensorFileError):
        decode_image(b"\xff\xd8 garbage \xff\xd9", "mem")


def test_video_round_trip(tmp_path, picture):
    frames = [np.roll(picture, 10 * i, axis=1) for i in range(6)]
    p = tmp_path / "v.avi"
    assert write_video(p, frames, fps=10) == 6
    with VideoReader(p) as video:
        assert (video.width, video.height, video.frame_count) == (160, 120, 6)
        got = list(video)
        assert len(got) == 6
        for a, b in zip(got, frames, strict=True):
            assert np.abs(a.astype(int) - b).mean() < 8
        assert np.abs(video.read(3).astype(int) - frames[3]).mean() < 8


def test_bad_video_raises(tmp_path):
    p = tmp_path / "bad.avi"
    p.write_bytes(b"RIFF nothing here")
    with pytest.raises(SensorFileError):
        VideoReader(p)
    with pytest.raises(SensorFileError, match="no such"):
        VideoReader(tmp_path / "none.avi")


def test_paper_sample_images(basketball_sample):
    p = basketball_sample / "images" / "camera" / "camera_0" / "00000.jpeg"
    assert image_size(p) == (2048, 1536)
    assert read_image(p).shape == (1536, 2048, 3)


def test_jpeg_with_a_trailer_after_eoi_reads(tmp_path, picture):
    p = tmp_path / "trailer.jpg"
    write_image(p, picture)
    p.write_bytes(p.read_bytes() + b"\0" * 100 + b"VENDOR-TRAILER")
    assert read_image(p).shape == picture.shape
