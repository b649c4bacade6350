"""Regression of the tracker's output on fixed, deterministic sequences.

Every case runs ``Tracker`` over a simulated scene (``perception.tools.tracking.simulated_scene``: detections with
appearance features, no images) under one configuration and compares

* a SHA-256 digest of every output row — per frame each track's (frame, id, status, hits, misses, detection
  index, box rounded to 1e-6 m), the frame's gap fills and merges — and of every regain event, and
* the tracking figures as ``perception.tools.tracking.benchmark.score_rows`` computes them (HOTA, DetA, AssA,
  IDSW with the distance similarity; regained exits) and the number of ids reported,

with the values in ``EXPECTED``. Those were measured by running this file's ``__main__`` on the code of
commit f0ac905 (before the tracker was split into phases), not chosen:

    python tests/perception/tracking/test_tracking_regression.py            # print today's values as JSON
    python tests/perception/tracking/test_tracking_regression.py --slow     # also the 60 s slow cases

The "+band" cases move every detection beyond the court's edge into ``Detections.outside_boxes`` (the
detector's outer band), so following off the court is exercised; the "exits:" scenes have six players leave
and come back after 6 s (more regains); the football cases run with the edge rules
on (edge_rules "auto"). Every case reports the filter state as the centre (``report_detection_weight`` 0, as at
f0ac905) but the "+report" cases (the session-23 default 0.5, measured at s23-nposition).
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import sys

import numpy as np
import pytest

from perception.evaluation.hota import evaluate
from perception.evaluation.tracking import outputs_from_tracks, regain_statistics, tracking_sequence
from perception.geometry.courts import get_court
from perception.tools.tracking.benchmark import SequenceRun, load_source
from perception.tools.tracking.simulated_scene import SceneSpec, _trajectories, player_box, simulated_scene
from perception.tracking.config import TrackingConfig, ablation_config
from perception.tracking.tracker import Tracker

# (source, ablation, band, overrides)
CASES: dict[str, tuple[str, str, bool, dict]] = {
    "bb-3d": ("scene:10:30:7", "3d", False, {}),
    "bb-2d": ("scene:10:30:7", "2d", False, {}),
    "bb-2d+3d": ("scene:10:30:7", "2d+3d", False, {}),
    "bb-2d+3d+regain": ("scene:10:30:7", "2d+3d+regain", False, {}),
    "bb-full": ("scene:10:30:7", "full", False, {}),
    "bb-full+band": ("scene:10:30:7", "full", True, {}),
    "bb-full+roster": ("scene:10:30:7", "full", True, {"roster_size": 10}),
    "bb-full+ca+hold0": ("scene:10:30:7", "full", False, {"motion": "ca", "bank_hold_m": 0.0}),
    "bb-full+edges": ("scene:10:30:7", "full", True, {"edge_rules": "always", "count_radius_m": 2.0}),
    "bbx-3d": ("exits:10:30:3:basketball", "3d", False, {}),
    "bbx-full": ("exits:10:30:3:basketball", "full", False, {}),
    "bbx-full+band": ("exits:10:30:3:basketball", "full", True, {}),
    "bbx-full-nofollow+band": ("exits:10:30:3:basketball", "full-nofollow", True, {}),
    "bbx-3d+follow+band": ("exits:10:30:3:basketball", "3d+follow", True, {}),
    "fbx-full+band": ("exits:22:30:4:football", "full", True, {}),
    "fb-3d": ("scene:22:30:5:football", "3d", False, {}),
    "fb-full": ("scene:22:30:5:football", "full", False, {}),
    "fb-full+band+roster": ("scene:22:30:5:football", "full", True, {"roster_size": 22}),
    "bb-full+report": ("scene:10:30:7", "full", False, {"report_detection_weight": 0.5}),
    "fb-full+report": ("scene:22:30:5:football", "full", False, {"report_detection_weight": 0.5}),
}
SLOW_CASES: dict[str, tuple[str, str, bool, dict]] = {
    "bb60-full+band": ("scene:10:60:11", "full", True, {}),
    "fb60-full+band+roster": ("scene:22:60:13:football", "full", True, {"roster_size": 22}),
}

EXPECTED: dict[str, dict] = {  # measured at f0ac905 (see the module docstring)
    "bb-3d": {"digest": "6f21433b3850e96c779c", "HOTA": 61.662, "DetA": 82.454, "AssA": 46.122, "IDSW": 23, "ids": 28, "regains": 0, "exits_kept": 0, "exits": 1},
    "bb-2d": {"digest": "e5fded7e931a21aa4fd2", "HOTA": 7.164, "DetA": 52.192, "AssA": 0.986, "IDSW": 611, "ids": 615, "regains": 0, "exits_kept": 0, "exits": 1},
    "bb-2d+3d": {"digest": "d52c3650c87b69c59815", "HOTA": 60.526, "DetA": 82.333, "AssA": 44.505, "IDSW": 24, "ids": 29, "regains": 0, "exits_kept": 0, "exits": 1},
    "bb-2d+3d+regain": {"digest": "41e88c362d49039ce0b7", "HOTA": 61.514, "DetA": 82.333, "AssA": 45.97, "IDSW": 23, "ids": 28, "regains": 1, "exits_kept": 1, "exits": 1},
    "bb-full": {"digest": "41e88c362d49039ce0b7", "HOTA": 61.514, "DetA": 82.333, "AssA": 45.97, "IDSW": 23, "ids": 28, "regains": 1, "exits_kept": 1, "exits": 1},
    "bb-full+band": {"digest": "b88062f2ca570db27f3d", "HOTA": 60.526, "DetA": 82.333, "AssA": 44.505, "IDSW": 24, "ids": 29, "regains": 0, "exits_kept": 0, "exits": 1},
    "bb-full+roster": {"digest": "19b0576f4f13ee7ddbe5", "HOTA": 60.587, "DetA": 82.333, "AssA": 44.595, "IDSW": 23, "ids": 28, "regains": 1, "exits_kept": 0, "exits": 1},
    "bb-full+ca+hold0": {"digest": "b4bcc31a0ebb5696763f", "HOTA": 67.155, "DetA": 91.195, "AssA": 49.457, "IDSW": 18, "ids": 24, "regains": 1, "exits_kept": 1, "exits": 1},
    "bb-full+edges": {"digest": "778efdf45585794a3d80", "HOTA": 62.037, "DetA": 82.334, "AssA": 46.757, "IDSW": 22, "ids": 27, "regains": 2, "exits_kept": 0, "exits": 1},
    "bbx-3d": {"digest": "535bfbc72091c92d3e34", "HOTA": 60.512, "DetA": 83.532, "AssA": 43.847, "IDSW": 22, "ids": 28, "regains": 0, "exits_kept": 0, "exits": 4},
    "bbx-full": {"digest": "19a74d0f0684220e696e", "HOTA": 57.723, "DetA": 83.587, "AssA": 39.879, "IDSW": 23, "ids": 28, "regains": 0, "exits_kept": 0, "exits": 4},
    "bbx-full+band": {"digest": "eb530bd6bf594a97d01f", "HOTA": 59.973, "DetA": 83.585, "AssA": 43.042, "IDSW": 19, "ids": 23, "regains": 0, "exits_kept": 3, "exits": 4},
    "bbx-full-nofollow+band": {"digest": "6ad17889d4a12b4bcffd", "HOTA": 57.723, "DetA": 83.588, "AssA": 39.879, "IDSW": 23, "ids": 27, "regains": 0, "exits_kept": 0, "exits": 4},
    "bbx-3d+follow+band": {"digest": "a3c4b79d28d751af3045", "HOTA": 62.659, "DetA": 83.53, "AssA": 47.009, "IDSW": 18, "ids": 23, "regains": 0, "exits_kept": 3, "exits": 4},
    "fbx-full+band": {"digest": "ccc0f48a7d2d7d393227", "HOTA": 80.856, "DetA": 84.718, "AssA": 77.176, "IDSW": 9, "ids": 29, "regains": 2, "exits_kept": 0, "exits": 0},
    "fb-3d": {"digest": "d2e872d3434441176cf9", "HOTA": 78.774, "DetA": 84.802, "AssA": 73.177, "IDSW": 11, "ids": 33, "regains": 0, "exits_kept": 0, "exits": 1},
    "fb-full": {"digest": "24dc92a2ee58283aab59", "HOTA": 79.404, "DetA": 84.802, "AssA": 74.353, "IDSW": 9, "ids": 31, "regains": 2, "exits_kept": 0, "exits": 1},
    # measured at s23-nposition (report_detection_weight 0.5): the same ids, switches and regains as without it
    "bb-full+report": {"digest": "860642a93d31533da94e", "HOTA": 67.159, "DetA": 90.168, "AssA": 50.028, "IDSW": 23, "ids": 28, "regains": 1, "exits_kept": 1, "exits": 1},
    "fb-full+report": {"digest": "d062e99e53b90aa2360a", "HOTA": 85.918, "DetA": 91.866, "AssA": 80.357, "IDSW": 9, "ids": 31, "regains": 2, "exits_kept": 0, "exits": 1},
    "fb-full+band+roster": {"digest": "5856811e0752acf5f51d", "HOTA": 79.404, "DetA": 84.802, "AssA": 74.353, "IDSW": 9, "ids": 31, "regains": 2, "exits_kept": 0, "exits": 1},
    "bb60-full+band": {"digest": "c98cb0949220dc23524b", "HOTA": 53.555, "DetA": 82.15, "AssA": 34.925, "IDSW": 46, "ids": 43, "regains": 0, "exits_kept": 0, "exits": 0},
    "fb60-full+band+roster": {"digest": "e8d145a0c4809053c69f", "HOTA": 81.637, "DetA": 84.475, "AssA": 78.894, "IDSW": 7, "ids": 27, "regains": 10, "exits_kept": 1, "exits": 1},
}


def _with_band(run: SequenceRun, spec: SceneSpec | None) -> SequenceRun:
    """The run with every detection whose centre lies beyond the court moved to the outer band, and (for a
    scene ``spec``) the players who walked out of the scene's margin, up to 4 m off the court, added to it."""
    court = get_court(run.court)
    pos = present = None
    if spec is not None:  # the scene's own trajectories: simulated_scene draws them first from its seed
        pos, present = _trajectories(spec, court, np.random.default_rng(spec.seed))
    dets = []
    for t, det in enumerate(run.detections):
        boxes = np.asarray(det.boxes)
        inside = court.contains(boxes[:, :2]) if len(boxes) else np.zeros(0, bool)
        keep = np.nonzero(inside)[0]
        sub = {f: (None if getattr(det, f) is None else np.asarray(getattr(det, f))[keep])
               for f in ("boxes", "scores", "boxes2d", "valid2d", "features")}
        band = [boxes[~inside].reshape(-1, 7)]
        if pos is not None:
            out = ~present[t] & court.contains(pos[t], margin=4.0)
            band.append(np.array([player_box(xy) for xy in pos[t][out]]).reshape(-1, 7))
        dets.append(dataclasses.replace(det, **sub, outside_boxes=np.concatenate(band)))
    return dataclasses.replace(run, detections=dets)


_RUNS: dict[tuple[str, bool], SequenceRun] = {}


def _run(source: str, band: bool) -> SequenceRun:
    if (source, band) not in _RUNS:
        spec = None
        if source.startswith("exits:"):  # a scene where 6 players leave and come back after 6 s
            _, players, seconds, seed, court = source.split(":")
            spec = SceneSpec(players=int(players), seconds=float(seconds), seed=int(seed), court=court, exits=6,
                             exit_away_s=6.0)
            pairs = simulated_scene(spec)
            run = SequenceRun(source, court, None, [d for d, _ in pairs], [g for _, g in pairs])
        else:
            run = load_source(source)
        _RUNS[(source, band)] = _with_band(run, spec) if band else run
    return _RUNS[(source, band)]


def _digest(tracks: list, events: list) -> str:
    h = hashlib.sha256()
    for tr in tracks:
        for t in tr.tracks:
            h.update(repr((tr.frame_id, t.track_id, int(t.status), t.hits, t.time_since_update, t.detection_index,
                           np.round(np.asarray(t.box), 6).tolist())).encode())
        for tid in sorted(tr.gap_fills):
            h.update(repr(("fill", tid, np.round(np.asarray(tr.gap_fills[tid]), 6).tolist())).encode())
        h.update(repr(("merged", sorted(tr.merged.items()))).encode())
    for e in events:
        h.update(repr(("event", e.frame_id, e.track_id, e.lost_frames, e.across_edge, e.absorbed)).encode())
    return h.hexdigest()[:20]


def measure(case: tuple[str, str, bool, dict]) -> dict:
    """Run one case; the digest of its output and its figures."""
    source, ablation, band, overrides = case
    run = _run(source, band)
    # the cases before session 23 report the filter state (report_detection_weight 0); "+report" the default
    cfg = ablation_config(ablation, dataclasses.replace(TrackingConfig(report_detection_weight=0.0), **overrides))
    tracker = Tracker(cfg, run.rig, get_court(run.court))
    tracks = [tracker.step(det, None) for det in run.detections]
    outs = outputs_from_tracks(tracks)
    row = evaluate([tracking_sequence(run.name, run.gts, outs, "distance")]).combined  # as score_rows does
    exits = regain_statistics(run.gts, outs)
    ids = {int(i) for o in outs for i in o.ids}
    return {"digest": _digest(tracks, tracker.events), **{k: round(row[k], 3) for k in ("HOTA", "DetA", "AssA")},
            "IDSW": row["IDSW"], "ids": len(ids), "regains": len(tracker.events), "exits_kept": exits.kept,
            "exits": exits.exits}


@pytest.mark.parametrize("name", sorted(CASES))
def test_tracker_output_is_unchanged(name):
    assert measure(CASES[name]) == EXPECTED[name]


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(SLOW_CASES))
def test_tracker_output_is_unchanged_on_longer_sequences(name):
    assert measure(SLOW_CASES[name]) == EXPECTED[name]


def test_the_band_cases_follow_players_off_the_court():
    """The band transform really feeds the follow phase: some track is followed (LEFT, just updated)."""
    run = _run("exits:10:30:3:basketball", True)
    assert sum(len(d.outside_boxes) for d in run.detections) > 100
    tracker = Tracker(ablation_config("full"), run.rig, get_court(run.court))
    followed = 0
    for det in run.detections:
        followed += sum(t.status == 4 and t.time_since_update == 0 for t in tracker.step(det).tracks)
    assert followed > 10


if __name__ == "__main__":
    cases = {**CASES, **(SLOW_CASES if "--slow" in sys.argv else {})}
    print(json.dumps({name: measure(case) for name, case in cases.items()}, indent=1))
