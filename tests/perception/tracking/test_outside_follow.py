"""Following players off the court with the detector's outer band (``Detections.outside_boxes``)."""

from __future__ import annotations

import numpy as np

from perception.geometry.courts import get_court
from perception.tools.tracking.simulated_scene import player_box
from perception.tracking.config import TrackingConfig, ablation_config
from perception.tracking.tracker import Tracker
from perception.types import Detections, TrackStatus

RATE = 10.0
DIM = 16
COURT = get_court("basketball")  # 28 x 15 m
MARGIN, OUTER = 1.0, 4.0  # the geometric detector's defaults: players to court + 1 m, the band to + 4 m


def _path(points, speed, t0):
    """Piecewise-linear walk through ``points`` at ``speed`` m/s from time ``t0``: a function of t."""
    pts = np.asarray(points, dtype=np.float64)
    seg = np.hypot(*np.diff(pts, axis=0).T)
    ends = t0 + np.cumsum(seg) / speed

    def at(t):
        if t <= t0:
            return pts[0]
        k = int(np.searchsorted(ends, t))
        if k >= len(seg):
            return pts[-1]
        start = t0 if k == 0 else ends[k - 1]
        w = (t - start) / (ends[k] - start)
        return pts[k] * (1 - w) + pts[k + 1] * w

    return at


def _detections(f, positions, feats, rng, spectators=(), band=True):
    """In-court boxes (centre within court + 1 m) with features, band boxes (+1 .. +4 m) without."""
    inner, outer, ps = [], [], []
    for p, xy in sorted(positions.items()):
        xy = np.asarray(xy) + rng.normal(0, 0.03, 2)
        if COURT.contains(xy[None], margin=MARGIN)[0]:
            inner.append(player_box(xy))
            ps.append(p)
        elif COURT.contains(xy[None], margin=OUTER)[0]:
            outer.append(player_box(xy))
    outer += [player_box(np.asarray(s)) for s in spectators]
    views = feats.shape[1]
    f_in = np.stack([feats[p] + 0.05 * rng.normal(size=(views, DIM)) for p in ps]).astype(np.float32) \
        if ps else np.zeros((0, views, DIM), np.float32)
    det = Detections(f, 1_700_000_000_000_000 + int(f * 1e6 / RATE), np.array(inner).reshape(-1, 7),
                     np.full(len(ps), 0.9), tuple(f"c{i}" for i in range(views)), None,
                     np.ones((len(ps), views), bool), f_in,
                     outside_boxes=np.array(outer).reshape(-1, 7) if band else None)
    return det, ps


def _run(cfg, frames, feats, spectators=(), band=True):
    """Per frame {player: id} of confirmed tracks matched to in-court players, and all Tracks."""
    rng = np.random.default_rng(0)
    tracker = Tracker(cfg, None, COURT)
    ids, all_tracks = [], []
    for f, pos in enumerate(frames):
        det, ps = _detections(f, pos, feats, rng, spectators, band)
        tr = tracker.step(det)
        all_tracks.append(tr)
        ids.append({ps[t.detection_index]: t.track_id for t in tr.tracks
                    if t.detection_index >= 0 and t.status in (TrackStatus.CONFIRMED, TrackStatus.REGAINED)})
    return ids, all_tracks


def _teammates_at_a_corner():
    """Two team-mates in the same kit leave at the (+x, -y) corner: A over the baseline, B over the
    sideline; each walks round outside and comes back over the *other's* edge (the case that swapped
    ids when players were invisible off the court); a third player stays in the middle."""
    a = _path([(11.0, -5.0), (17.5, -5.0), (17.5, -11.0), (11.0, -11.0), (11.0, -4.0)], 3.0, 0.5)
    b = _path([(9.0, -6.0), (9.0, -9.2), (15.6, -9.2), (15.6, -2.0), (11.0, -2.0)], 3.0, 1.0)
    frames = []
    for f in range(150):
        t = f / RATE
        frames.append({0: a(t), 1: b(t), 2: (-4.0 + np.sin(t), 2.0)})
    return frames


def _same_kit_features(views=3, seed=1):
    rng = np.random.default_rng(seed)
    kit = rng.normal(size=DIM)
    feats = np.repeat(kit[None, None], 3, axis=0).repeat(views, axis=1)  # A and B look identical
    feats[2] = rng.normal(size=(views, DIM))
    return feats


def _ids(ids, player):
    return [m[player] for m in ids if player in m]


def test_the_scene_really_takes_both_players_off_the_court():
    frames = _teammates_at_a_corner()
    for p in (0, 1):
        off = [not COURT.contains(np.asarray(fr[p])[None], margin=MARGIN)[0] for fr in frames]
        assert sum(off) >= 20  # at least 2 s invisible to the player boxes
    gap = min(np.hypot(*(np.asarray(fr[0]) - np.asarray(fr[1]))) for fr in frames)
    assert gap > 1.5  # they never touch: following them is a matter of geometry, not of luck


def test_teammates_leaving_at_one_corner_keep_their_ids_when_followed():
    frames = _teammates_at_a_corner()
    feats = _same_kit_features()
    ids, _ = _run(ablation_config("full"), frames, feats)
    for p in (0, 1):
        assert len(set(_ids(ids, p))) == 1, p
    assert _ids(ids, 0)[0] != _ids(ids, 1)[0]
    # under the strict same-edge rule: followed, both still keep their ids; without the band boxes
    # (the session-1 detector) each comes back over the other's edge and takes the other's id
    strict = ablation_config("full", TrackingConfig(exit_radius_m=0.0))
    ids, _ = _run(strict, frames, feats)
    assert len(set(_ids(ids, 0))) == 1 and len(set(_ids(ids, 1))) == 1
    ids, _ = _run(strict, frames, feats, band=False)
    a, b = _ids(ids, 0), _ids(ids, 1)
    assert a[-1] == b[0] and b[-1] == a[0]


def test_a_followed_player_is_left_not_playing():
    frames = _teammates_at_a_corner()
    _, tracks = _run(ablation_config("full"), frames, _same_kit_features())
    followed = 0
    for fr, tr in zip(frames, tracks, strict=True):
        out = not COURT.contains(np.asarray(fr[0])[None], margin=MARGIN + 0.3)[0]
        if not out:
            continue
        near = [t for t in tr.tracks if np.hypot(*(t.box[:2] - fr[0])) < 0.5]
        if near:
            assert near[0].status == TrackStatus.LEFT and near[0].time_since_update == 0
            assert all(t.track_id != near[0].track_id for t in tr.confirmed())  # analytics count confirmed()
            followed += 1
    assert followed >= 15


def _spectator_scene():
    """12 spectators standing 2-4 m outside; players walk along the edges and one leaves past them."""
    rng = np.random.default_rng(4)
    spec = [(rng.uniform(-16, 16), s * rng.uniform(9.6, 11.4)) for s in (-1, 1) for _ in range(4)]
    spec += [(s * rng.uniform(16.0, 17.8), rng.uniform(-6, 6)) for s in (-1, 1) for _ in range(2)]
    a = _path([(-10.0, 7.0), (10.0, 7.0)], 2.5, 0.0)
    b = _path([(5.0, -4.0), (5.0, -9.0), (5.0, -3.0)], 2.0, 1.0)
    frames = [{0: a(f / RATE), 1: b(f / RATE), 2: (0.0, 0.0)} for f in range(120)]
    return spec, frames, np.random.default_rng(2).normal(size=(3, 3, DIM))


def test_spectators_in_the_band_never_get_an_id():
    spec, frames, feats = _spectator_scene()
    ids, tracks = _run(ablation_config("full"), frames, feats, spectators=spec)
    spec_xy = np.array(spec)
    seen = set()
    for tr in tracks:
        for t in tr.tracks:
            seen.add(t.track_id)
            if t.status != TrackStatus.LEFT:
                assert np.hypot(*(spec_xy - t.box[:2]).T).min() > 0.8  # no live track on a spectator
    assert seen == {1, 2, 3}  # three players, three ids, nothing for the spectators
    assert len(set(_ids(ids, 1))) == 1  # the player who went out past them came back with the id


def test_band_boxes_never_start_a_track():
    tracker = Tracker(ablation_config("full"), None, COURT)
    for f in range(30):
        det = Detections(f, f * 100_000, np.zeros((0, 7)), np.zeros(0),
                         outside_boxes=np.array([player_box(np.array([16.0 + 0.05 * f, 0.0]))]))
        assert tracker.step(det).tracks == []


def test_off_court_time_is_not_playing_time():
    from perception.analytics.engine import StatsEngine

    frames = _teammates_at_a_corner()
    ids, tracks = _run(ablation_config("full"), frames, _same_kit_features())
    engine = StatsEngine(rate_hz=RATE)  # no court: every reported (confirmed) position counts as playing
    for tr in tracks:
        engine.step(tr)
    stats = engine.flush()
    a_id = _ids(ids, 0)[0]
    on = sum(COURT.contains(np.asarray(fr[0])[None], margin=MARGIN)[0] for fr in frames) / RATE
    span = (max(i for i, m in enumerate(ids) if 0 in m) - min(i for i, m in enumerate(ids) if 0 in m)) / RATE
    assert span - on > 3.0  # A is off the court for more than 3 s of its tracked span
    assert abs(stats[a_id].playing_time_s - on) < 1.0


def test_simulated_spectators_get_no_id_and_are_band_boxes():
    """The simulator's spectators (2 m and more outside the court) through the geometric detector and
    the tracker: they show up as band boxes, never as players, and no reported track stands on one."""
    from perception.detection.geometric import GeometricDetector
    from perception.evaluation.tracking import outputs_from_tracks
    from perception.sim import SimConfig, Simulator
    from perception.tools.tracking.benchmark import spectator_track_ids

    sim = Simulator(SimConfig(rig="basketball-4", players=4, seconds=3.0, seed=21, motion="procedural",
                              render_images=False, pose2d=False, spectators=16))
    spec = np.asarray(sim.spectator_xy)
    band_spec = spec[sim.court.contains(spec, margin=OUTER - 0.3)]
    assert len(band_spec) >= 3  # the test needs spectators inside the band
    det = GeometricDetector(sim.rig, sim.court)
    tracker = Tracker(ablation_config("full"), sim.rig, sim.court)
    tracks, seen_band = [], 0
    for frame, _gt in sim.frames():
        d = det.step(frame)
        for xy in band_spec:
            assert np.hypot(*(d.boxes[:, :2] - xy).T).min(initial=9.0) > 0.8  # never a player box
            seen_band += np.hypot(*(d.outside_boxes[:, :2] - xy).T).min(initial=9.0) < 0.5
        tracks.append(tracker.step(d))
    assert seen_band >= 0.7 * len(band_spec) * len(tracks)  # but seen, in the band list
    assert spectator_track_ids(outputs_from_tracks(tracks), spec, min_frames=1) == 0


def test_spectator_track_ids_counts_ids_standing_on_a_spectator():
    from perception.evaluation.tracking import OutputFrame
    from perception.tools.tracking.benchmark import spectator_track_ids

    spec = np.array([[16.0, 0.0], [0.0, 10.0]])
    outs = [OutputFrame(f, np.array([1, 2]), np.array([player_box(np.array([0.0, 0.0])),
                                                       player_box(np.array([16.1, 0.1 * (f < 4)]))]))
            for f in range(6)]
    assert spectator_track_ids(outs, spec, min_frames=6) == 1
    assert spectator_track_ids(outs, spec, min_frames=7) == 0
    assert spectator_track_ids(outs, spec[1:], min_frames=1) == 0


def test_malformed_band_boxes_raise():
    import pytest

    from perception.errors import PipelineError

    tracker = Tracker(ablation_config("full"), None, COURT)
    with pytest.raises(PipelineError, match="outside boxes"):
        tracker.step(Detections(0, 0, np.zeros((0, 7)), np.zeros(0), outside_boxes=np.full((1, 7), np.nan)))
    with pytest.raises(PipelineError, match="outside boxes"):
        tracker.step(Detections(1, 100_000, np.zeros((0, 7)), np.zeros(0), outside_boxes=np.zeros((2, 3))))


def _out_past_the_band():
    """A leaves over the baseline, walks out past the outer band (no band box there: a corner the LiDAR sees
    sparsely) for about 1.7 s, comes back into the band and walks 2 s along it before stepping back on."""
    a = _path([(11.0, -5.0), (17.5, -5.0), (19.0, -5.0), (19.0, -8.0), (16.5, -8.0), (16.5, -2.0), (11.0, -2.0)],
              3.0, 0.5)
    return [{0: a(f / RATE), 1: (-4.0 + np.sin(f / RATE), 2.0)} for f in range(110)]


def _followed_in_band_frames(frames, tracks, after_s):
    """Frames after ``after_s`` with A in the band and a followed (LEFT, just updated) track on A."""
    n = 0
    for f, (fr, tr) in enumerate(zip(frames, tracks, strict=True)):
        xy = np.asarray(fr[0])
        if f / RATE < after_s or COURT.contains(xy[None], margin=MARGIN + 0.3)[0]:
            continue
        n += any(t.status == TrackStatus.LEFT and t.time_since_update == 0 and np.hypot(*(t.box[:2] - xy)) < 0.5
                 for t in tr.tracks)
    return n


def test_a_player_back_in_the_band_after_a_blind_stretch_is_followed_again():
    frames = _out_past_the_band()
    feats = np.random.default_rng(3).normal(size=(2, 3, DIM))
    _, old = _run(ablation_config("full", TrackingConfig(refollow_s=0.0)), frames, feats)
    _, new = _run(ablation_config("full"), frames, feats)  # refollow_s 3 s by default
    back = 0.5 + (6.5 + 1.5 + 3.0 + 2.5) / 3.0  # A walks into the band again
    assert _followed_in_band_frames(frames, old, back) == 0  # off: lost until A steps back on
    assert _followed_in_band_frames(frames, new, back) >= 15
    ids = {t.track_id for tr in new for t in tr.tracks}
    assert ids == {1, 2}  # the same track followed A out and back in: no new id


def test_refollow_reaches_no_further_than_its_bound():
    frames = _out_past_the_band()
    feats = np.random.default_rng(3).normal(size=(2, 3, DIM))
    back = 0.5 + (6.5 + 1.5 + 3.0 + 2.5) / 3.0
    short = ablation_config("full", TrackingConfig(refollow_s=1.2))  # A is out of the band longer than this
    _, tracks = _run(short, frames, feats)
    assert _followed_in_band_frames(frames, tracks, back) == 0
    slow = ablation_config("full", TrackingConfig(refollow_s=3.0, refollow_mps=0.1))  # 3 m away: out of reach
    _, tracks = _run(slow, frames, feats)
    assert _followed_in_band_frames(frames, tracks, back) == 0


def test_refollow_leaves_spectators_out_of_reach_alone():
    spec, frames, feats = _spectator_scene()
    _, tracks = _run(ablation_config("full", TrackingConfig(refollow_s=3.0)), frames, feats, spectators=spec)
    spec_xy = np.array(spec)
    for tr in tracks:
        for t in tr.tracks:
            if t.time_since_update == 0:
                assert np.hypot(*(spec_xy - t.box[:2]).T).min() > 0.8  # nobody followed onto a spectator
