import numpy as np
import pytest

from perception.errors import SensorFileError, TruncatedFileError
from perception.io.cloud import PointCloud, read_points
from perception.io.ply import read_ply, write_ply


@pytest.fixture
def points():
    rng = np.random.default_rng(4)
    return np.c_[rng.uniform(-30, 30, (400, 3)), rng.uniform(0, 1, 400)]


@pytest.mark.parametrize("binary", [True, False])
@pytest.mark.parametrize("dtype", ["f4", "f8"])
def test_round_trip(tmp_path, points, binary, dtype):
    p = tmp_path / f"c_{binary}_{dtype}.ply"
    write_ply(p, points, binary=binary, dtype=dtype)
    cloud = read_ply(p)
    assert list(cloud.fields) == ["x", "y", "z", "intensity"]
    assert cloud.fields["x"].dtype == np.dtype(dtype)
    np.testing.assert_array_equal(cloud.fields["y"], points[:, 1].astype(dtype))
    assert read_points(p).shape == (400, 4)


def test_mixed_property_types_round_trip(tmp_path):
    n = 50
    cloud = PointCloud(fields={"x": np.linspace(-1, 1, n), "y": np.zeros(n, np.float32),
                               "z": np.arange(n, dtype=np.int16) - 20, "red": np.arange(n, dtype=np.uint8),
                               "label": np.arange(n, dtype=np.int32) * -3})
    for binary in (True, False):
        p = tmp_path / f"m{binary}.ply"
        write_ply(p, cloud, binary=binary)
        back = read_ply(p)
        for name, arr in cloud.fields.items():
            assert back.fields[name].dtype == arr.dtype
            np.testing.assert_array_equal(back.fields[name], arr)


def test_reads_paper_style_binary_doubles_with_faces_after(tmp_path):
    xyz = np.array([[26.59, -10.98, -1.19], [27.11, -10.37, 0.54]])
    header = ("ply\nformat binary_little_endian 1.0\ncomment Created by Open3D\nelement vertex 2\n"
              "property double x\nproperty double y\nproperty double z\nelement face 1\n"
              "property list uchar int vertex_indices\nend_header\n")
    p = tmp_path / "000000_001.ply"
    p.write_bytes(header.encode() + xyz.astype("<f8").tobytes() + bytes([3]) + np.arange(3, dtype="<i4").tobytes())
    np.testing.assert_array_equal(read_ply(p).xyzi()[:, :3], xyz.astype(np.float32))


def test_big_endian(tmp_path):
    xyz = np.array([[1.5, -2.0, 3.25]])
    p = tmp_path / "be.ply"
    p.write_bytes(b"ply\nformat binary_big_endian 1.0\nelement vertex 1\nproperty float x\nproperty float y\n"
                  b"property float z\nend_header\n" + xyz.astype(">f4").tobytes())
    np.testing.assert_array_equal(read_ply(p).xyzi()[0, :3], [1.5, -2.0, 3.25])


@pytest.mark.parametrize("binary", [True, False])
def test_truncated_raises(tmp_path, points, binary):
    p = tmp_path / "t.ply"
    write_ply(p, points, binary=binary)
    blob = p.read_bytes()
    p.write_bytes(blob[: len(blob) - len(blob) // 3])
    with pytest.raises(TruncatedFileError) as err:
        read_ply(p)
    assert err.value.path == str(p)
    p.write_bytes(blob[:20])
    with pytest.raises(TruncatedFileError, match="header"):
        read_ply(p)


def test_corrupt_raises(tmp_path):
    p = tmp_path / "bad.ply"
    p.write_bytes(b"PCD\n")
    with pytest.raises(SensorFileError, match="not a PLY"):
        read_ply(p)
    p.write_bytes(b"ply\nformat binary_middle_endian 1.0\nelement vertex 1\nproperty float x\nend_header\n")
    with pytest.raises(SensorFileError, match="format"):
        read_ply(p)
    p.write_bytes(b"ply\nformat ascii 1.0\nelement vertex 1\nproperty quad x\nend_header\n1\n")
    with pytest.raises(SensorFileError, match="property type"):
        read_ply(p)
    p.write_bytes(b"ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty float y\nend_header\n"
                  b"1 2\n1 zz\n")
    with pytest.raises(SensorFileError, match="not a number"):
        read_ply(p)
    p.write_bytes(b"ply\nformat ascii 1.0\nelement face 0\nproperty list uchar int v\nend_header\n")
    with pytest.raises(SensorFileError, match="no vertex"):
        read_ply(p)


def test_paper_sample_person_points(basketball_sample):
    files = sorted((basketball_sample / "points_ped").glob("*.ply"))
    assert len(files) == 6
    for f in files:
        cloud = read_ply(f)
        assert list(cloud.fields) == ["x", "y", "z"] and cloud.fields["x"].dtype == np.float64
        pts = cloud.xyzi()
        height = pts[:, 2].max() - pts[:, 2].min()
        assert 200 < len(pts) < 450 and 1.4 < height < 2.0  # REFERENCES.md: 239-412 points, 1.65-1.80 m
