"""OpenPose BODY25 and COCO-17 keypoint files as body-15 2D input."""

from __future__ import annotations

import json

import numpy as np
import pytest

from perception.errors import SensorFileError
from perception.pose.pose2d_files import Pose2DFiles, read_coco_json, read_openpose_json
from perception.pose.pose2d_source import make_pose2d_source
from perception.skeleton import J
from perception.types import SensorFrame


def _body25(seed=0):
    kp = np.random.default_rng(seed).uniform(100, 900, (25, 3))
    kp[:, 2] = 0.8
    return kp


def test_openpose_body25_maps_onto_body15(tmp_path):
    kp = _body25()
    kp[4, 2] = 0.0  # the right wrist missing
    f = tmp_path / "cam_000000000007_keypoints.json"
    f.write_text(json.dumps({"version": 1.3, "people": [{"pose_keypoints_2d": kp.ravel().tolist()}]}))
    p = read_openpose_json(f)
    assert p.shape == (1, 15, 3)
    np.testing.assert_allclose(p[0, J["neck"]], kp[1])
    np.testing.assert_allclose(p[0, J["l_ankle"]], kp[14])
    np.testing.assert_allclose(p[0, J["r_shoulder"]], kp[2])
    assert (p[0, J["r_wrist"]] == 0).all()


def test_coco17_results_and_mmpose_instances(tmp_path):
    coco = np.random.default_rng(1).uniform(100, 900, (17, 3))
    coco[:, 2] = 0.9
    coco[6, 2] = 0.0  # the right shoulder missing: no neck either
    (tmp_path / "a.json").write_text(json.dumps([{"image_id": 3, "keypoints": coco.ravel().tolist(), "score": 0.9}]))
    (tmp_path / "b.json").write_text(json.dumps({"instance_info": [
        {"keypoints": coco[:, :2].tolist(), "keypoint_scores": coco[:, 2].tolist()}]}))
    for name in ("a.json", "b.json"):
        p = read_coco_json(tmp_path / name)
        assert p.shape == (1, 15, 3)
        np.testing.assert_allclose(p[0, J["mid_hip"], :2], 0.5 * (coco[11, :2] + coco[12, :2]))
        np.testing.assert_allclose(p[0, J["l_wrist"]], coco[9])
        assert (p[0, J["neck"]] == 0).all() and (p[0, J["r_shoulder"]] == 0).all()


@pytest.mark.parametrize("content,reason", [
    ({"people": [{"pose_keypoints_2d": [0.0] * 54}]}, "54 values, expected 75"),
    ({"nobody": []}, "no 'people' list"),
    ("{not json", "not readable JSON"),
])
def test_bad_openpose_files_name_the_file(tmp_path, content, reason):
    f = tmp_path / "bad_000001_keypoints.json"
    f.write_text(content if isinstance(content, str) else json.dumps(content))
    with pytest.raises(SensorFileError, match=reason) as exc:
        read_openpose_json(f)
    assert "bad_000001_keypoints.json" in str(exc.value)


def test_a_folder_for_a_camera_the_rig_lacks_is_refused(tmp_path, rig):
    (tmp_path / "camera_9").mkdir()
    with pytest.raises(SensorFileError, match="camera_9.*does not have"):
        Pose2DFiles(tmp_path, rig, "openpose")


def test_files_feed_the_frame_and_the_pipeline_source(tmp_path, rig):
    cam = rig.cameras[1].camera_id
    (tmp_path / cam).mkdir()
    kp = _body25()
    (tmp_path / cam / f"{cam}_000000000004_keypoints.json").write_text(
        json.dumps({"people": [{"pose_keypoints_2d": kp.ravel().tolist()}] * 2}))
    files = Pose2DFiles(tmp_path, rig, "openpose")
    frame = SensorFrame(4, 0, {}, {}, rig)
    out = files.apply(frame)
    assert list(out.pose2d) == [cam] and out.pose2d[cam].shape == (2, 15, 3)
    src = make_pose2d_source(f"openpose:{tmp_path}", rig=rig)
    assert src.detect(frame, {})[cam].shape == (2, 15, 3)
    assert src.detect(SensorFrame(5, 0, {}, {}, rig), {}) == {}
