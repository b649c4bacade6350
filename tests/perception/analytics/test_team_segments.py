"""A track's team as segments: a swap to the other team's player is a change point, relabelled backward."""

import numpy as np

from perception.analytics.team_segments import SegmentConfig, SideSegments, side_score
from perception.analytics.teams import TEAM_UNKNOWN, TeamClassifier, TeamConfig, bgr_to_lab

KITS = {0: bgr_to_lab(np.array([40.0, 40.0, 200.0])), 1: bgr_to_lab(np.array([200.0, 200.0, 200.0]))}


def _frames(rng, people: dict[int, int], n: int, swap_at: int | None = None, noise: float = 3.0):
    """Per frame track id -> two crop colours of its person's kit; track 1 carries a player of the other
    team from ``swap_at`` on (a tracker swap)."""
    for k in range(n):
        out = {}
        for tid, team in people.items():
            if tid == 1 and swap_at is not None and k >= swap_at:
                team = 1 - team
            out[tid] = [KITS[team] + rng.normal(0, noise, 3) for _ in range(2)]
        yield out


def test_side_score_reads_minus_one_and_plus_one_on_the_kits():
    s = side_score(np.stack([KITS[0], KITS[1], (KITS[0] + KITS[1]) / 2]), KITS[0], KITS[1])
    assert np.allclose(s, [-1.0, 1.0, 0.0])


def test_a_swap_is_relabelled_from_its_change_point_and_found_live_within_half_a_second():
    rng = np.random.default_rng(1)
    people = {t: t % 2 for t in range(1, 11)}
    clf = TeamClassifier(TeamConfig(officials=False))
    live = []
    for frame in _frames(rng, people, 150, swap_at=80):
        live.append(clf.observe(frame)[1])
    before, after = live[60], live[-1]
    assert before != after and TEAM_UNKNOWN not in (before, after)
    flip = next(k for k in range(80, 150) if live[k] == after)
    assert flip - 80 <= 5  # the live lag: at most 5 frames at 10 Hz
    assert clf.change_lags() == [flip - 80]
    # recorded: the frames between the change point and the detection are relabelled too
    assert [clf.recorded_team(1, k + 1) for k in (78, 79, 80, 81)] == [before, before, after, after]
    assert all(clf.recorded_team(t, 150) == clf.teams()[t] for t in people)


def test_a_few_frames_of_the_other_kit_do_not_change_the_team():
    seg, cfg = SideSegments(), SegmentConfig()
    for k in range(40):
        kit = 1 if 20 <= k < 22 else 0  # two frames of a passing opponent's kit
        seg.update(k, side_score(KITS[kit][None], KITS[0], KITS[1]), cfg)
    assert seg.team == 0 and seg.starts == [0] and seg.lags == []


def test_no_team_until_the_evidence_is_sure_and_the_recorded_game_backfills():
    seg, cfg = SideSegments(), SegmentConfig()
    mid = (KITS[0] + KITS[1]) / 2
    teams = [seg.update(k, side_score((mid + 0.1 * (KITS[1] - mid))[None], KITS[0], KITS[1]), cfg)
             for k in range(10, 60)]
    assert teams[0] == TEAM_UNKNOWN  # a colour about halfway: no team for a while
    first = teams.index(1)
    assert first >= 10 and all(t == 1 for t in teams[first:])
    assert seg.team_at(10) == 1  # a recorded game gives the first team back to the first frame


def test_a_recorded_segment_of_a_few_seconds_between_two_of_the_other_team_is_undone():
    seg = SideSegments(team=0, starts=[0, 100, 120, 300], teams=[0, 1, 0, 1], lags=[3, 3, 3])
    assert seg.team_at(110) == 1 and seg.team_at(110, min_segment=40) == 0  # 2 s of the other kit: undone
    assert seg.team_at(310, min_segment=40) == 1  # the last change stays (nothing of the first team after)
    assert seg.recorded(40) == ([0, 300], [0, 1])
    short_start = SideSegments(team=0, starts=[5, 20, 200], teams=[0, 1, 0], lags=[2, 2])
    assert short_start.recorded(40) == ([5, 20, 200], [0, 1, 0])  # a short first segment stays (a track's start)


def test_a_recorded_game_gives_no_team_just_before_a_track_was_taken_for_an_official():
    from perception.analytics.teams import TEAM_OFFICIAL, _TrackColour

    clf = TeamClassifier(TeamConfig(official_lag=10))
    tc = _TrackColour(seg=SideSegments(team=1, starts=[2], teams=[1]))
    for frame, label in ((2, 1), (50, TEAM_OFFICIAL)):
        tc.label(frame, label)
    clf._tracks[7] = tc
    assert [clf.recorded_team(7, f) for f in (30, 39, 40, 49, 50, 80)] == \
        [1, 1, TEAM_UNKNOWN, TEAM_UNKNOWN, TEAM_OFFICIAL, TEAM_OFFICIAL]


def test_refit_step_moves_a_jumping_centre_a_bounded_share_of_the_way():
    rng = np.random.default_rng(2)
    people = {t: t % 2 for t in range(1, 11)}
    moved = {}
    for step in (1.0, 0.2):
        clf = TeamClassifier(TeamConfig(officials=False, refit_step=step, refit_frames=50, refit_settle=100,
                                        history=20))
        for k, frame in enumerate(_frames(rng, people, 200)):
            if k >= 150:  # from frame 150 on, team 1's kit reads 20 units lighter in every crop (lighting)
                frame = {t: [c + np.array([20.0, 0, 0]) if people[t] == 1 else c for c in cols]
                         for t, cols in frame.items()}
            clf.observe(frame)
        lab = min(clf.kit_lab.values(), key=lambda c: float(np.linalg.norm(c[1:] - KITS[1][1:])))
        moved[step] = float(lab[0] - KITS[1][0])
    assert moved[1.0] > 15.0  # the refit at frame 200 jumps to the new fit
    assert 2.0 < moved[0.2] < 6.0  # one step of 20 % of the way
