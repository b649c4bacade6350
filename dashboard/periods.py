"""The dashboard's match structure: the game clock line, the period filter and the rows of one period.

A period is the game clock's (``/stats.json`` ``game_clock`` and ``periods``; the frames a dashboard keeps
carry the period they were in play in, `dashboard.history.FrameRecord.period`). No Streamlit here.
"""

from __future__ import annotations

from perception.analytics.clock import format_clock, period_label

__all__ = ["clock_text", "period_options", "period_name", "server_period_rows", "split_rows"]


def clock_text(game_clock: dict | None) -> str:
    """"Q2 07:32 · running" | "Q2 00:00 · break" | "Q4 00:00 · game ended" | "" (no clock)."""
    if not game_clock:
        return ""
    phase = game_clock.get("phase", "")
    state = {"ended": "game ended", "break": "break", "pre": "not started"}.get(
        phase, "running" if game_clock.get("running") else "stopped")
    return f"{game_clock.get('label', '')} {format_clock(game_clock.get('clock_s'))} · {state}"


def period_options(history_periods: list[int], server_periods: list[dict] | None) -> list[int]:
    """0 (the whole game) and every period seen in the frames or the server's splits, in order."""
    seen = set(history_periods) | {int(p["period"]) for p in server_periods or ()}
    return [0, *sorted(seen - {0})]


def period_name(period: int | None, game_clock: dict | None) -> str:
    """"Whole game" (None or 0) or the period's label ("Q2", "H1", "OT1")."""
    if not period:
        return "Whole game"
    if not game_clock:
        return f"Period {period}"
    return period_label(int(period), int(game_clock.get("periods", 0) or 0), game_clock.get("sport", ""))


def server_period_rows(server_periods: list[dict] | None, period: int) -> list[dict] | None:
    """The server's player rows of ``period`` (None: the server keeps no splits; [] before the period)."""
    if server_periods is None:
        return None
    return next((list(p["players"]) for p in server_periods if int(p["period"]) == period), [])


def split_rows(period_stats: dict, period: int) -> dict:
    """player_id -> PlayerStats of ``period`` from ``{(player_id, period): PlayerStats}``."""
    return {pid: s for (pid, per), s in period_stats.items() if per == period}
