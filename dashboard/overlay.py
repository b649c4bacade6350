"""The broadcaster overlay: HTTP routes the stream server mounts (``server.app`` calls `routes`).

- ``/overlay?player=ID`` or ``/overlay?team=N``: a transparent HTML lower-third (``server/static/overlay.html``)
  with live speed, distance and sprint count, for an OBS / vMix browser source.
- ``/stats.json``: the latest Stats of the stream as JSON (the overlay polls it once a second; other
  graphics systems may too).

Why JSON polling and not the WebSocket: the stats channel ticks at about 1 Hz, so a 1 s poll shows the
same numbers as a socket would; the page needs no protobuf decoder (protobufjs is not bundled, and a
hand-written decoder would be a second copy of the schema to keep in step); and a browser source that
reloads or loses the network recovers on its next poll with nothing to reconnect.
"""

from __future__ import annotations

import json
from pathlib import Path
from urllib.parse import parse_qs, urlsplit

from perception.analytics.tables import stats_json
from server import codec

__all__ = ["routes", "stats_document", "OVERLAY_PATH"]

OVERLAY_PATH = Path(__file__).resolve().parents[1] / "server" / "static" / "overlay.html"


def stats_document(hub) -> dict:
    """The ``/stats.json`` body: game, frame id, per-player stats (with team, number, name) and team sums.

    Args:
        hub: a `server.hub.Hub` (reads ``latest_stats`` and the Hello roster).
    Returns:
        {"game_id", "frame_id", "players": [...], "teams": [...]} (players empty before the first Stats).
    """
    msg = getattr(hub, "latest_stats", None)
    roster = {int(p.player_id): p for p in hub.hello.roster} if getattr(hub, "hello", None) is not None else {}
    players = []
    if msg is not None:
        stats = codec.decode_stats(msg)
        teams = {pid: int(p.team) for pid, p in roster.items()}
        for row in stats_json(stats, teams):
            p = roster.get(row["player_id"])
            row["number"] = int(p.number) if p is not None else 0
            row["name"] = p.name if p is not None else ""
            row.setdefault("team", -1)
            players.append(row)
    team_rows: dict[int, dict] = {}
    for row in players:
        tr = team_rows.setdefault(row["team"], {"team": row["team"], "players": 0, "distance_m": 0.0,
                                                "sprint_count": 0, "top_speed_mps": 0.0, "speed_mps": 0.0})
        tr["players"] += 1
        tr["distance_m"] += row["distance_m"]
        tr["sprint_count"] += row["sprint_count"]
        tr["top_speed_mps"] = max(tr["top_speed_mps"], row["top_speed_mps"])
        tr["speed_mps"] += row["speed_mps"]
    for tr in team_rows.values():
        tr["speed_mps"] = tr["speed_mps"] / tr["players"]  # mean current speed of the team
    return {"game_id": hub.info.game_id if getattr(hub, "info", None) is not None else "",
            "frame_id": int(msg.frame_id) if msg is not None else None, "players": players,
            "teams": [team_rows[k] for k in sorted(team_rows)]}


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
        for name in ("player", "team"):
            for v in query.get(name, []):
                if not v.isdigit():
                    return 400, "text/plain", f"overlay: query parameter {name!r} must be an integer, got {v!r}\n".encode()
        return 200, "text/html; charset=utf-8", OVERLAY_PATH.read_bytes()

    return {"/overlay": overlay_route, "/stats.json": stats_route}
