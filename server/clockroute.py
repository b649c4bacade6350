"""``/clock``: the game clock's state (GET) and its live control (POST, with the control token).

    curl -X POST -H "Authorization: Bearer $CONTROL" "http://127.0.0.1:8765/clock?cmd=start"
    curl -X POST ... "/clock?cmd=stop" | "?cmd=period&n=2" | "?cmd=set&seconds=312.5" | "?cmd=end" | "?cmd=reset"
    curl http://127.0.0.1:8765/clock                                  # the state as JSON

Commands take their values from the query (the server accepts no request body). A POST needs the
control token (``--control-token``, default ``--token``; ``Authorization: Bearer`` or ``?token=``); a server
with neither refuses every POST (403), as it refuses Seek. A command applies at the capture time of the
last frame and goes out at once in a Stats message. A replay plays its recorded clock (409).
"""

from __future__ import annotations

import json
from urllib.parse import parse_qs, urlsplit

from server.access import has_token

__all__ = ["clock_routes"]

_VALUE_OF = {"period": "n", "set": "seconds"}


def _json(status: int, body: dict) -> tuple[int, str, bytes]:
    return status, "application/json", (json.dumps(body) + "\n").encode()


def clock_routes(clock, control_token: str | None, *, replay: bool = False) -> dict:
    """``{"/clock": handler}`` for `server.app.StreamServer` (``clock``: a GameClock, or None: no clock)."""

    def route(request) -> tuple[int, str, bytes]:
        if clock is None:
            return _json(404, {"error": "this stream has no game clock (--clock off, a replay without one, or an edge)"})
        if request.method != "POST":
            return _json(200, {"clock": clock.state().to_json(), "mode": clock.mode})
        if replay:
            return _json(409, {"error": "a replay plays its recorded clock; it cannot be set"})
        if control_token is None:
            return _json(403, {"error": "clock control is off: start the server with --control-token (or --token)"})
        if not has_token(request.path, request.headers, control_token):
            return _json(401, {"error": "the clock needs the control token"})
        query = parse_qs(urlsplit(request.path).query)
        name = (query.get("cmd") or [""])[0]
        key = _VALUE_OF.get(name)
        value = (query.get(key) or [None])[0] if key else None
        try:
            state = clock.command(name, value)
        except ValueError as exc:
            return _json(400, {"error": f"clock: {exc}"})
        return _json(200, {"clock": state.to_json(), "mode": clock.mode})

    return {"/clock": route}


def add_clock_arguments(parser) -> None:
    """The game-clock options of the serving commands."""
    from perception.analytics.clock import CLOCK_MODES, PRESETS

    g = parser.add_argument_group("game clock")
    g.add_argument("--clock", choices=(*CLOCK_MODES, "off"), default="auto",
                   help="auto: runs from the first frame through every period (default); manual: stopped until "
                        "POST /clock?cmd=start (an operator); off: no clock. A replay plays its recorded clock.")
    g.add_argument("--sport", choices=tuple(PRESETS), default=None,
                   help="periods preset (default: the court's: basketball 4 x 10 min, football 2 x 45 min)")
    g.add_argument("--periods", type=int, default=None, metavar="N", help="number of periods (default: the preset's)")
    g.add_argument("--period-minutes", type=float, default=None, metavar="MIN",
                   help="length of a period in minutes (default: the preset's)")


def make_clock(args, info):
    """The GameClock of a serving command's options and game (None: ``--clock off``, a replay, no options).

    Raises:
        ConfigError: a bad --sport / --periods / --period-minutes (names the option).
    """
    from perception.analytics.clock import GameClock, preset_for
    from perception.errors import ConfigError

    mode = getattr(args, "clock", "off")
    if mode == "off" or info is None or info.is_replay:
        return None
    court = getattr(getattr(info, "court", None), "name", "") or "basketball"
    sport = args.sport or (court if court in ("basketball", "football") else "basketball")
    try:
        return GameClock(preset_for(sport, args.periods, args.period_minutes), mode)
    except ValueError as exc:
        option, _, reason = str(exc).partition(": ")
        raise ConfigError(option, reason) from None
