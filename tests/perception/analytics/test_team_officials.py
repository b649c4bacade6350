"""Teams with a team sheet: its kits (the officials' too) and its head count of officials bound who is one."""

import numpy as np

from perception.analytics.team_officials import doubted_official, mark_run
from perception.analytics.teams import TEAM_OFFICIAL, TeamClassifier, TeamConfig, torso_colour
from perception.analytics.teamsheet import SheetEntry, TeamSheet
from perception.geometry.courts import get_court

_KITS = {0: (30, 200, 240), 1: (40, 40, 200), 2: (20, 20, 20)}  # two teams and the officials
_PEOPLE = {t: t % 2 for t in range(1, 21)} | {30: 2, 31: 2, 32: 2}  # 10 + 10 players, a referee, 2 assistants

def _crop(kit_bgr, rng, h=40, w=16):
    crop = np.empty((h, w, 3), np.uint8)
    crop[:] = (60, 140, 60)  # pitch
    crop[int(0.1 * h):int(0.9 * h), 4:w - 4] = np.clip(np.array(kit_bgr) + rng.normal(0, 6, 3), 0, 255)
    return crop


def _sheet(kits_bgr: dict[int, tuple[int, int, int]], people: dict[int, int]) -> TeamSheet:
    return TeamSheet([SheetEntry(t) for t in people.values()],
                     kits_rgb={t: (c[2], c[1], c[0]) for t, c in kits_bgr.items()})


def _run(clf, people, shirts, xy, frames, rng, start=0):
    teams = {}
    for k in range(start, start + frames):
        teams = clf.observe({t: [torso_colour(_crop(shirts[t], rng)) for _ in range(2)] for t in people},
                            {t: xy(t, k) for t in people})
    return teams


def test_a_third_colour_group_keeps_the_teams_labels():
    rng = np.random.default_rng(3)
    kits = {0: (40, 40, 200), 1: (200, 200, 200), 2: (20, 20, 20)}
    people = {t: int(t > 6) for t in range(1, 11)}  # 6 + 4 players in view
    clf = TeamClassifier()
    for _ in range(40):
        before = clf.observe({t: [torso_colour(_crop(kits[k], rng))] for t, k in people.items()})
    # the officials and more players of the smaller team come into view after the first fits
    later = {20: 2, 21: 2, 22: 2} | {t: 1 for t in range(11, 15)}
    for _ in range(80):
        after = clf.observe({t: [torso_colour(_crop(kits[k], rng))] for t, k in (people | later).items()})
    assert {after[t] for t in (20, 21, 22)} == {TEAM_OFFICIAL}
    assert all(after[t] == before[t] for t in people)  # no relabelling of the teams when k goes 2 -> 3


def test_a_sheet_bounds_the_officials_by_count_colour_and_the_touchlines():
    rng = np.random.default_rng(4)
    kits, people = _KITS, _PEOPLE
    shirts = {t: kits[k] for t, k in people.items()} | {5: (45, 45, 70)}  # player 5's kit reads dark
    court = get_court("football")

    def xy(t, k):
        if t in (31, 32):  # the assistant referees run the touchlines
            return (-20.0 + 0.1 * k, 34.2 if t == 31 else -34.3)
        return (float(t) - 10.0, 0.5 * np.sin(0.1 * k + t))

    free = TeamClassifier()
    sheet = TeamClassifier.from_sheet(_sheet(kits, people), court=court)
    assert sheet._officials == 3
    for k in range(100):
        frame = {t: [torso_colour(_crop(shirts[t], rng)) for _ in range(2)] for t in people}
        by_colour = free.observe(frame)
        by_sheet = sheet.observe(frame, {t: xy(t, k) for t in people})
    assert sum(v == TEAM_OFFICIAL for v in by_sheet.values()) == 3
    assert {by_sheet[t] for t in (30, 31, 32)} == {TEAM_OFFICIAL}
    assert by_sheet[5] == by_sheet[1] != by_sheet[2]  # the dark-reading player stays in his team
    assert by_colour[5] == TEAM_OFFICIAL  # colours alone take him for one


def test_a_team_dressed_like_the_officials_the_assistants_still_found_by_the_lines():
    rng = np.random.default_rng(5)
    kits = {0: (25, 25, 25), 1: (40, 40, 200), 2: (20, 20, 20)}  # team 0 plays in the officials' black
    people = {t: t % 2 for t in range(1, 21)} | {31: 2, 32: 2}
    shirts = {t: kits[k] for t, k in people.items()}
    sheet = TeamClassifier.from_sheet(_sheet(kits, people), court=get_court("football"))

    def xy(t, k):
        return (-20.0 + 0.1 * k, 34.2 if t == 31 else -34.3) if t in (31, 32) else (float(t) - 10.0, 1.0)

    teams = _run(sheet, people, shirts, xy, 80, rng)
    assert {teams[t] for t in (31, 32)} == {TEAM_OFFICIAL}
    assert {teams[t] for t in people if people[t] == 0} == {teams[2]} and teams[2] in (0, 1)  # no player taken


def test_a_sheet_without_officials_names_no_kit_group_officials():
    kits = {0: (30, 200, 240), 1: (40, 40, 200)}
    clf = TeamClassifier.from_sheet(_sheet(kits, {1: 0, 2: 1}))
    assert clf.config.officials is False and clf._officials is None
    assert TeamClassifier.from_sheet(TeamSheet()).config == TeamConfig()  # an empty sheet: colours decide


def test_the_simulated_games_sheet_has_its_kits_and_officials():
    from types import SimpleNamespace

    from perception.sim.bodies import team_kits
    from perception.tools.analytics.e2e import sim_team_sheet

    gts = [SimpleNamespace(player_ids=np.array([1, 2, 3]), teams=np.array([0, 1, 2]))]
    sheet = sim_team_sheet(SimpleNamespace(gts=gts), 5)
    assert [e.team for e in sheet.entries] == [0, 1, 2]
    assert sheet.kits_bgr() == team_kits(5)
    gts = [SimpleNamespace(player_ids=np.array([1, 2]), teams=np.array([0, 1]))]
    assert TEAM_OFFICIAL not in sim_team_sheet(SimpleNamespace(gts=gts), 5).kits_rgb


def test_stats_e2e_names_a_bad_team_sheet(tmp_path, capsys):
    from perception.cli import main

    bad = tmp_path / "sheet.yaml"
    bad.write_text("teams: [{team: 3}]\n")
    assert main(["eval", "stats-e2e", "--team-sheet", str(bad)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--team-sheet" in err[0] and "teams[0].team" in err[0]


def test_stats_e2e_names_a_cache_that_is_a_file_before_any_work(tmp_path, capsys):
    from perception.cli import main

    f = tmp_path / "cache"
    f.write_text("not a directory\n")
    assert main(["eval", "stats-e2e", "--cache", str(f)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--cache" in err[0] and "not a directory" in err[0]


def test_a_track_that_met_an_official_shows_no_team_for_a_while_when_asked():
    """A tracker swap at the referee (Hawk-Eye sim 22): the player's track takes the referee and keeps the
    player's team until its crops score an official; ``official_contact_m`` withholds it live."""
    kits, people = _KITS, _PEOPLE
    court = get_court("football")

    def xy(t, k):
        if t in (31, 32):
            return (-20.0 + 0.1 * k, 34.2 if t == 31 else -34.3)
        if t in (1, 30) and k >= 100:  # player 1 and the referee meet
            return (0.3 if t == 1 else 0.0, 0.0)
        return (3.0 * t - 30.0, 5.0 + 0.5 * np.sin(0.1 * k + t))

    out = {}
    for contact in (0.0, 1.5):
        rng = np.random.default_rng(5)
        config = TeamConfig(official_contact_m=contact)
        clf = TeamClassifier.from_sheet(_sheet(kits, people), config, court=court)
        shirts = {t: kits[k] for t, k in people.items()}
        before = _run(clf, people, shirts, xy, 100, rng)
        # the swap: track 1 on the referee, track 30 on player 1
        shirts[1], shirts[30] = shirts[30], shirts[1]
        after = _run(clf, people, shirts, xy, 3, rng, start=100)
        out[contact] = (before, after, [clf.recorded_team(1, f) for f in range(1, 104)])
    (before, after, rec), (c_before, c_after, c_rec) = out[0.0], out[1.5]
    assert before[1] == 1 and before[30] == TEAM_OFFICIAL and c_before == before  # apart: the same teams
    assert after[1] == 1  # the old rule: the track on the referee shows the player's team
    assert c_after[1] == -1  # withheld after the contact
    assert c_after[2] == after[2] != -1  # a track that met no official keeps its team
    assert c_rec == rec  # the recorded teams are unchanged


def test_the_track_next_in_line_for_an_empty_official_place_shows_no_team():
    """The referee's crops read like a team's for a while (Hawk-Eye sim 22, 26.8 s: his kit reads between the
    teams'): he loses his place and, under the old rule, shows his track's side vote, a team, until he takes it
    back; next in line for the empty place he now shows no team (``official_doubt``), players untouched."""
    kits, people = _KITS, _PEOPLE
    court = get_court("football")

    def xy(t, k):
        if t in (31, 32):
            return (-20.0 + 0.1 * k, 34.2 if t == 31 else -34.3)
        if t == 30:  # the referee, inside the pitch
            return (0.0, -10.0 + 0.5 * np.sin(0.1 * k))
        return (3.0 * t - 30.0, 5.0 + 0.5 * np.sin(0.1 * k + t))

    out = {}
    for doubt in (False, True):
        rng = np.random.default_rng(5)
        config = TeamConfig(official_doubt=doubt, official_doubt_recorded=False)
        clf = TeamClassifier.from_sheet(_sheet(kits, people), config, court=court)
        shirts = {t: kits[k] for t, k in people.items()}
        _run(clf, people, shirts, xy, 100, rng)
        shirts[30] = (40, 40, 160)  # shaded, his crops near team 1's kit
        frames = []
        for k in range(100, 180):
            shirts[30] = kits[2] if k >= 126 else shirts[30]
            frames.append(_run(clf, people, shirts, xy, 1, rng, start=k))
        out[doubt] = (frames, [clf.recorded_team(30, f) for f in range(1, 181)])
    (old, old_rec), (new, new_rec) = out[False], out[True]
    assert sum(f[30] == 1 for f in old) >= 10  # the old rule: the referee in team 1 for a while
    assert all(f[30] in (-1, TEAM_OFFICIAL) for f in new) and sum(f[30] == -1 for f in new) >= 10
    assert old[-1][30] == new[-1][30] == TEAM_OFFICIAL  # his place back
    assert all(f[t] == g[t] for f, g in zip(old, new, strict=True) for t in range(1, 21))  # players untouched
    assert new_rec == old_rec  # the recorded teams are unchanged (without official_doubt_recorded)


def _xy(t, k):
    """The football test pitch: the two assistants on the touchlines (31, 32), the referee (30) in the middle,
    the players in a row."""
    if t in (31, 32):
        return (-20.0 + 0.1 * k, 34.2 if t == 31 else -34.3)
    if t == 30:
        return (0.0, -10.0 + 0.5 * np.sin(0.1 * k))
    return (3.0 * t - 30.0, 5.0 + 0.5 * np.sin(0.1 * k + t))


def _referee_out_of_place(recorded: bool, back: int = 200, end: int = 230):
    """The referee's crops read like team 1's for a while: out of his place, next in line for it, then back
    (Hawk-Eye sim 171: his dark skin fills his crops), longer than the official run's backdating reaches
    (``official_history``). Returns the classifier after ``end`` frames and the frames
    his team was withheld live."""
    kits, people = _KITS, _PEOPLE
    court = get_court("football")

    rng = np.random.default_rng(5)
    clf = TeamClassifier.from_sheet(_sheet(kits, people), TeamConfig(official_doubt_recorded=recorded), court=court)
    shirts = {t: kits[k] for t, k in people.items()}
    _run(clf, people, shirts, _xy, 100, rng)
    withheld = []
    for k in range(100, end):
        shirts[30] = kits[2] if k >= back else (30, 30, 110)  # between team 1 and the officials
        _run(clf, people, shirts, _xy, 1, rng, start=k)
        withheld += [clf.frame] if 30 in clf.withheld() else []
    return clf, withheld


def test_a_recorded_official_next_in_line_for_his_own_place_is_an_official():
    """Recorded, the frames the referee was withheld as next in line for the place he holds before and after
    (in the same side segment) are an official's (``official_doubt_recorded``); the old relabel gave them his
    track's side vote, a team. Players' recorded teams untouched."""
    (old, old_held), (new, new_held) = _referee_out_of_place(False), _referee_out_of_place(True)
    assert old_held == new_held and len(new_held) >= 10  # the live teams are the same
    old_rec = {f: old.recorded_team(30, f) for f in new_held}
    assert sum(t in (0, 1) for t in old_rec.values()) >= 0.5 * len(new_held)  # the old relabel: in a team
    assert all(new.recorded_team(30, f) == TEAM_OFFICIAL for f in new_held)
    assert all(old.recorded_team(t, f) == new.recorded_team(t, f) for t in range(1, 21) for f in range(1, 231))


def test_doubted_official_needs_the_doubt_and_an_official_run_in_the_segment():
    labels = [(1, 0), (50, TEAM_OFFICIAL), (80, 0)]  # an official 50-79, team 0 around it
    doubt = [[90, 99]]
    assert doubted_official(95, doubt, labels, 200, [1], TEAM_OFFICIAL)
    assert not doubted_official(100, doubt, labels, 200, [1], TEAM_OFFICIAL)  # not withheld then
    assert not doubted_official(95, doubt, labels, 200, [1, 85], TEAM_OFFICIAL)  # the run in an earlier segment
    assert not doubted_official(95, doubt, [(1, 0)], 200, [1], TEAM_OFFICIAL)  # never an official: a player
    assert not doubted_official(95, doubt, labels, 200, [], TEAM_OFFICIAL)  # no side yet
    runs: list[list[int]] = []
    for f in (3, 4, 5, 9, 9, 10):
        mark_run(runs, f)
    assert runs == [[3, 5], [9, 10]]


def test_a_former_official_leads_the_doubt_over_a_player_scoring_near_him():
    """Player 5's kit reads like the referee's while the referee is out of his place: without a lead the doubt
    sometimes goes to the player and the referee shows his team vote; with ``official_doubt_lead`` the track
    that held the place since its last side change is the one withheld."""
    court = get_court("football")

    out = {}
    for lead in (0.0, 0.1):
        rng = np.random.default_rng(5)
        clf = TeamClassifier.from_sheet(_sheet(_KITS, _PEOPLE), TeamConfig(official_doubt_lead=lead), court=court)
        shirts = {t: _KITS[k] for t, k in _PEOPLE.items()} | {5: (30, 30, 110)}
        _run(clf, _PEOPLE, shirts, _xy, 100, rng)
        frames = []
        for k in range(100, 230):
            shirts[30] = _KITS[2] if k >= 200 else (30, 30, 110)
            frames.append(_run(clf, _PEOPLE, shirts, _xy, 1, rng, start=k))
        out[lead] = frames
    old, new = out[0.0], out[0.1]
    in_team = [sum(f[30] in (0, 1) for f in fs) for fs in (old, new)]
    five_withheld = [sum(f[5] == -1 for f in fs) for fs in (old, new)]
    assert in_team[1] < in_team[0] and five_withheld[1] < five_withheld[0]
    assert all(f[t] == g[t] for f, g in zip(old, new, strict=True) for t in range(1, 21) if t != 5)


def _official_on_a_new_track(lead_in: bool, leans_from: int = 71):
    """An official's new track as on Hawk-Eye sim 182: no live label for its first frames (71-83), a team
    for a moment (84-111), then the official (112 on); its crops lean to the officials' kit from
    ``leans_from``."""
    from perception.analytics.teams import TEAM_UNKNOWN, _TrackColour

    clf = TeamClassifier(TeamConfig(official_lead_in=lead_in))
    tc = _TrackColour()
    tc.runs = [(71, TEAM_UNKNOWN), (84, 1), (112, TEAM_OFFICIAL)]
    tc.offcrops = [(f, 3 if f >= leans_from else 0, 3, 0.3) for f in range(71, 200)]
    tc.seg.first, tc.seg.team, tc.seg.starts, tc.seg.teams = 71, 1, [71], [1]
    tc.lines.last = 199
    clf._tracks[61] = tc
    return clf


def test_an_officials_unlabelled_first_frames_follow_his_official_run_with_official_lead_in():
    old, new = _official_on_a_new_track(False), _official_on_a_new_track(True)
    assert [old.recorded_team(61, f) for f in range(71, 84)] == [1] * 13  # his track's side vote: a team
    assert [new.recorded_team(61, f) for f in range(71, 84)] == [TEAM_OFFICIAL] * 13
    assert all(old.recorded_team(61, f) == new.recorded_team(61, f) == TEAM_OFFICIAL for f in range(84, 200))
    late = _official_on_a_new_track(True, leans_from=100)  # his crops lean to the officials only from 100
    assert all(late.recorded_team(61, f) != TEAM_OFFICIAL for f in range(71, 84))
