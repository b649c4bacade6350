"""The dashboard's tables: players (one row each), teams (totals and averages), chosen players side by side.

One row shape feeds them all: the player rows of ``/stats.json`` (`dashboard.overlay.stats_document`, the
server's totals) or the same rows made from `PlayerStats` (`stats_rows`, the dashboard's own recomputation).
Speeds are shown in the chosen `Units`; HSR distance is the distance in the zones at or above the HSR
threshold (`dashboard.totals.hsr_distance`).
"""

from __future__ import annotations

from dataclasses import dataclass

import pandas as pd

from dashboard.totals import HSR_DEFAULT_MPS, TEAM_OFFICIALS, hsr_distance
from dashboard.units import UNITS, Units
from perception.analytics.tables import stats_json
from perception.types import PlayerStats

__all__ = ["Column", "player_columns", "stats_rows", "player_table", "team_table", "comparison_table",
           "TOP_SPEED_HELP"]

TOP_SPEED_HELP = ("Top speed: the peak of the held speed - the mean speed over the last 1 s of running - so it is "
                  "never below a current speed that was shown (perception/analytics/definitions.py).")


@dataclass(frozen=True)
class Column:
    """One displayed column: its key in the table, header, number format and definition (tooltip)."""

    key: str
    header: str
    fmt: str
    help: str


def player_columns(units: Units, hsr_mps: float = HSR_DEFAULT_MPS) -> list[Column]:
    """The player table's columns in display order (speeds in ``units``)."""
    u = units.label
    return [
        Column("speed", f"speed {u}", "%.1f", "Current speed: the mean speed over the last 1 s of running."),
        Column("top_speed", f"top {u} (peak 1-s)", "%.1f", TOP_SPEED_HELP),
        Column("pct_of_top", "% of own top", "%.0f", "Current speed as a percentage of the player's own top speed."),
        Column("distance_m", "distance m", "%.0f", "Distance covered on the field."),
        Column("hsr_m", f"HSR m (>= {units.show(hsr_mps):.3g} {u})", "%.0f",
               "High-speed running: distance covered at or above the HSR threshold (the speed zones above it)."),
        Column("sprint_distance_m", "sprint m", "%.0f", "Distance in sprints (above the sprint threshold for "
                                                       "at least the sprint dwell)."),
        Column("sprint_count", "sprints", "%d", "Number of sprints."),
        Column("accelerations", "accels", "%d", "Accelerations: at least 3 m/s^2 held for at least 0.5 s."),
        Column("decelerations", "decels", "%d", "Decelerations: at most -3 m/s^2 held for at least 0.5 s."),
        Column("jog_time_s", "jog-band s", "%.0f", "Time in the jog band (default: under 1 m/s)."),
        Column("playing_time_s", "playing s", "%.0f", "Time on the field."),
        Column("metres_per_minute", "m/min", "%.1f", "Distance per minute on the field."),
    ]


def stats_rows(stats: dict[int, PlayerStats], roster: dict[int, dict] | None = None) -> list[dict]:
    """`PlayerStats` as ``/stats.json`` player rows (with team, number, name from the roster)."""
    roster = roster or {}
    rows = stats_json(stats, {pid: int(info.get("team", -1)) for pid, info in roster.items()})
    for row in rows:
        info = roster.get(row["player_id"], {})
        row.setdefault("team", -1)
        row["number"] = int(info.get("number", 0))
        row["name"] = str(info.get("name", ""))
    return rows


def _as_rows(players, roster) -> list[dict]:
    return stats_rows(players, roster) if isinstance(players, dict) else list(players)


def player_table(players: list[dict] | dict[int, PlayerStats], roster: dict[int, dict] | None = None,
                 units: Units = UNITS["kmh"], hsr_mps: float = HSR_DEFAULT_MPS) -> pd.DataFrame:
    """One row per player: player / team / number / name and the `player_columns` keys (speeds in ``units``).

    Args:
        players: ``/stats.json`` player rows, or player_id -> PlayerStats.
        roster: player_id -> {"team", "number", "name"} (used for PlayerStats; rows carry their own).
        units: the speed unit shown.
        hsr_mps: the HSR threshold (m/s).
    """
    out = []
    for row in sorted(_as_rows(players, roster), key=lambda r: int(r["player_id"])):
        top, cur = float(row["top_speed_mps"]), float(row["speed_mps"])
        out.append({"player": int(row["player_id"]), "team": int(row.get("team", -1)),
                    "number": int(row.get("number", 0)), "name": str(row.get("name", "")),
                    "speed": units.show(cur), "top_speed": units.show(top),
                    "pct_of_top": 100.0 * cur / top if top > 0 else 0.0, "distance_m": float(row["distance_m"]),
                    "hsr_m": hsr_distance(row.get("zone_distance_m") or {}, hsr_mps),
                    "sprint_distance_m": float(row["sprint_distance_m"]), "sprint_count": int(row["sprint_count"]),
                    "accelerations": int(row["accelerations"]), "decelerations": int(row["decelerations"]),
                    "jog_time_s": float(row["jog_time_s"]), "playing_time_s": float(row["playing_time_s"]),
                    "metres_per_minute": float(row["metres_per_minute"])})
    cols = ["player", "team", "number", "name"] + [c.key for c in player_columns(units, hsr_mps)]
    return pd.DataFrame(out, columns=cols)


def team_table(players: pd.DataFrame, units: Units = UNITS["kmh"]) -> pd.DataFrame:
    """Per team (officials left out): players, totals and per-player averages of a `player_table`.

    Columns: team, players, distance m, distance per player m, HSR m, HSR per player m, sprints, sprints per
    player, accels, decels, top (the team's best), mean top (per player), m/min (team distance over team
    playing time); speeds in ``units``.
    """
    df = players[players["team"] != TEAM_OFFICIALS]
    u = units.label
    rows = []
    for team, g in df.groupby("team", sort=True):
        n = len(g)
        t = float(g["playing_time_s"].sum())
        rows.append({"team": int(team), "players": n, "distance m": g["distance_m"].sum(),
                     "distance per player m": g["distance_m"].sum() / n, "HSR m": g["hsr_m"].sum(),
                     "HSR per player m": g["hsr_m"].sum() / n, "sprints": int(g["sprint_count"].sum()),
                     "sprints per player": g["sprint_count"].sum() / n, "accels": int(g["accelerations"].sum()),
                     "decels": int(g["decelerations"].sum()), f"top {u}": g["top_speed"].max(),
                     f"mean top {u}": g["top_speed"].mean(),
                     "m/min": 60.0 * g["distance_m"].sum() / t if t > 0 else 0.0})
    return pd.DataFrame(rows)


def comparison_table(players: list[dict] | dict[int, PlayerStats], chosen: list[int],
                     names: dict[int, str] | None = None, units: Units = UNITS["kmh"],
                     hsr_mps: float = HSR_DEFAULT_MPS) -> pd.DataFrame:
    """Chosen players side by side: one column per player (``names[pid]`` or "player <id>"), one row per
    table statistic and zone time (zones named in ``units``)."""
    rows = {int(r["player_id"]): r for r in _as_rows(players, None)}
    table = player_table([rows[p] for p in chosen if p in rows], None, units, hsr_mps).set_index("player")
    cols = {}
    for pid in chosen:
        if pid not in rows:
            continue
        col = {c.header: float(table.loc[pid, c.key]) for c in player_columns(units, hsr_mps)}
        for z, v in (rows[pid].get("zone_time_s") or {}).items():
            col[f"zone {_zone_label(z, units)}, s"] = float(v)
        cols[(names or {}).get(pid, f"player {pid}")] = col
    return pd.DataFrame(cols)


def _zone_label(name: str, units: Units) -> str:
    """A zone name ("5.5-7" / "7+", m/s) in ``units``, e.g. "19.8-25.2 km/h"."""
    parts = str(name).rstrip("+").split("-")
    shown = "-".join(f"{units.show(float(p)):.3g}" for p in parts)
    return f"{shown}{'+' if str(name).endswith('+') else ''} {units.label}"
