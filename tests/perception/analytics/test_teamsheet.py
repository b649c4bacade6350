import json

import numpy as np
import pandas as pd
import pytest

from perception.analytics.teams import TeamClassifier, TeamConfig, bgr_to_lab, torso_colour
from perception.analytics.teamsheet import load_team_sheet
from perception.cli import main
from perception.errors import DataSourceError

SHEET = """
teams:
  - team: 0
    name: Home
    kit: "#7a1f8a"
    players: [{number: 7, name: A. Player, id: 1}, {number: 9, name: C. Player}]
  - team: 1
    name: Away
    kit: "#2e7d32"
    players: [{number: 4, name: B. Player, id: 2}]
officials: [{name: Referee, id: 3}]
kit_officials: "#111111"
"""


def test_a_team_sheet_is_read(tmp_path):
    path = tmp_path / "sheet.yaml"
    path.write_text(SHEET)
    sheet = load_team_sheet(path)
    assert sheet.roster_size == 4 and sheet.official_ids() == {3}
    assert sheet.bound()[1].name == "A. Player" and sheet.bound()[2].team == 1
    assert sheet.kits_rgb[0] == (0x7A, 0x1F, 0x8A) and sheet.kits_bgr()[0] == (0x8A, 0x1F, 0x7A)


@pytest.mark.parametrize("text,field", [("teams: [{team: 5}]", "teams[0].team"),
                                        ("teams: [{team: 0, kit: red}]", "teams[0].kit"),
                                        ("teams: [{team: 0, players: [{id: 0}]}]", "teams[0].players[0].id"),
                                        ("officials: [{name: R, shirt: 1}]", "officials[0]")])
def test_a_bad_team_sheet_names_the_field(tmp_path, text, field):
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    with pytest.raises(DataSourceError) as err:
        load_team_sheet(path)
    assert field in str(err.value) and "bad.yaml" in str(err.value)


def test_stats_with_a_team_sheet_leaves_officials_out(tmp_path, capsys):
    t = np.arange(0, 10.0, 0.1)
    df = pd.concat([pd.DataFrame({"t": t, "player_id": pid, "x": v * t, "y": 0.0}) for pid, v in
                    ((1, 2.0), (2, 3.0), (3, 1.0))])
    table = tmp_path / "samples.csv"
    df.to_csv(table, index=False)
    sheet = tmp_path / "sheet.yaml"
    sheet.write_text(SHEET)
    teams_csv = tmp_path / "teams.csv"
    assert main(["stats", str(table), "--team-sheet", str(sheet), "--json", "--teams-csv", str(teams_csv)]) == 0
    rows = json.loads(capsys.readouterr().out)
    assert [r["player_id"] for r in rows] == [1, 2]
    assert rows[0]["name"] == "A. Player" and rows[0]["team"] == 0 and rows[1]["number"] == 4
    teams = pd.read_csv(teams_csv)
    assert sorted(teams["team"]) == [0, 1] and set(teams["players"]) == {1}


def _person(kit_bgr, rng, h=40, w=16):
    crop = np.empty((h, w, 3), np.uint8)
    crop[:] = (60, 140, 60)  # pitch
    crop[int(0.1 * h):int(0.9 * h), 4:w - 4] = np.clip(np.array(kit_bgr) + rng.normal(0, 6, 3), 0, 255)
    return crop


def test_kit_colours_cluster_into_two_teams_and_officials_with_hysteresis():
    rng = np.random.default_rng(0)
    kits = {0: (140, 30, 120), 1: (40, 40, 200), 2: (20, 20, 20)}
    people = {tid: tid % 3 if tid < 9 else tid % 2 for tid in range(1, 14)}  # 3 officials, 5 + 5 players
    clf = TeamClassifier()
    for _ in range(60):
        teams = clf.observe({tid: [torso_colour(_person(kits[k], rng))] for tid, k in people.items()})
    pred = {tid: teams[tid] for tid in people}
    officials = {tid for tid, k in people.items() if k == 2}
    assert {pred[t] for t in officials} == {2}
    for k in (0, 1):
        assert len({pred[t] for t, kk in people.items() if kk == k}) == 1
    assert pred[1] != pred[2] and pred[1] in (0, 1)
    one = next(t for t, k in people.items() if k == 0)
    before = pred[one]
    for _ in range(3):  # a few frames in another colour (an occluding team-mate) do not flip the team
        teams = clf.observe({one: [torso_colour(_person(kits[1], rng))]})
    assert teams[one] == before
    lab = clf.kit_lab[pred[1]]
    assert np.linalg.norm(lab - bgr_to_lab(np.array(kits[people[1]], float))) < 15


def test_an_id_swap_to_the_other_team_flips_within_half_a_second_and_one_odd_track_is_no_official():
    rng = np.random.default_rng(1)
    kits = {0: (200, 200, 200), 1: (40, 40, 200)}
    people = {tid: tid % 2 for tid in range(1, 11)}
    clf = TeamClassifier()
    for _ in range(60):
        teams = clf.observe({tid: [torso_colour(_person(kits[k], rng))] for tid, k in people.items()}
                            | {99: [torso_colour(_person((30, 200, 240), rng))]})  # one track in yellow
    assert 2 not in teams.values() and {teams[t] for t in people} == {0, 1}  # the odd yellow track: no official
    before = teams[1]
    flipped_at = None
    for k in range(30):  # track 1 now follows a player of the other team, seen by 3 cameras
        teams = clf.observe({tid: [torso_colour(_person(kits[1 - kk if tid == 1 else kk], rng)) for _ in range(3)]
                             for tid, kk in people.items()})
        if flipped_at is None and teams[1] != before:
            flipped_at = k
    assert flipped_at is not None and 1 <= flipped_at <= 5 and teams[1] == teams[2]


def test_a_roster_without_officials_keeps_a_third_kit_group_out_of_the_officials():
    rng = np.random.default_rng(2)
    kits = {0: (140, 30, 120), 1: (40, 40, 200), 2: (20, 20, 20)}
    people = {tid: tid % 3 if tid < 9 else tid % 2 for tid in range(1, 14)}  # three tracks in a far third colour

    def frame():
        return {tid: [torso_colour(_person(kits[k], rng))] for tid, k in people.items()}

    free, none = TeamClassifier(), TeamClassifier(TeamConfig(officials=False))
    first = [none.observe(frame()) for _ in range(4)]
    assert all(first[0][t] == -1 for t in people)  # no team until the evidence is sure ...
    assert all(first[-1][t] in (0, 1) for t, k in people.items() if k != 2)  # ... within a few frames
    for _ in range(60):
        by_colour, by_sheet = free.observe(frame()), none.observe(frame())
    third = [t for t, k in people.items() if k == 2]
    assert {by_colour[t] for t in third} == {2}  # without a roster: officials
    assert 2 not in by_sheet.values()  # the roster has none: the third group is no team's and no officials
    for k in (0, 1):
        assert len({by_sheet[t] for t, kk in people.items() if kk == k}) == 1
    assert by_sheet[1] != by_sheet[2]
