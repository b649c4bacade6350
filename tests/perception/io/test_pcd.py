import numpy as np
import pytest

from perception.errors import SensorFileError, TruncatedFileError
from perception.io.cloud import PointCloud, read_points
from perception.io.pcd import read_pcd, read_pcd_header, write_pcd

PAPER_HEADER = ("# .PCD v0.7 - Point Cloud Data file format\nVERSION 0.7\nFIELDS x y z intensity\nSIZE 4 4 4 4 \n"
                "TYPE F F F F \nCOUNT 1 1 1 1 \nWIDTH {n}\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS {n}\n"
                "DATA ascii\n")


@pytest.fixture
def points():
    rng = np.random.default_rng(3)
    pts = np.c_[rng.uniform(-40, 40, (1000, 3)), rng.uniform(0, 1, 1000)].astype(np.float32)
    pts[0, :3] = [-12.5, -0.001, -1.234]
    return pts


def test_paper_ascii_header_reads(tmp_path):
    rows = [(22.282131, -9.858582, -1.251582, 0.10196079313755035), (22.35585, -9.757697, -1.252475, 0.0745),
            (-3.5, 0.0, 2.0, 1.0)]
    text = PAPER_HEADER.format(n=3) + "".join(f"{a:.6f} {b:.6f} {c:.6f} {d}\n" for a, b, c, d in rows)
    p = tmp_path / "000000.pcd"
    p.write_text(text)
    cloud = read_pcd(p)
    assert list(cloud.fields) == ["x", "y", "z", "intensity"]
    np.testing.assert_allclose(cloud.xyzi(), np.array(rows, np.float32), rtol=0, atol=1e-6)
    h = read_pcd_header(p)
    assert (h.points, h.width, h.height, h.data) == (3, 3, 1, "ascii")


@pytest.mark.parametrize("data", ["binary", "ascii", "binary_compressed"])
def test_round_trip(tmp_path, points, data):
    p = tmp_path / f"c_{data}.pcd"
    write_pcd(p, points, data=data)
    out = read_pcd(p).xyzi()
    assert out.dtype == np.float32 and out.shape == points.shape
    np.testing.assert_array_equal(out, points)  # %.9g keeps float32 exact in ascii too
    assert read_points(p).shape == (1000, 4)


@pytest.mark.parametrize("data", ["binary", "ascii", "binary_compressed"])
def test_other_fields_are_kept(tmp_path, points, data):
    labels = np.arange(len(points), dtype=np.int32) - 500
    rgb = np.random.default_rng(0).integers(0, 255, (len(points), 3)).astype(np.uint8)
    t = np.linspace(0, 1, len(points))
    cloud = PointCloud.from_xyzi(points, extra={"label": labels, "rgb": rgb, "t": t})
    p = tmp_path / "extra.pcd"
    write_pcd(p, cloud, data=data)
    back = read_pcd(p)
    assert list(back.fields) == ["x", "y", "z", "intensity", "label", "rgb", "t"]
    np.testing.assert_array_equal(back.fields["label"], labels)
    assert back.fields["label"].dtype == np.int32
    np.testing.assert_array_equal(back.fields["rgb"], rgb)
    np.testing.assert_allclose(back.fields["t"], t, rtol=1e-15)
    h = read_pcd_header(p)
    assert h.types == ("F", "F", "F", "F", "I", "U", "F") and h.counts == (1, 1, 1, 1, 1, 3, 1)


def test_cloud_without_intensity(tmp_path):
    p = tmp_path / "xyz.pcd"
    p.write_text("VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 2\nHEIGHT 1\nPOINTS 2\n"
                 "DATA ascii\n1 2 3\n-4 -5 -6\n")
    np.testing.assert_array_equal(read_pcd(p).xyzi(), [[1, 2, 3, 0], [-4, -5, -6, 0]])


@pytest.mark.parametrize("data", ["binary", "ascii", "binary_compressed"])
def test_truncated_raises(tmp_path, points, data):
    p = tmp_path / "t.pcd"
    write_pcd(p, points, data=data)
    blob = p.read_bytes()
    p.write_bytes(blob[: len(blob) - len(blob) // 3])
    with pytest.raises(TruncatedFileError) as err:
        read_pcd(p)
    assert err.value.path == str(p) and err.value.reason


def test_truncated_header_raises(tmp_path):
    p = tmp_path / "h.pcd"
    p.write_text("VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\n")
    with pytest.raises(TruncatedFileError, match="header"):
        read_pcd(p)


def test_corrupt_files_raise(tmp_path, points):
    p = tmp_path / "bad.pcd"
    p.write_bytes(b"\x89PNG not a cloud\n")
    with pytest.raises(SensorFileError, match="not a PCD"):
        read_pcd(p)
    p.write_text(PAPER_HEADER.format(n=2) + "1 2 3 4\n1 2 oops 4\n")
    with pytest.raises(SensorFileError, match="line 2") as err:
        read_pcd(p)
    assert not isinstance(err.value, TruncatedFileError)
    p.write_text("VERSION 0.7\nFIELDS x y z\nSIZE 4 4\nTYPE F F F\nWIDTH 1\nPOINTS 1\nDATA binary\n")
    with pytest.raises(SensorFileError, match="SIZE"):
        read_pcd(p)
    p.write_text("VERSION 0.7\nFIELDS x\nSIZE 3\nTYPE F\nWIDTH 1\nPOINTS 1\nDATA binary\n")
    with pytest.raises(SensorFileError, match="unsupported TYPE"):
        read_pcd(p)
    p.write_text("VERSION 0.7\nFIELDS x\nSIZE 4\nTYPE F\nWIDTH 1\nPOINTS 1\nDATA zip\n")
    with pytest.raises(SensorFileError, match="DATA"):
        read_pcd(p)
    # compressed data whose LZF stream is damaged
    write_pcd(p, points, data="binary_compressed")
    blob = bytearray(p.read_bytes())
    start = blob.index(b"DATA binary_compressed\n") + len("DATA binary_compressed\n") + 8
    blob[start] = 0xFF  # a back reference before the start of the output
    blob[start + 1] = 0xFF
    p.write_bytes(bytes(blob))
    with pytest.raises(SensorFileError, match="LZF"):
        read_pcd(p)


def test_missing_file_names_it(tmp_path):
    with pytest.raises(SensorFileError, match="no such file") as err:
        read_pcd(tmp_path / "nope.pcd")
    assert "nope.pcd" in str(err.value)


def test_paper_sample_cloud(basketball_sample):
    cloud = read_pcd(basketball_sample / "points_pcd_roi" / "000000.pcd")
    pts = cloud.xyzi()
    assert len(pts) == read_pcd_header(basketball_sample / "points_pcd_roi" / "000000.pcd").points > 30000
    assert abs(np.median(pts[:, 2]) - (-1.23)) < 0.05  # the README: the floor is near z = -1.23
