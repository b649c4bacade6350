"""A sheet's officials by the share of their crops nearest the officials' kit: kept while the median of
their crops reads between the kits, never a player for his shaded crops, and backdated when recorded."""

import numpy as np

from perception.analytics.team_officials import (
    colour_scores,
    crop_share_scores,
    official_onset,
    pick_officials,
)
from perception.analytics.teams import TEAM_OFFICIAL, TeamClassifier, TeamConfig, torso_colour
from perception.analytics.teamsheet import SheetEntry, TeamSheet
from perception.geometry.courts import get_court


def _crop(kit_bgr, rng, h=40, w=16):
    crop = np.empty((h, w, 3), np.uint8)
    crop[:] = (60, 140, 60)  # pitch
    crop[int(0.1 * h):int(0.9 * h), 4:w - 4] = np.clip(np.array(kit_bgr) + rng.normal(0, 6, 3), 0, 255)
    return crop


def _classifier(kits, people):
    sheet = TeamSheet([SheetEntry(t) for t in people.values()],
                      kits_rgb={t: (c[2], c[1], c[0]) for t, c in kits.items()})
    return TeamClassifier.from_sheet(sheet, court=get_court("football"))


def _xy(t, k):
    if t in (31, 32):  # the assistant referees run the touchlines
        return (-20.0 + 0.1 * k, 34.2 if t == 31 else -34.3)
    return (float(t) - 10.0, 0.5 * np.sin(0.1 * k + t))


def test_pick_officials_keeps_a_held_official_above_the_keep_score_only():
    scores = {1: 0.45, 2: 0.9, 3: 0.45}
    assert pick_officials(scores, 2, 0.5) == {2}
    assert pick_officials(scores, 2, 0.5, held={1}, keep_score=0.4) == {1, 2}
    assert pick_officials(scores, 2, 0.5, held={1}, keep_score=0.5) == {2}


def test_a_half_dark_referee_scores_by_his_crops_share_not_their_median():
    rng = np.random.default_rng(8)
    teams = np.array([[12.0, 0.0, 0.0], [30.0, 45.0, -25.0]])  # black, purple (weighted Lab)
    official = np.array([47.0, -40.0, 90.0])  # yellow

    def crops(n, p_yellow, own):
        pick = rng.random(n) < p_yellow
        return np.where(pick[:, None], official, own) + rng.normal(0, 2, (n, 3))

    recent = {t: crops(60, 0.0, teams[t % 2]) for t in range(1, 21)}
    recent[5] = crops(60, 0.05, teams[1])  # a player an official passed in front of
    recent[30] = crops(60, 0.4, teams[0] + 2.0)  # the referee: most of his crops read dark
    shares, rate = crop_share_scores(recent, teams, official, share=0.25)
    medians = colour_scores({t: np.median(r, axis=0) for t, r in recent.items()}, teams, official)
    assert shares[30] >= 0.5 > medians[30]  # the median of his crops reads as the black team
    assert max(s for t, s in shares.items() if t != 30) < 0.5
    assert 0.2 < rate < 0.3  # the players' median share is 0: a quarter of the crops reads 0.5


def test_official_onset_dates_a_swap_onto_the_official_to_where_his_crops_begin():
    player = [(f, 0, 4, 0.25) for f in range(1, 50)]  # a player's crops: none like the officials' kit
    referee = [(f, 3, 4, 0.25) for f in range(50, 70)]  # the track is on the referee from frame 50
    assert official_onset(player + referee, end=70, floor=1) == 50
    assert official_onset(player + referee, end=70, floor=60) == 60  # never before the floor
    assert official_onset(player, end=50, floor=1) == 50  # nothing leans that way: no backdating


def test_a_referee_whose_crops_read_half_dark_stays_an_official():
    rng = np.random.default_rng(6)
    kits = {0: (25, 25, 25), 1: (120, 40, 90), 2: (0, 255, 210)}  # black, purple; officials in yellow
    people = {t: t % 2 for t in range(1, 21)} | {30: 2, 31: 2, 32: 2}
    clf = _classifier(kits, people)
    ref_teams = []
    for k in range(160):
        frame = {t: [torso_colour(_crop(kits[v], rng)) for _ in range(2)] for t, v in people.items()}
        if k >= 30:  # then most of the referee's crops read dark (shade, shorts): their median lies between
            frame[30] = [torso_colour(_crop(kits[2] if rng.random() < 0.35 else (30, 30, 30), rng)) for _ in range(2)]
        teams = clf.observe(frame, {t: _xy(t, k) for t in people})
        ref_teams.append(teams[30])
    assert all(t == TEAM_OFFICIAL for t in ref_teams[10:])
    assert all(clf.recorded_team(30, f) == TEAM_OFFICIAL for f in range(1, 161))
    assert sum(v == TEAM_OFFICIAL for v in teams.values()) == 3


def test_a_players_shaded_crops_do_not_take_the_absent_referees_place():
    rng = np.random.default_rng(7)
    kits = {0: (110, 40, 30), 1: (230, 230, 230), 2: (20, 20, 20)}  # navy, white; officials in black
    people = {t: t % 2 for t in range(1, 21)} | {30: 2, 31: 2, 32: 2}
    clf = _classifier(kits, people)
    for k in range(200):
        frame = {t: [torso_colour(_crop(kits[v], rng)) for _ in range(3)] for t, v in people.items()}
        for t in range(2, 21, 2):  # navy players: a fifth of their crops in shade read as black as the officials'
            frame[t] = [torso_colour(_crop(kits[0] if rng.random() < 0.8 else (22, 22, 22), rng)) for _ in range(3)]
        if 60 <= k < 140:
            frame.pop(30)  # the referee out of view (no track) for 8 s
        teams = clf.observe(frame, {t: _xy(t, k) for t in frame})
        assert all(teams[t] != TEAM_OFFICIAL for t in range(1, 21)), k
    assert teams[30] == TEAM_OFFICIAL


def test_pick_officials_orders_the_running_tracks_by_their_rank():
    scores = {1: 1.0, 2: 0.95, 3: 0.6}  # 1 held by its crops' share alone (saturated)
    assert pick_officials(scores, 2, 0.5, held={1, 3}, keep_score=0.4) == {1, 2}
    rank = {1: 0.54, 2: 0.95, 3: 0.6}  # by the entry score (the median of 1's crops lies between the kits)
    assert pick_officials(scores, 2, 0.5, held={1, 3}, keep_score=0.4, rank=rank) == {2, 3}


def _dark_kit_game(rank_entry: bool) -> list[list[int]]:
    """Each frame's players taken for officials: a game whose second team's kit reads dark brown on half its
    players (a pitch-green kit dropped as background leaves the dark pixels: Hawk-Eye sim seed 18), the
    referee out of view for the first 2 s while a dark player fills his place."""
    rng = np.random.default_rng(9)
    kits = {0: (0, 120, 240), 1: (81, 104, 134), 2: (20, 20, 20)}  # orange, tan; officials in black
    people = {t: t % 2 for t in range(1, 21)} | {30: 2, 31: 2, 32: 2}
    dark = {t for t in range(1, 21, 4)}
    sheet = TeamSheet([SheetEntry(t) for t in people.values()],
                      kits_rgb={t: (c[2], c[1], c[0]) for t, c in kits.items()})
    clf = TeamClassifier.from_sheet(sheet, TeamConfig(official_rank_entry=rank_entry), court=get_court("football"))
    taken = []
    for k in range(120):
        frame = {t: [torso_colour(_crop((30, 38, 52) if t in dark else kits[v], rng)) for _ in range(3)]
                 for t, v in people.items() if t != 30 or k >= 20}
        teams = clf.observe(frame, {t: _xy(t, k) for t in frame})
        taken.append([t for t in range(1, 21) if teams[t] == TEAM_OFFICIAL] + [30] * (teams.get(30) == TEAM_OFFICIAL))
    return taken


def test_a_player_taken_before_the_referee_came_gives_him_the_place():
    assert _dark_kit_game(rank_entry=False)[-1] == [13]  # held by his crops' share: the referee never gets in
    taken = _dark_kit_game(rank_entry=True)
    assert taken[10] != [] and all(t == [30] for t in taken[40:])  # the referee by his entry score
