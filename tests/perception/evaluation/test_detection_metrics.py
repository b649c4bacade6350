"""Detection metrics (matching, AP, close pairs, outside-court false positives), the evaluation loop
skipping a corrupt frame, and `courtside eval detection` on a written sequence."""

from __future__ import annotations

import json

import numpy as np
import pytest

from perception.cli import main
from perception.errors import PipelineError
from perception.evaluation.detection import (
    DetectionEvaluator,
    average_precision,
    evaluate_frames,
    match_frame,
)
from perception.geometry.courts import get_court
from perception.types import Detections, GroundTruth, LidarNode, Rig, SensorFrame

COURT = get_court("basketball")


def _boxes(xy):
    xy = np.asarray(xy, float).reshape(-1, 2)
    return np.c_[xy, np.full(len(xy), 0.9), np.full((len(xy), 2), 0.5), np.full(len(xy), 1.8), np.zeros(len(xy))]


def _gt(xy, fid=0):
    n = len(xy)
    return GroundTruth(fid, 0, np.arange(n), _boxes(xy), np.zeros((n, 15, 3)), np.ones(n, bool))


def _det(xy, scores, fid=0):
    return Detections(fid, 0, _boxes(xy), np.asarray(scores, float))


def test_match_frame_is_greedy_by_score_with_a_threshold_and_ignored_truth():
    gt = np.array([[0.0, 0.0], [3.0, 0.0], [20.0, 0.0]])
    det = np.array([[0.3, 0.0], [0.1, 0.0], [3.8, 0.0], [20.1, 0.0]])
    dm, gm, dist = match_frame(det, np.array([0.9, 0.5, 0.8, 0.7]), gt, 0.5, ignore=np.array([0, 0, 1], bool))
    assert dm.tolist() == [0, -1, -1, -2]  # the higher score takes the truth even though it is farther
    assert gm.tolist() == [0, -1, 3]
    assert dist[0] == pytest.approx(0.3)


def test_average_precision_hand_values():
    assert average_precision(np.array([0.9, 0.8]), np.array([True, True]), 2) == pytest.approx(1.0)
    # TP, FP, TP with 2 truths: precision 1 at recall 0.5, 2/3 at recall 1 -> 0.5 * 1 + 0.5 * 2/3
    assert average_precision(np.array([0.9, 0.8, 0.7]), np.array([True, False, True]), 2) == pytest.approx(5 / 6)
    assert average_precision(np.zeros(0), np.zeros(0, bool), 3) == 0.0


def test_evaluator_counts_close_pairs_and_false_positives_outside_the_court():
    ev = DetectionEvaluator(COURT, margin=1.0)
    gt = _gt([[0.0, 0.0], [0.6, 0.0], [5.0, 5.0], [0.0, 10.0]])  # a close pair; the last is far outside
    det = _det([[0.05, 0.0], [5.1, 5.0], [0.0, 9.0], [0.0, 10.1]], [0.9, 0.8, 0.7, 0.6])
    ev.add(det, gt, ms=2.0)
    rep = ev.report()
    assert rep.players == 3  # the one far outside the margin is ignored
    assert rep.recall["0.5"] == pytest.approx(2 / 3)
    assert rep.precision["0.5"] == pytest.approx(2 / 3)  # the box on the ignored truth does not count
    assert rep.close_pairs == 2 and rep.close_pair_recall == pytest.approx(0.5)
    assert rep.fp_outside_court == 1  # (0, 9) is outside the court and matches nobody
    assert rep.mean_center_error_m == pytest.approx(0.075)
    assert rep.ms_per_frame == pytest.approx(2.0)
    assert rep.close_pair_misses == {"merged": 0, "none_near": 1}  # the box at 0.05 is 0.55 m from (0.6, 0)


def test_a_missed_close_pair_player_under_its_partners_box_counts_as_merged():
    ev = DetectionEvaluator(COURT, margin=1.0)
    ev.add(_det([[0.25, 0.0]], [0.9]), _gt([[0.0, 0.0], [0.5, 0.0], [5.0, 0.0], [5.6, 0.0]]))
    rep = ev.report()
    assert rep.close_pairs == 4 and rep.close_pair_recall == pytest.approx(0.25)
    assert rep.close_pair_misses == {"merged": 1, "none_near": 2}


def _rig():
    return Rig("r", "basketball", (LidarNode("n0", np.eye(3), np.zeros(3)),), ())


def _frame(fid, people, rng):
    floor = np.c_[rng.uniform(-14, 14, (6000, 2)), rng.normal(0, 0.01, 6000)]
    parts = [floor]
    for x, y in people:
        a = rng.uniform(0, 2 * np.pi, 500)
        z = rng.uniform(0.05, 1.85, 500)
        parts.append(np.c_[x + 0.22 * np.cos(a), y + 0.15 * np.sin(a), z])
    pts = np.concatenate(parts)
    return SensorFrame(fid, fid * 100_000, {"n0": np.c_[pts, np.ones(len(pts))].astype(np.float32)}, {}, _rig())


def test_the_loop_skips_a_corrupt_frame_and_goes_on():
    from perception.detection import make_detector

    rng = np.random.default_rng(0)
    people = [(1.0, 1.0), (-4.0, 2.0)]
    frames = [(_frame(k, people, rng), _gt(people, k)) for k in range(3)]
    frames[1][0].clouds["n0"][7, 0] = np.inf
    det = make_detector("geometric", _rig(), COURT)
    with pytest.raises(PipelineError):
        det.step(frames[1][0])
    ev = evaluate_frames(det, frames, COURT)
    rep = ev.report()
    assert rep.frames == 2 and rep.frames_skipped == 1
    assert rep.recall["0.5"] == pytest.approx(1.0) and rep.precision["0.5"] == pytest.approx(1.0)


def test_eval_command_on_a_sequence_directory(tmp_path, capsys):
    from perception.io.sequence import SequenceWriter

    rng = np.random.default_rng(1)
    people = [(2.0, -1.0), (-6.0, 3.0), (8.0, 0.5)]
    with SequenceWriter(tmp_path / "seq", _rig()) as w:
        for k in range(4):
            w.write(_frame(k, people, rng), _gt(people, k))
    assert main(["eval", "detection", str(tmp_path / "seq"), "--detector", "geometric", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["frames"] == 4 and out["players"] == 12
    assert out["recall"]["0.5"] == pytest.approx(1.0) and out["ap"]["0.5"] == pytest.approx(1.0)
    assert out["ms_per_frame"] > 0
    # --val-split: the last 25 % of the 4 frames, split as `courtside train detector` splits
    assert main(["eval", "detection", str(tmp_path / "seq"), "--val-split", "0.25", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["frames"] == 1 and out["players"] == 3
