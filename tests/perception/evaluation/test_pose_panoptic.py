"""``courtside eval panoptic`` on a tiny committed CMU Panoptic subset (real calibration, real 3D)."""

from __future__ import annotations

import argparse
import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from perception.errors import SensorFileError
from perception.evaluation import pose_panoptic as pp

SEQ = Path(__file__).parent / "data" / "panoptic_tiny" / "160906_band1"


def _args(**kw) -> argparse.Namespace:
    p = argparse.ArgumentParser()
    pp.add_arguments(p)
    a = p.parse_args([str(SEQ)])
    for k, v in kw.items():
        setattr(a, k, v)
    return a


def test_real_people_stand_on_the_floor_and_project_into_the_real_cameras():
    cams = pp.read_panoptic_cameras(SEQ / "calibration_160906_band1.json", pp.VOXELPOSE_VIEWS)
    joints, ids = pp.read_panoptic_bodies(SEQ / "hdPose3d_stage1_coco19" / "body3DScene_00000168.json", 0.1)
    assert len(joints) == len(ids) >= 1
    # court frame: z up, feet near the floor, necks 0.8-1.9 m up (the band sits or stands)
    assert np.all(joints[:, [8, 14], 2] < 0.3) and np.all((joints[:, 0, 2] > 0.8) & (joints[:, 0, 2] < 1.9))
    p2d = pp.project_bodies(joints, cams, 0.0, np.random.default_rng(0))
    assert p2d[..., 2].mean() > 0.9  # nearly every joint inside every image
    box = pp.boxes_of(joints)
    assert np.all(box[:, 5] > joints[:, :, 2].max(1))


def test_triangulation_of_projected_truth_is_exact_and_noise_costs_millimetres():
    seqs = pp.load_sequences([str(SEQ)], pp.VOXELPOSE_VIEWS, 0.1, 0)
    clean = pp.score_row(None, seqs[0], 0.0, True, 0)
    noisy = pp.score_row(None, seqs[0], 4.0, True, 1)
    assert clean["samples"] >= 5 and clean["mpjpe_mm"] < 10.0
    assert clean["mpjpe_mm"] < noisy["mpjpe_mm"] < 30.0
    assert 0.0 <= noisy["calibration"]["ece"] <= 1.0


def test_command_json_with_the_camera_only_checkpoint(capsys):
    from perception.pose.model import WEIGHTS_DIR

    a = _args(model=[f"heatmaps={WEIGHTS_DIR / 'heatmaps.pt'}"], noise_px=[0.0], max_frames=2, json=True)
    assert pp.run(a) == 0
    out = json.loads(capsys.readouterr().out)
    rows = {r["row"]: r for r in out["rows"]}
    assert set(rows) == {"triangulation", "heatmaps"}
    assert np.isfinite(rows["heatmaps"]["mpjpe_mm"]) and rows["heatmaps"]["samples"] == rows["triangulation"]["samples"]


def test_bad_input_names_the_file(tmp_path):
    with pytest.raises(SensorFileError, match="calibration_"):
        pp.load_sequences([str(tmp_path)], pp.VOXELPOSE_VIEWS, 0.1, 0)
    with pytest.raises(SensorFileError, match="no camera '99_99'"):
        pp.read_panoptic_cameras(SEQ / "calibration_160906_band1.json", ("99_99",))
    seq = tmp_path / "s"
    shutil.copytree(SEQ, seq)
    (seq / "hdPose3d_stage1_coco19" / "body3DScene_00000168.json").write_text('{"bodies": [{"joints19": [1, 2]}]}')
    with pytest.raises(SensorFileError, match="19 x 4"):
        pp.load_sequences([str(seq)], pp.VOXELPOSE_VIEWS, 0.1, 0)
    from perception.errors import ConfigError
    from perception.pose.model import WEIGHTS_DIR

    with pytest.raises(ConfigError, match="only heatmaps-only"):
        pp.run(_args(model=[str(WEIGHTS_DIR / "fast.pt")]))
