import json

import numpy as np
import pytest

from perception.errors import SensorFileError, TruncatedFileError
from perception.io.dataset import open_dataset
from perception.io.sequence import SequenceDataset, SequenceWriter


def test_round_trip(sequence_dir, rig, frames):
    ds = open_dataset(sequence_dir)
    assert isinstance(ds, SequenceDataset) and ds.format == "courtside" and len(ds) == 3
    assert [c.camera_id for c in ds.rig.cameras] == ["cam0", "cam1"]
    np.testing.assert_array_equal(ds.rig.cameras[1].dist, rig.cameras[1].dist)
    np.testing.assert_array_equal(ds.rig.nodes[0].rotation, rig.nodes[0].rotation)
    meta = json.loads((sequence_dir / "meta.json").read_text())
    assert meta["frames"] == 3 and meta["seed"] == 5 and meta["motion"] == "test" and meta["ground_truth"]
    for i, (frame, gt) in enumerate(frames):
        got = ds.frame(i)
        assert (got.frame_id, got.t_capture_us) == (frame.frame_id, frame.t_capture_us)
        assert sorted(got.clouds) == sorted(frame.clouds)
        for nid, pts in frame.clouds.items():
            np.testing.assert_array_equal(got.clouds[nid], pts)
        for cid, img in frame.images.items():
            np.testing.assert_array_equal(got.images[cid], img)  # PNG: lossless
        for cid, pose in frame.pose2d.items():
            np.testing.assert_allclose(got.pose2d[cid], pose, rtol=1e-6, atol=1e-4)
            np.testing.assert_array_equal(got.pose2d_ids[cid], frame.pose2d_ids[cid])
        np.testing.assert_allclose(got.merged_cloud(), frame.merged_cloud(), atol=1e-5)
        g = ds.ground_truth(i)
        assert (g.frame_id, g.t_capture_us) == (gt.frame_id, gt.t_capture_us)
        for f in ("player_ids", "boxes", "joints", "on_court", "teams"):
            np.testing.assert_array_equal(getattr(g, f), getattr(gt, f))
        for f in ("boxes2d", "visibility", "point_labels"):
            want = getattr(gt, f)
            assert sorted(getattr(g, f)) == sorted(want)
            for k, v in want.items():
                np.testing.assert_array_equal(getattr(g, f)[k], v)
    assert [f.frame_id for f, _ in ds.iter_frames()] == [100, 101, 102] and ds.errors == []
    np.testing.assert_array_equal(ds.player_ids(), [3, 7])


def test_jpeg_images_and_frames_without_gt(tmp_path, rig, frames):
    out = tmp_path / "jpg"
    with SequenceWriter(out, rig) as writer:
        writer.write(frames[0][0])
        frames[1][0].pose2d.clear()
        writer.write(frames[1][0], frames[1][1])
    ds = open_dataset(out)
    assert ds.ground_truth(0) is None and ds.ground_truth(1) is not None
    assert ds.frame(1).pose2d == {}
    assert (out / "images" / "cam0" / "000000.jpg").is_file()
    img = ds.frame(0).images["cam1"]
    assert img.shape == (480, 640, 3)


def test_killed_writer_keeps_whole_frames(sequence_dir):
    index = sequence_dir / "frames.jsonl"
    lines = index.read_text().splitlines()
    index.write_text("\n".join(lines[:2]) + "\n" + lines[2][:25])
    assert len(open_dataset(sequence_dir)) == 2


def test_bad_frame_files_raise_and_are_skipped(sequence_dir):
    pcd = sequence_dir / "clouds" / "node1" / "000001.pcd"
    blob = pcd.read_bytes()
    pcd.write_bytes(blob[:-100])
    ds = open_dataset(sequence_dir)
    with pytest.raises(TruncatedFileError) as err:
        ds.frame(1)
    assert "000001.pcd" in str(err.value)
    gt = sequence_dir / "gt" / "000002.npz"
    gt.write_bytes(gt.read_bytes()[:50])
    with pytest.raises(SensorFileError, match="npz"):
        ds.ground_truth(2)
    got = [f.frame_id for f, _ in ds.iter_frames()]
    assert got == [100] and len(ds.errors) == 2
    with pytest.raises(IndexError):
        ds.frame(3)


def test_bad_meta_and_index(sequence_dir):
    (sequence_dir / "frames.jsonl").write_text('{"index": 0}\n{"index": 1, "t_capture_us": 5, "clouds": {}}\n')
    with pytest.raises(SensorFileError, match="line 1"):
        open_dataset(sequence_dir)
    (sequence_dir / "meta.json").write_text('{"format": "other"}')
    with pytest.raises(SensorFileError, match="format"):
        open_dataset(sequence_dir)


def test_writer_refuses_bad_input(tmp_path, rig, frames):
    frame, gt = frames[0]
    with SequenceWriter(tmp_path / "s", rig) as writer:
        frame.clouds["node9"] = frame.clouds["node0"]
        with pytest.raises(SensorFileError, match="node9"):
            writer.write(frame)
        del frame.clouds["node9"]
        gt.point_labels["node0"] = gt.point_labels["node0"][:-1]
        with pytest.raises(SensorFileError, match="point_labels"):
            writer.write(frame, gt)
    with pytest.raises(SensorFileError, match="already holds"):
        SequenceWriter(tmp_path / "s", rig)


def test_unknown_directory(tmp_path):
    with pytest.raises(SensorFileError, match="unknown dataset layout"):
        open_dataset(tmp_path)
    with pytest.raises(SensorFileError, match="not a dataset directory"):
        open_dataset(tmp_path / "nope")
