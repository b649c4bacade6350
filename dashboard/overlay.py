"""The broadcaster overlay: HTTP routes the stream server mounts (``server.app`` calls `routes`).

- ``/overlay``: a transparent HTML page (``server/static/overlay.html``) for an OBS / vMix browser source:
  ``?player=ID`` a team-coloured lower third (live speed, distance, sprints), ``?team=N`` the team's,
  ``?view=leaders`` a top-speed leaderboard, ``?view=teams`` a team comparison, ``?view=clock`` the game clock
  alone (every view shows the clock box, period and time, when the stream has a game clock; ``&clock=0`` hides
  it); ``&units=kmh|mps`` (default: the server's ``--units``, as the dashboard), ``&token=`` (passed on to ``/stats.json``). It fades out when the data is stale or
  the server is gone.
- ``/stats.json``: the latest Stats of the stream as JSON with the game clock (period, time, running, ended),
  team colours (roster ``kit_rgb``), HSR distance, team totals and the per-period splits (the overlay and the
  dashboard poll it; other graphics systems may too).

Why JSON polling and not the WebSocket: the stats channel ticks at about 1 Hz, so a 1 s poll shows the
same numbers as a socket would; the page needs no protobuf decoder (protobufjs is not bundled, and a
hand-written decoder would be a second copy of the schema to keep in step); and a browser source that
reloads or loses the network recovers on its next poll with nothing to reconnect.
"""

from __future__ import annotations

import json
from pathlib import Path
from urllib.parse import parse_qs, urlsplit

from dashboard.totals import (
    FALLBACK_COLOURS,
    HSR_DEFAULT_MPS,
    TEAM_OFFICIALS,
    hsr_distance,
    team_colours,
    team_entries,
)
from perception.analytics.clock import period_label
from perception.analytics.tables import stats_json
from server import codec

__all__ = ["routes", "stats_document", "team_rows", "OVERLAY_PATH", "OVERLAY_VIEWS"]

OVERLAY_PATH = Path(__file__).resolve().parents[1] / "server" / "static" / "overlay.html"
OVERLAY_VIEWS = ("player", "team", "leaders", "teams", "clock")  # lower third, team lower third, leaderboard,
#                                                                   team comparison, the game clock alone
_OVERLAY_CHOICES = {"view": OVERLAY_VIEWS, "units": ("kmh", "mps"), "clock": ("0", "1")}


def stats_document(hub) -> dict:
    """The ``/stats.json`` body: game, frame id, stream clock, game clock, per-player stats (with team, number,
    name, kit colour, HSR distance), per-team totals and averages (officials, roster team 2, in none) and the
    per-period splits.

    Args:
        hub: a `server.hub.Hub` (reads ``latest_stats`` and its clock, ``latest_periods``, the capture times and
            the Hello roster).
    Returns:
        {"game_id", "frame_id", "clock": {"start_us", "latest_us", "elapsed_s"}, "game_clock": {...} or None,
        "hsr_mps", "units" ("kmh" | "mps": the server's --units), "players": [...], "teams": [...],
        "periods": [{"period", "label", "players", "teams"}] or None}
        (players empty before the first Stats; clock values None before the first frame; ``periods`` None
        when the server keeps no splits: no game clock, or a stream worker / edge).
    """
    msg = getattr(hub, "latest_stats", None)
    hello = getattr(hub, "hello", None)
    roster = {int(p.player_id): p for p in hello.roster} if hello is not None else {}
    roster.update(live_roster(hub))
    colours = team_colours({pid: {"team": p.team, "kit_rgb": p.kit_rgb} for pid, p in roster.items()})
    players = _rows(codec.decode_stats(msg), roster, colours) if msg is not None else []
    game_clock = codec.decode_clock(msg, getattr(hub, "latest_stats_us", 0) or 0) if msg is not None else None
    return {"game_id": hub.info.game_id if getattr(hub, "info", None) is not None else "",
            "frame_id": int(msg.frame_id) if msg is not None else None, "clock": _clock(hub),
            "game_clock": game_clock.to_json() if game_clock is not None else None,
            "hsr_mps": HSR_DEFAULT_MPS, "units": getattr(hub, "units", "kmh"),
            "players": players, "teams": team_rows(players, colours),
            "periods": _periods(getattr(hub, "latest_periods", None), roster, colours, game_clock)}


def live_roster(hub) -> dict:
    """The roster entries announced since Hello (``Roster`` messages) that name a team (``team_entries``)."""
    return team_entries(dict(getattr(hub, "roster", None) or {}).values())


def _rows(stats: dict, roster: dict, colours: dict) -> list[dict]:
    """``/stats.json`` player rows of PlayerStats: team, number, name, kit colour and HSR distance added."""
    rows = []
    for row in stats_json(stats, {pid: int(p.team) for pid, p in roster.items()}):
        p = roster.get(row["player_id"])
        row["number"] = int(p.number) if p is not None else 0
        row["name"] = p.name if p is not None else ""
        row.setdefault("team", -1)
        row["colour"] = colours.get(row["team"], FALLBACK_COLOURS[-1])  # the team's kit colour
        row["hsr_distance_m"] = hsr_distance(row["zone_distance_m"], HSR_DEFAULT_MPS)
        rows.append(row)
    return rows


def _periods(splits: dict | None, roster: dict, colours: dict, clock) -> list[dict] | None:
    """The per-period splits ((player_id, period) -> PlayerStats) as rows and team rows, period by period."""
    if splits is None:
        return None
    out = []
    for period in sorted({per for _pid, per in splits}):
        rows = _rows({pid: s for (pid, per), s in splits.items() if per == period}, roster, colours)
        label = period_label(period, clock.periods, clock.sport) if clock is not None else str(period)
        out.append({"period": period, "label": label, "players": rows, "teams": team_rows(rows, colours)})
    return out


def _clock(hub) -> dict:
    hello = getattr(hub, "hello", None)
    start = int(hello.start_time_us) if hello is not None and hello.start_time_us else None
    start = start if start is not None else getattr(hub, "first_capture_us", None)
    latest = getattr(hub, "latest_stats_us", None)
    elapsed = None if start is None or latest is None else round(max(0.0, (latest - start) / 1e6), 3)
    return {"start_us": start, "latest_us": latest, "elapsed_s": elapsed}


def team_rows(players: list[dict], colours: dict[int, str] | None = None) -> list[dict]:
    """Per team (officials left out): players, summed distance / HSR / sprints / accelerations, the best
    top speed, the mean of distance and top speed per player, mean current speed and m/min (summed
    distance over summed playing time)."""
    colours = colours or FALLBACK_COLOURS
    out: dict[int, dict] = {}
    for row in players:
        if row["team"] == TEAM_OFFICIALS:
            continue
        tr = out.setdefault(row["team"], {"team": row["team"], "colour": colours.get(row["team"], "#2ca02c"),
                                          "players": 0, "distance_m": 0.0, "hsr_distance_m": 0.0,
                                          "sprint_count": 0, "accelerations": 0, "decelerations": 0,
                                          "top_speed_mps": 0.0, "speed_mps": 0.0, "playing_time_s": 0.0,
                                          "mean_top_speed_mps": 0.0})
        tr["players"] += 1
        for k in ("distance_m", "hsr_distance_m", "sprint_count", "accelerations", "decelerations", "speed_mps",
                  "playing_time_s", "mean_top_speed_mps"):
            tr[k] += row.get("top_speed_mps" if k == "mean_top_speed_mps" else k, 0)
        tr["top_speed_mps"] = max(tr["top_speed_mps"], row["top_speed_mps"])
    for tr in out.values():
        n = tr["players"]
        tr["speed_mps"] /= n  # mean current speed of the team
        tr["mean_top_speed_mps"] /= n
        tr["mean_distance_m"] = tr["distance_m"] / n
        tr["metres_per_minute"] = 60.0 * tr["distance_m"] / tr["playing_time_s"] if tr["playing_time_s"] > 0 else 0.0
    return [out[k] for k in sorted(out)]


def routes(hub) -> dict:
    """``{"/overlay": handler, "/stats.json": handler}`` for `server.app.StreamServer`.

    Handlers take the websockets Request and return (status, content type, body). ``/overlay`` with a
    bad ``player`` / ``team`` value answers 400 naming the parameter.
    """
    cache: dict = {"key": None, "body": b""}

    def stats_route(request) -> tuple[int, str, bytes]:
        msg = getattr(hub, "latest_stats", None)
        key = (id(msg), getattr(msg, "frame_id", None))
        if cache["key"] != key:
            cache["body"] = json.dumps(stats_document(hub)).encode()
            cache["key"] = key
        return 200, "application/json", cache["body"]

    def overlay_route(request) -> tuple[int, str, bytes]:
        query = parse_qs(urlsplit(request.path).query)
        for name in ("player", "team", "n", "poll_ms", "stale_ms"):
            for v in query.get(name, []):
                if not v.isdigit():
                    return 400, "text/plain", f"overlay: query parameter {name!r} must be an integer, got {v!r}\n".encode()
        for name, allowed in _OVERLAY_CHOICES.items():
            for v in query.get(name, []):
                if v not in allowed:
                    return 400, "text/plain", f"overlay: query parameter {name!r} must be one of {', '.join(allowed)}, " \
                                              f"got {v!r}\n".encode()
        return 200, "text/html; charset=utf-8", OVERLAY_PATH.read_bytes()

    return {"/overlay": overlay_route, "/stats.json": stats_route}
