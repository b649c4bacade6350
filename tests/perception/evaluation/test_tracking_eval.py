"""The TrackEval adapter: TrackEval's published TUD references, and our frame adapter."""

from __future__ import annotations

from pathlib import Path

import motmetrics
import numpy as np
import pytest

from perception.errors import PipelineError, SensorFileError
from perception.evaluation.hota import SequenceData, evaluate
from perception.evaluation.motfile import mot_sequence, read_mot
from perception.evaluation.tracking import (
    OutputFrame,
    oracle_ids,
    outputs_from_tracks,
    regain_statistics,
    similarity_matrix,
    tracking_sequence,
)
from perception.types import GroundTruth, Track, Tracks, TrackStatus

TUD = Path(motmetrics.__file__).parent / "data"


def test_tud_reference_values():
    seqs = [mot_sequence(n, TUD / n / "gt.txt", TUD / n / "test.txt") for n in ("TUD-Campus", "TUD-Stadtmitte")]
    res = evaluate(seqs)
    campus, stadt = res.per_sequence["TUD-Campus"], res.per_sequence["TUD-Stadtmitte"]
    # TrackEval's reference (MOT15 mode) on these files
    assert campus["HOTA"] == pytest.approx(39.140, abs=5e-3)
    assert stadt["HOTA"] == pytest.approx(39.785, abs=5e-3)
    assert campus["MOTA"] == pytest.approx(52.646, abs=5e-3)
    assert stadt["MOTA"] == pytest.approx(56.401, abs=5e-3)
    assert campus["IDF1"] == pytest.approx(55.766, abs=5e-3)
    assert stadt["IDF1"] == pytest.approx(64.462, abs=5e-3)
    assert res.combined["HOTA"] == pytest.approx(39.996, abs=5e-3)


def test_perfect_and_swapped_tracks():
    gt_ids = np.array([7, 42])
    perfect, swapped = SequenceData("p"), SequenceData("s")
    for t in range(20):
        sim = np.array([[0.93, 0.0], [0.0, 0.93]])
        perfect.append(gt_ids, np.array([100, 200]), sim)
        swapped.append(gt_ids, np.array([100, 200]) if t < 10 else np.array([200, 100]), sim)
    p = evaluate([perfect]).combined
    s = evaluate([swapped]).combined
    # every alpha of the grid 0.05..0.95 but the last is met: HOTA = DetA = AssA = 18/19 of 100
    assert p["HOTA"] == pytest.approx(100 * 18 / 19)
    # LocA is 0.93 where matched and 1 (TrackEval's empty value) at alpha 0.95
    assert p["LocA"] == pytest.approx(100 * (18 * 0.93 + 1) / 19)
    assert p["IDSW"] == 0 and p["MOTA"] == pytest.approx(100.0)
    assert s["IDSW"] == 2
    assert s["AssA"] < p["AssA"] - 30


def test_oracle_ids_undo_a_swap_and_leave_false_boxes_alone():
    gts, outs = [], []
    for t in range(20):
        boxes = np.array([[0.0, 0.0, 0.9, 0.6, 0.6, 1.8, 0.0], [3.0, 0.0, 0.9, 0.6, 0.6, 1.8, 0.0]])
        gts.append(GroundTruth(t, t * 100_000, np.array([7, 42]), boxes, np.zeros((2, 15, 3)), np.array([True, True])))
        ids = np.array([1, 2, 3]) if t < 10 else np.array([2, 1, 3])  # a swap halfway; 3 is a false box
        tb = np.concatenate([boxes + [0.05, 0, 0, 0, 0, 0, 0], [[10.0, 5.0, 0.9, 0.6, 0.6, 1.8, 0.0]]])
        outs.append(OutputFrame(t, ids, tb))
    fixed = oracle_ids(gts, outs)
    assert all(list(f.ids[:2]) == [7, 42] for f in fixed)
    false_ids = [int(f.ids[2]) for f in fixed]
    assert len(set(false_ids)) == 20 and not {7, 42} & set(false_ids)  # one id per frame, no person's id
    np.testing.assert_array_equal(fixed[3].boxes, outs[3].boxes)
    real = evaluate([tracking_sequence("s", gts, outs)]).combined
    ideal = evaluate([tracking_sequence("s", gts, fixed)]).combined
    assert real["IDSW"] == 2 and ideal["IDSW"] == 0
    assert ideal["AssA"] > real["AssA"] + 20 and ideal["DetA"] == pytest.approx(real["DetA"])


def test_bad_similarity_raises():
    seq = SequenceData("bad")
    seq.append(np.array([1]), np.array([1]), np.array([[1.5]]))
    with pytest.raises(PipelineError, match="outside"):
        evaluate([seq])


def test_read_mot_bad_file(tmp_path):
    p = tmp_path / "x.txt"
    p.write_text("1,2,3\n")
    with pytest.raises(SensorFileError, match="x.txt"):
        read_mot(p)


def test_distance_similarity_values():
    g = np.array([[0.0, 0.0, 0.9, 0.5, 0.5, 1.8, 0.0]])
    t = np.array([[0.3, 0.4, 0.9, 0.5, 0.5, 1.8, 0.0], [2.0, 0.0, 0.9, 0.5, 0.5, 1.8, 0.0]])
    assert similarity_matrix(g, t, "distance") == pytest.approx(np.array([[0.5, 0.0]]))
    assert similarity_matrix(g, g, "iou3d")[0, 0] == pytest.approx(1.0)


def _gt(frame, ids, xs, on):
    boxes = np.array([[x, 0.0, 0.9, 0.5, 0.5, 1.8, 0.0] for x in xs]).reshape(-1, 7)
    return GroundTruth(frame, frame * 100_000, np.array(ids), boxes, np.zeros((len(ids), 15, 3)), np.array(on))


def _tracks(frame, ids, xs, merged=None, fills=None):
    tr = [Track(i, np.array([x, 0.0, 0.9, 0.5, 0.5, 1.8, 0.0]), np.zeros(3), TrackStatus.CONFIRMED)
          for i, x in zip(ids, xs, strict=True)]
    return Tracks(frame, frame * 100_000, tr, fills or {}, merged or {})


def test_off_court_players_are_distractors_and_regain_stats():
    # player 1 leaves the court (frames 3-5), the tracker follows it outside: no FP, no FN there
    on = [True, True, True, False, False, False, True, True]
    gts = [_gt(f, [1], [13.0 + f * 0.3], [on[f]]) for f in range(8)]
    trk = [_tracks(f, [5], [13.0 + f * 0.3]) for f in range(8)]
    outs = outputs_from_tracks(trk)
    res = evaluate([tracking_sequence("d", gts, outs)]).combined
    assert res["CLR_FP"] == 0 and res["CLR_FN"] == 0
    st = regain_statistics(gts, outs)
    assert (st.exits, st.kept) == (1, 1)
    # a different id after the re-entry is not kept
    trk2 = [_tracks(f, [5 if f < 6 else 9], [13.0 + f * 0.3]) for f in range(8)]
    st2 = regain_statistics(gts, outputs_from_tracks(trk2))
    assert (st2.exits, st2.kept) == (1, 0)


def test_regain_stats_judge_a_late_detected_reentry_by_its_first_matched_ids():
    # player 1 is back on court at frame 6 but only tracked again from frame 30 on
    on = [True] * 3 + [False] * 3 + [True] * 40
    gts = [_gt(f, [1], [13.0], [on[f]]) for f in range(len(on))]
    for late_id, kept in ((5, 1), (9, 0)):
        trk = [_tracks(f, [5] if f < 3 else ([late_id] if f >= 30 else []), [13.0] if f < 3 or f >= 30 else [])
               for f in range(len(on))]
        st = regain_statistics(gts, outputs_from_tracks(trk))
        assert (st.exits, st.kept, st.unmatched) == (1, kept, 0)
    # never tracked again before the sequence ends: unmatched, not kept
    trk = [_tracks(f, [5] if f < 3 else [], [13.0] if f < 3 else []) for f in range(len(on))]
    st = regain_statistics(gts, outputs_from_tracks(trk))
    assert (st.exits, st.kept, st.unmatched) == (1, 0, 1)


def test_regain_stats_a_return_never_seen_before_leaving_again_is_one_excursion():
    # out at 3, back 6-9 (never detected), out again at 10, back at 14 and tracked from then on
    on = [True] * 3 + [False] * 3 + [True] * 4 + [False] * 4 + [True] * 30
    gts = [_gt(f, [1], [13.0], [on[f]]) for f in range(len(on))]
    for late_id, kept in ((5, 1), (9, 0)):
        trk = [_tracks(f, [5] if f < 3 else ([late_id] if f >= 14 else []), [13.0] if f < 3 or f >= 14 else [])
               for f in range(len(on))]
        st = regain_statistics(gts, outputs_from_tracks(trk))
        assert (st.exits, st.kept, st.unmatched) == (1, kept, 0)
    # detected during the short return: two exits, each judged on its own
    trk = [_tracks(f, [5] if f < 3 or 6 <= f < 10 or f >= 14 else [], [13.0] if f < 3 or 6 <= f < 10 or f >= 14 else [])
           for f in range(len(on))]
    st = regain_statistics(gts, outputs_from_tracks(trk))
    assert (st.exits, st.kept, st.unmatched) == (2, 2, 0)


def test_regain_stats_do_not_judge_a_return_in_the_last_frames():
    # out at 3, back 5 frames before the sequence ends and not matched in them: no exit to judge
    on = [True] * 30 + [False] * 5 + [True] * 5
    gts = [_gt(f, [1], [13.0], [on[f]]) for f in range(len(on))]
    trk = [_tracks(f, [5] if f < 30 else [], [13.0] if f < 30 else []) for f in range(len(on))]
    st = regain_statistics(gts, outputs_from_tracks(trk))
    assert (st.exits, st.kept, st.unmatched) == (0, 0, 0)
    # matched in those frames: judged as usual
    for late_id, kept in ((5, 1), (9, 0)):
        trk = [_tracks(f, [5] if f < 30 else ([late_id] if f >= 37 else []), [13.0] if f < 30 or f >= 37 else [])
               for f in range(len(on))]
        st = regain_statistics(gts, outputs_from_tracks(trk))
        assert (st.exits, st.kept, st.unmatched) == (1, kept, 0)
    # back for a full window (20 frames) before the end and never matched: the tracker missed him
    on = [True] * 30 + [False] * 5 + [True] * 20
    gts = [_gt(f, [1], [13.0], [on[f]]) for f in range(len(on))]
    trk = [_tracks(f, [5] if f < 30 else [], [13.0] if f < 30 else []) for f in range(len(on))]
    st = regain_statistics(gts, outputs_from_tracks(trk))
    assert (st.exits, st.kept, st.unmatched) == (1, 0, 1)


def test_regain_stats_judge_an_exit_by_the_last_matched_frames_however_long_before_it():
    # tracked as 5 until frame 10, then undetected on court for 30 frames (3 s) before leaving at 40
    on = [True] * 40 + [False] * 5 + [True] * 25
    gts = [_gt(f, [1], [13.0], [on[f]]) for f in range(len(on))]
    for late_id, kept in ((5, 1), (9, 0)):
        trk = [_tracks(f, [5] if f < 10 else ([late_id] if f >= 45 else []), [13.0] if f < 10 or f >= 45 else [])
               for f in range(len(on))]
        st = regain_statistics(gts, outputs_from_tracks(trk))
        assert (st.exits, st.kept, st.unmatched) == (1, kept, 0)
    # the last 5 matched frames decide: 4 as 5, then 5 as 7 (a switch) -> 7 is the id before the exit
    trk = [_tracks(f, [5] if f < 4 else [7] if f < 9 else [5] if f >= 45 else [], [13.0] if f < 9 or f >= 45 else [])
           for f in range(len(on))]
    st = regain_statistics(gts, outputs_from_tracks(trk))
    assert (st.exits, st.kept, st.unmatched) == (1, 0, 0)


def test_merge_and_gap_fill_are_applied():
    gts = [_gt(f, [1], [float(f)], [True]) for f in range(6)]
    trk = [_tracks(0, [3], [0.0]), _tracks(1, [3], [1.0]), _tracks(2, [], []), _tracks(3, [8], [3.0]),
           _tracks(4, [3], [4.0], merged={8: 3}, fills={3: np.array([[2, 2.0, 0, 0.9, 0.5, 0.5, 1.8, 0.0]])}),
           _tracks(5, [3], [5.0])]
    outs = outputs_from_tracks(trk)
    assert [list(o.ids) for o in outs] == [[3]] * 6
    res = evaluate([tracking_sequence("m", gts, outs)]).combined
    assert res["IDSW"] == 0 and res["CLR_FN"] == 0


def test_missing_trackeval_is_one_line_naming_the_extra(monkeypatch):
    import sys

    from perception.errors import CourtsideError
    from perception.evaluation import hota

    monkeypatch.setitem(sys.modules, "trackeval", None)  # None in sys.modules: the import raises ImportError
    monkeypatch.setitem(sys.modules, "trackeval.metrics", None)
    with pytest.raises(CourtsideError) as err:
        hota.evaluate([hota.SequenceData("s")])
    assert "courtside[eval]" in str(err.value) and "\n" not in str(err.value)
