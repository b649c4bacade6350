"""Whole-game totals from /stats.json documents (restart carried, replay restart reset), HSR, colours, units."""

from __future__ import annotations

import pytest

from dashboard.tables import player_table, team_table
from dashboard.totals import ServerTotals, hsr_choices, hsr_distance, team_colours
from dashboard.units import UNITS, units_named
from perception.errors import ConfigError


def _row(pid: int, t: float, d: float, top: float, speed: float = 1.0, team: int = 0) -> dict:
    return {"player_id": pid, "team": team, "number": pid, "name": "", "playing_time_s": t, "distance_m": d,
            "speed_mps": speed, "mean_speed_mps": d / t, "top_speed_mps": top, "sprint_distance_m": 0.0,
            "sprint_time_s": 0.0, "sprint_count": 1, "jog_time_s": 0.0, "accelerations": 2, "decelerations": 1,
            "metres_per_minute": 60 * d / t, "zone_time_s": {"0-4": t}, "zone_distance_m": {"0-4": d / 2, "5.5+": d / 2}}


def _doc(frame: int, start: int, latest: int, players: list[dict], game: str = "g") -> dict:
    return {"game_id": game, "frame_id": frame, "clock": {"start_us": start, "latest_us": latest},
            "players": players}


def test_a_live_server_restart_is_carried_and_a_replay_restart_resets():
    tot = ServerTotals()
    tot.update(_doc(100, 0, 10_000_000, [_row(1, 10.0, 30.0, 6.0)]))
    tot.update(_doc(200, 0, 20_000_000, [_row(1, 20.0, 60.0, 7.0), _row(2, 5.0, 10.0, 4.0)]))
    assert tot.players()[0]["distance_m"] == 60.0 and tot.elapsed_s == 20.0
    # the server restarts 5 s later: frame ids and totals start again
    tot.update(_doc(30, 25_000_000, 28_000_000, [_row(1, 3.0, 9.0, 5.0, speed=2.5)]))
    p1, p2 = tot.players()
    assert tot.restarts == 1 and p1["distance_m"] == 69.0 and p1["playing_time_s"] == 23.0
    assert p1["top_speed_mps"] == 7.0 and p1["speed_mps"] == 2.5 and p1["sprint_count"] == 2
    assert p1["metres_per_minute"] == pytest.approx(60 * 69 / 23) and p1["zone_distance_m"]["5.5+"] == 34.5
    assert p2["distance_m"] == 10.0 and p2["speed_mps"] == 0.0  # not in the new run: kept, not moving
    assert tot.elapsed_s == 28.0  # the game clock keeps the first run's origin
    tot.update(_doc(40, 25_000_000, 29_000_000, [_row(1, 4.0, 12.0, 5.0)]))  # the new run goes on
    assert tot.players()[0]["distance_m"] == 72.0 and tot.restarts == 1
    # a restart seen late (the new run already past the old frame ids): its clock's start changed
    tot.update(_doc(900, 40_000_000, 60_000_000, [_row(1, 20.0, 50.0, 6.5)]))
    assert tot.restarts == 2 and tot.players()[0]["distance_m"] == 122.0 and tot.elapsed_s == 60.0
    # a replay starting over: time went back, so the totals start again
    tot.update(_doc(5, 40_000_000, 40_500_000, [_row(1, 0.5, 1.0, 2.0)]))
    assert tot.restarts == 0 and [p["distance_m"] for p in tot.players()] == [1.0]
    tot.update(_doc(6, 0, 1_000_000, [_row(9, 1.0, 2.0, 2.0)], game="other"))  # another game
    assert [p["player_id"] for p in tot.players()] == [9] and tot.game_id == "other"


def test_hsr_team_table_colours_and_units():
    zones = {"0-1": 10.0, "1-2": 20.0, "2-4": 30.0, "4-5.5": 40.0, "5.5-7": 50.0, "7+": 60.0}
    assert hsr_distance(zones, 5.5) == 110.0 and hsr_distance(zones, 7.0) == 60.0 and hsr_distance(zones, 0) == 210
    assert hsr_choices(zones) == [1.0, 2.0, 4.0, 5.5, 7.0]
    roster = {1: {"team": 0, "kit_rgb": 0x1000FF}, 2: {"team": 0, "kit_rgb": 0x1000FF}, 3: {"team": 1, "kit_rgb": 0},
              4: {"team": 2, "kit_rgb": 0x111111}}
    colours = team_colours(roster)
    assert colours[0] == "#1000ff" and colours[1] == "#d62728" and colours[2] == "#111111"
    rows = [_row(1, 10.0, 40.0, 8.0, speed=4.0), _row(2, 10.0, 20.0, 6.0), _row(3, 10.0, 30.0, 5.0, team=2)]
    df = player_table(rows, units=UNITS["kmh"])
    assert df["top_speed"].tolist() == pytest.approx([28.8, 21.6, 18.0]) and df.loc[0, "pct_of_top"] == 50.0
    assert df["hsr_m"].tolist() == [20.0, 10.0, 15.0]
    teams = team_table(df, UNITS["kmh"])
    assert teams["team"].tolist() == [0]  # officials (team 2) in no team
    t = teams.iloc[0]
    assert t["distance m"] == 60.0 and t["distance per player m"] == 30.0 and t["sprints"] == 2
    assert t["top km/h"] == pytest.approx(28.8) and t["mean top km/h"] == pytest.approx(25.2)
    assert t["m/min"] == pytest.approx(180.0) and t["HSR m"] == 30.0
    assert units_named("km/h").key == "kmh" and units_named("m/s").factor == 1.0
    with pytest.raises(ConfigError, match="dashboard.units"):
        units_named("mph")
