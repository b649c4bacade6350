"""Teams announced after Hello (Roster messages: the live kit-colour teams) reach /stats.json and the dashboard."""

from __future__ import annotations

from types import SimpleNamespace

from dashboard.overlay import stats_document
from dashboard.stream_client import StreamReader
from perception.io.wire import pb
from perception.io.wire_stats import encode_stats
from perception.types import PlayerStats


def _hub(roster: dict) -> SimpleNamespace:
    stats = {pid: PlayerStats(pid, playing_time_s=10.0, distance_m=10.0 * pid) for pid in (1, 2, 3, 4)}
    hello = pb.Hello(roster=[pb.PlayerProfile(player_id=4, team=1, number=9, kit_rgb=0x0000FF)])
    return SimpleNamespace(latest_stats=encode_stats(stats, 5, heatmaps=False), hello=hello, info=None,
                           roster=roster, latest_periods=None)


def test_stats_json_takes_the_teams_announced_since_hello():
    roster = {1: pb.PlayerProfile(player_id=1, team=0, kit_rgb=0xFF0000),
              2: pb.PlayerProfile(player_id=2, team=3, height_m=1.8),  # a measured profile: no team
              4: pb.PlayerProfile(player_id=4, team=3, height_m=1.9)}  # ... leaves the Hello's team standing
    doc = stats_document(_hub(roster))
    assert {r["player_id"]: r["team"] for r in doc["players"]} == {1: 0, 2: -1, 3: -1, 4: 1}
    row = next(r for r in doc["players"] if r["player_id"] == 1)
    assert row["colour"] == "#ff0000"  # the announced kit colour
    team0 = next(t for t in doc["teams"] if t["team"] == 0)
    assert (team0["players"], team0["distance_m"]) == (1, 10.0)


def test_an_announced_official_is_in_no_team_total():
    roster = {1: pb.PlayerProfile(player_id=1, team=0), 3: pb.PlayerProfile(player_id=3, team=2)}
    doc = stats_document(_hub(roster))
    assert 2 not in {t["team"] for t in doc["teams"]}


def test_the_dashboard_reader_keeps_announced_teams_over_hello():
    reader = StreamReader("ws://127.0.0.1:9/")
    reader.hello = pb.Hello(roster=[pb.PlayerProfile(player_id=4, team=1, number=9, kit_rgb=0x0000FF)])
    reader._on_roster([pb.PlayerProfile(player_id=1, team=0, kit_rgb=0xFF0000),
                       pb.PlayerProfile(player_id=4, team=3, height_m=1.9)])
    roster = reader.roster()
    assert roster[1] == {"team": 0, "number": 0, "name": "", "kit_rgb": 0xFF0000}
    assert roster[4]["team"] == 1 and roster[4]["number"] == 9
