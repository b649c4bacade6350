"""The overlay routes on a real in-process server: /stats.json equals the hub's latest Stats, /overlay."""

from __future__ import annotations

import json
import time
import urllib.error
import urllib.request

import pytest

from dashboard.overlay import OVERLAY_PATH, stats_document
from server import codec


def _get(url: str) -> tuple[int, str, bytes]:
    try:
        with urllib.request.urlopen(url, timeout=5) as r:
            return r.status, r.headers.get("Content-Type", ""), r.read()
    except urllib.error.HTTPError as e:
        return e.code, e.headers.get("Content-Type", ""), e.read()


def test_stats_json_is_the_latest_stats_with_roster_and_team_sums(stream):
    hub = stream.local.hub
    deadline = time.monotonic() + 10
    while (hub.latest_stats is None or hub.latest_stats.frame_id < 20) and time.monotonic() < deadline:
        time.sleep(0.05)
    code, ctype, body = _get(stream.http + "/stats.json")
    assert code == 200 and ctype == "application/json"
    doc = json.loads(body)
    latest = codec.decode_stats(hub.latest_stats)
    if doc["frame_id"] != hub.latest_stats.frame_id:  # a new Stats arrived in between: ask again
        doc = stats_document(hub)
        latest = codec.decode_stats(hub.latest_stats)
    assert doc["game_id"] == "sim" and {p["player_id"] for p in doc["players"]} == set(latest)
    roster = {p.player_id: p for p in hub.hello.roster}
    for p in doc["players"]:
        ref = latest[p["player_id"]]
        assert p["distance_m"] == pytest.approx(ref.distance_m, rel=1e-6)
        assert p["sprint_count"] == ref.sprint_count and p["speed_mps"] == pytest.approx(ref.speed_mps, rel=1e-6)
        assert p["team"] == roster[p["player_id"]].team and p["number"] == roster[p["player_id"]].number
    assert sum(p["distance_m"] for p in doc["players"]) > 0
    kits = {p.team: f"#{p.kit_rgb:06x}" for p in hub.hello.roster}
    for t in doc["teams"]:
        members = [p for p in doc["players"] if p["team"] == t["team"]]
        assert t["players"] == len(members) and t["colour"] == kits[t["team"]]
        assert t["distance_m"] == pytest.approx(sum(p["distance_m"] for p in members))
        assert t["mean_distance_m"] == pytest.approx(t["distance_m"] / len(members))
        assert all(p["colour"] == t["colour"] for p in members)
    clock = doc["clock"]
    assert clock["start_us"] == hub.first_capture_us and clock["elapsed_s"] > 1.5
    assert all(p["hsr_distance_m"] == pytest.approx(sum(v for z, v in p["zone_distance_m"].items()
                                                         if float(z.split("-")[0].rstrip("+")) >= 5.5))
               for p in doc["players"])


def test_overlay_page_and_bad_query(stream):
    code, ctype, body = _get(stream.http + "/overlay?player=1")
    assert code == 200 and ctype.startswith("text/html") and body == OVERLAY_PATH.read_bytes()
    assert b"/stats.json" in body and b"background: transparent" in body
    assert _get(stream.http + "/overlay?team=1")[0] == 200
    code, _, body = _get(stream.http + "/overlay?player=abc")
    assert code == 400 and b"'player'" in body
    assert _get(stream.http + "/overlay?view=leaders&units=mps&n=5")[0] == 200
    code, _, body = _get(stream.http + "/overlay?view=scoreboard")
    assert code == 400 and b"'view'" in body and b"leaders" in body
    assert _get(stream.http + "/overlay?units=mph")[0] == 400


def test_stats_document_before_any_stats():
    class Hub:
        latest_stats = None
        hello = None
        info = None

    assert stats_document(Hub()) == {"game_id": "", "frame_id": None, "players": [], "teams": [], "hsr_mps": 5.5,
                                     "units": "kmh",
                                     "clock": {"start_us": None, "latest_us": None, "elapsed_s": None},
                                     "game_clock": None, "periods": None}


def test_stats_document_carries_the_servers_unit():
    class Hub:
        latest_stats = None
        hello = None
        info = None
        units = "mps"

    assert stats_document(Hub())["units"] == "mps"
