"""2D-pose sources: BlazePose -> body-15 mapping, crops, the worker protocol's errors, the pipeline hook, and
MediaPipe itself on the real BasketBall sample (skipped only without the mediapipe venv)."""

import json
import sys
from pathlib import Path

import numpy as np
import pytest

from perception.cli import main
from perception.errors import ConfigError, PipelineError
from perception.geometry.courts import get_court
from perception.pipeline import Pipeline, PipelineOptions
from perception.pose.config import PoseConfig
from perception.pose.pose2d_source import (
    MP33_TO_BODY15,
    FramePose2D,
    MediaPipePose2D,
    Pose2DSource,
    crop_to_image,
    crop_windows,
    extract_crops,
    flip_left_right,
    grown_rects,
    landmarks_to_body15,
    make_pose2d_source,
    mediapipe_python,
    resolve_left_right,
    resolve_left_right_by_id,
    track_rects,
)
from perception.skeleton import JOINT_NAMES
from perception.tools.pose.cli_pose2d import _references, agreement
from perception.types import GroundTruth, SensorFrame, Track, Tracks, TrackStatus

HAS_VENV = Path(mediapipe_python()).exists()
J = {n: i for i, n in enumerate(JOINT_NAMES)}


def test_landmark_mapping_names_midpoints_and_visibility():
    lm = np.zeros((2, 33, 5))
    lm[..., 0] = np.arange(33) / 100.0  # x = landmark index / 100
    lm[..., 1] = 1.0 - np.arange(33) / 100.0
    lm[..., 3] = np.linspace(0.0, 1.0, 33)  # visibility
    lm[1, :, 3] = 2.0  # out-of-range visibility is clipped
    out = landmarks_to_body15(lm)
    assert out.shape == (2, 15, 3)
    for name, k in MP33_TO_BODY15.items():
        assert out[0, J[name], 0] == pytest.approx(k / 100.0)
        assert out[0, J[name], 2] == pytest.approx(lm[0, k, 3])
    assert out[0, J["l_shoulder"], 0] == pytest.approx(0.11)
    assert out[0, J["r_ankle"], 0] == pytest.approx(0.28)
    assert out[0, J["neck"], 0] == pytest.approx(0.115) and out[0, J["neck"], 1] == pytest.approx(1 - 0.115)
    assert out[0, J["mid_hip"], 0] == pytest.approx(0.235)
    assert out[0, J["neck"], 2] == pytest.approx(0.5 * (lm[0, 11, 3] + lm[0, 12, 3]))
    assert np.all(out[1, :, 2] == 1.0)
    with pytest.raises(ValueError, match="33"):
        landmarks_to_body15(np.zeros((17, 4)))


@pytest.mark.parametrize("scale", [1.0, 0.25])
def test_crop_and_back_to_full_image_pixels(scale):
    full_w, full_h = 800, 600
    img = np.zeros((int(full_h * scale), int(full_w * scale), 3), np.uint8)
    dot = np.array([30.0, 200.0])  # full-resolution px, near the left border
    img[int(dot[1] * scale), int(dot[0] * scale)] = 255
    rects = np.array([[10.0, 100.0, 90.0, 300.0]])  # window reaches past the image's left edge
    win = crop_windows(rects, 0.15)
    assert win[0, 2] == pytest.approx(200 * 1.3)
    assert win[0, 0] < 0
    crop = extract_crops(img, win, 256, scale)
    assert crop.shape == (1, 256, 256, 3)
    yx = np.unravel_index(np.argmax(crop[0, ..., 0]), crop.shape[1:3])
    pose = np.zeros((1, 15, 3))
    pose[0, :, 0], pose[0, :, 1], pose[0, :, 2] = (yx[1] + 0.5) / 256, (yx[0] + 0.5) / 256, 0.7
    back = crop_to_image(pose, win)
    assert np.abs(back[0, 0, :2] - dot).max() < 1.5 / scale
    assert back[0, 0, 2] == 0.7


def test_mask_blacks_out_a_bystander_beside_a_narrow_box():
    img = np.full((400, 400, 3), 200, np.uint8)
    rects = np.array([[180.0, 100.0, 220.0, 300.0]])  # narrow: the square crop reaches x 70..330
    win = crop_windows(rects, 0.1)
    crop = extract_crops(img, win, 128, keep=grown_rects(rects, 0.1))[0]
    cols = np.flatnonzero(crop[64, :, 0] > 0)
    lo, hi = (cols[0], cols[-1]) if len(cols) else (0, -1)
    x_lo, x_hi = win[0, 0] + lo * win[0, 2] / 128, win[0, 0] + (hi + 1) * win[0, 2] / 128
    assert x_lo == pytest.approx(160, abs=3) and x_hi == pytest.approx(240, abs=3)
    assert crop[:, :5].max() == 0 and crop[:, -5:].max() == 0


def test_track_rects_are_the_projected_boxes(rig, skeletons):
    boxes = np.array([[s[:, 0].mean(), s[:, 1].mean(), 0.9, 0.6, 0.6, 1.8, 0.0] for s in skeletons])
    rects = track_rects(rig.cameras, boxes)
    assert set(rects) == {c.camera_id for c in rig.cameras}
    for cam in rig.cameras:
        r, ok = rects[cam.camera_id]
        for k in np.flatnonzero(ok):
            uv = cam.project(skeletons[k])
            inside = ((uv[:, 0] >= r[k, 0]) & (uv[:, 0] <= r[k, 2])
                      & (uv[:, 1] >= r[k, 1]) & (uv[:, 1] <= r[k, 3]))
            assert inside.mean() > 0.9


@pytest.mark.parametrize("pattern", [(0, 0, 0, 0), (0, 1, 1, 0), (1, 0, 0, 0), (1, 1, 1, 1), (1, 1, 0, 1)])
def test_left_right_swaps_are_undone_across_views(rig, skeletons, project_all, pattern):
    rng = np.random.default_rng(3)
    exact = project_all(rig, skeletons).astype(np.float64)  # (P, V, 15, 3)
    for p in range(len(skeletons)):
        clean = exact[p].copy()
        clean[..., :2] += rng.normal(0, 0.5, clean[..., :2].shape)  # ~0.5 px on 512-px-wide views
        swapped = np.stack([flip_left_right(v) if f else v for v, f in zip(clean, pattern, strict=True)])
        fixed, flipped = resolve_left_right(swapped, rig.cameras)
        assert flipped.astype(int).tolist() == list(pattern)  # a mirror in every view: undone by the nose
        assert np.allclose(fixed, clean)


def test_left_right_by_id_leaves_single_views_alone(rig, skeletons, project_all):
    exact = project_all(rig, skeletons).astype(np.float64)
    c0, c1 = rig.cameras[0].camera_id, rig.cameras[1].camera_id
    pose2d = {c0: np.stack([exact[0, 0], exact[1, 0]]), c1: np.stack([flip_left_right(exact[0, 1])])}
    fixed, count = resolve_left_right_by_id(pose2d, {c0: np.array([5, 6]), c1: np.array([5])}, rig.cameras)
    assert count == 1 and np.allclose(fixed[c1][0], exact[0, 1]) and np.allclose(fixed[c0], pose2d[c0])
    assert pose2d[c1][0, 3, 0] == flip_left_right(exact[0, 1])[3, 0]  # the input is not changed


def test_source_factory_and_frame_pass_through(rig):
    src = make_pose2d_source("frame")
    assert isinstance(src, FramePose2D) and isinstance(src, Pose2DSource)
    poses = {rig.cameras[0].camera_id: np.ones((2, 15, 3))}
    frame = SensorFrame(0, 0, {}, {}, rig, pose2d=poses)
    assert src.detect(frame, {}) is poses
    assert isinstance(make_pose2d_source("mediapipe", python="/nowhere/python"), MediaPipePose2D)
    with pytest.raises(ConfigError, match="pose.pose2d_source"):
        make_pose2d_source("openpose")
    with pytest.raises(ConfigError, match="margin"):
        MediaPipePose2D(margin=-1)


def test_missing_venv_names_how_to_create_it(rig, monkeypatch):
    monkeypatch.setenv("COURTSIDE_MEDIAPIPE_PYTHON", "/nowhere/bin/python")
    assert mediapipe_python() == "/nowhere/bin/python"
    src = MediaPipePose2D()
    img = np.zeros((100, 100, 3), np.uint8)
    cam_id = rig.cameras[0].camera_id
    frame = SensorFrame(0, 0, {}, {cam_id: img}, rig)
    with pytest.raises(PipelineError, match=r"no mediapipe interpreter at /nowhere/bin/python.*"
                       r"python3 -m venv \.venv-mediapipe.*mediapipe==0\.10\.21"):
        src.detect(frame, {cam_id: np.array([[10.0, 10.0, 60.0, 90.0]])})
    # nothing to crop: no worker is needed
    assert src.detect(frame, {cam_id: np.zeros((0, 4))})[cam_id].shape == (0, 15, 3)


def test_worker_that_cannot_start_reports_its_stderr():
    # our own interpreter has no mediapipe: the worker dies at import and the error carries its stderr
    src = MediaPipePose2D(python=sys.executable, timeout_s=30)
    try:
        import mediapipe  # noqa: F401
        pytest.skip("mediapipe is importable in the main environment")
    except ImportError:
        pass
    with pytest.raises(PipelineError, match=r"mediapipe worker exited \(code 1\).*mediapipe"):
        src.start()
    src.close()


def test_pipeline_uses_the_configured_source(rig, skeletons, project_all):
    class Recorder:
        name = "recorder"

        def __init__(self):
            self.calls = []

        def detect(self, frame, boxes):
            self.calls.append(boxes)
            p2d = project_all(rig, skeletons)  # (P, V, 15, 3): exact 2D poses
            return {c.camera_id: p2d[:, v] for v, c in enumerate(rig.cameras)}

        def close(self):
            self.calls.append("closed")

    cfg = PipelineOptions(pose="triangulation", appearance=False, stats=False, profiles=False)
    with pytest.raises(ConfigError, match="pose2d_source"):
        from perception.config import CourtsideConfig

        Pipeline(rig, get_court("basketball"), CourtsideConfig(pose=PoseConfig(pose2d_source="nope")), cfg)
    pipe = Pipeline(rig, get_court("basketball"), options=cfg)
    assert pipe.pose2d_source is None  # the default: the frame's own poses
    rec = Recorder()
    pipe.pose2d_source = rec
    tracks = Tracks(0, 0, [Track(i + 1, np.array([s[:, 0].mean(), s[:, 1].mean(), 0.9, 0.6, 0.6, 1.8, 0.0]),
                                 np.zeros(3), TrackStatus.CONFIRMED) for i, s in enumerate(skeletons)])
    frame = pipe._detect_pose2d(SensorFrame(0, 0, {}, {}, rig), tracks)
    assert set(rec.calls[0]) == {c.camera_id for c in rig.cameras}
    assert all(r.shape[1] == 4 for r in rec.calls[0].values())
    assert frame.pose2d[rig.cameras[0].camera_id].shape == (3, 15, 3)
    assert np.all(frame.pose2d_ids[rig.cameras[0].camera_id] == -1)
    poses = pipe.pose.step(frame, tracks)
    got = np.stack([poses.poses[i + 1].joints for i in range(3)])
    assert np.abs(got - skeletons).max() < 0.01  # triangulated from the source's poses
    pipe.close()
    assert rec.calls[-1] == "closed"


def test_agreement_counts_misses_as_wrong():
    ref = np.zeros((15, 3))
    ref[:, 1] = np.linspace(0, 100, 15)
    ref[:, 2] = 0.9
    close = ref.copy()
    close[:, 0] += 5.0  # 5 px off: inside 0.1 x 120 px
    far = ref.copy()
    far[:, 0] += 20.0  # inside 0.2 x 120 but not 0.1 x 120
    a = agreement([close, far, None], [ref, ref, ref])
    assert a["poses"] == 3 and a["matched"] == 2 and a["joints"] == 45
    assert a["pck@0.1"] == pytest.approx(1 / 3, abs=1e-3) and a["pck@0.2"] == pytest.approx(2 / 3, abs=1e-3)
    assert a["mean_px"] == pytest.approx(12.5) and a["per_joint_px"]["neck"] == pytest.approx(12.5)


def test_truth_references_are_projected_visible_players(rig, skeletons):
    cam = rig.cameras[0]
    gt = GroundTruth(0, 0, np.array([7, 8, 9]), np.zeros((3, 7)), skeletons, np.array([True, True, False]),
                     visibility={cam.camera_id: np.array([0.9, 0.2, 1.0])})
    ref, ids = _references(None, gt, cam, "truth", 0.5)
    assert ids.tolist() == [7]  # 8 is mostly hidden, 9 is off court
    assert np.allclose(ref[0, :, :2], cam.project(skeletons[0]))
    assert set(np.unique(ref[0, :, 2])) <= {0.0, 1.0}


@pytest.mark.skipif(not HAS_VENV,
                    reason="no mediapipe virtualenv (scripts/bootstrap.sh test makes .venv-mediapipe)")
def test_mediapipe_agrees_with_the_published_2d_poses(basketball_sample, tmp_path, capsys):
    out = tmp_path / "mp"
    rc = main(["pose2d", str(basketball_sample), "--estimator", "mediapipe", "--out", str(out),
               "--boxes", "pose2d", "--json"])
    assert rc == 0
    res = json.loads(capsys.readouterr().out)
    assert res["estimator"] == "mediapipe 0.10.21" and res["crops"] == 4
    a = res["agreement"]
    # measured 0.75 (3 of 4 views posed, every joint within 0.1 person heights; the 62-px-tall view fails)
    assert a["pck@0.2"] >= 0.5
    assert a["mean_px"] < 15.0  # measured 4.3 px
    # the output is a dataset again: the reader reads MediaPipe's poses back
    from perception.io.basketball import BasketballDataset

    frame = BasketballDataset(out).frame(0)
    assert len(frame.pose2d) == res["written"] >= 2
    for cid, p in frame.pose2d.items():
        assert p.shape == (1, 15, 3)
        assert frame.pose2d_ids[cid][0] == 1


@pytest.mark.skipif(not HAS_VENV,
                    reason="no mediapipe virtualenv (scripts/bootstrap.sh test makes .venv-mediapipe)")
def test_worker_refuses_a_bad_request_and_lives_on():
    with MediaPipePose2D() as src:
        with pytest.raises(PipelineError, match="refused the request.*crops must be"):
            src.estimate_crops(np.zeros((2, 8, 8), np.uint8))
        pose, found = src.estimate_crops(np.zeros((1, 64, 64, 3), np.uint8))  # a black crop: nobody
        assert pose.shape == (1, 15, 3) and not found[0] and np.all(pose == 0)
        assert src.version == "mediapipe 0.10.21"
    assert src._proc is None


def test_live_step_with_the_mirror_check_on_keeps_correct_poses(rig, skeletons, project_all):
    """The pose stage's 3D mirror check (on where a real estimator makes the 2D) runs in the live step and
    leaves poses whose 2D was right as they are, frame after frame."""
    from perception.config import CourtsideConfig

    cfg = PipelineOptions(pose="triangulation", appearance=False, stats=False, profiles=False)
    pipe = Pipeline(rig, get_court("basketball"), CourtsideConfig(pose=PoseConfig(mirror_check="on")), cfg)
    assert pipe.pose.mirror_on
    p2d = project_all(rig, skeletons)
    for k in range(4):
        tracks = Tracks(k, k * 100_000, [Track(i + 1, np.array([s[:, 0].mean(), s[:, 1].mean(), 0.9, 0.6, 0.6, 1.8,
                                                                  0.0]), np.zeros(3), TrackStatus.CONFIRMED)
                                         for i, s in enumerate(skeletons)])
        frame = SensorFrame(k, k * 100_000, {}, {}, rig,
                            pose2d={c.camera_id: p2d[:, v] for v, c in enumerate(rig.cameras)})
        poses = pipe.pose.step(frame, tracks)
        got = np.stack([poses.poses[i + 1].joints for i in range(3)])
        assert np.abs(got - skeletons).max() < 0.01
    pipe.close()
