"""The server's running totals as the dashboard shows them.

- `ServerTotals` folds the successive ``/stats.json`` documents of one game (`dashboard.overlay.stats_document`)
  into whole-game totals: while the server runs they *are* its numbers; when a live server restarts (same
  game id, its totals start again from zero at a later capture time) what it had counted is carried, so the
  dashboard keeps the game's totals across the restart.
- `hsr_distance`: high-speed-running distance, the distance in the speed zones at or above a threshold
  (a zone edge), from ``zone_distance_m``.
- `team_colours`: one colour per team from the roster's ``kit_rgb`` (the dashboard, the overlay and the
  web viewer all draw a player in the kit colour).

No Streamlit and no I/O here (the stream reader fetches the documents).
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Iterable

__all__ = ["ServerTotals", "hsr_distance", "zone_lower_edge", "hsr_choices", "team_colours", "HSR_DEFAULT_MPS",
           "FALLBACK_COLOURS", "TEAM_OFFICIALS", "combine_rows", "team_entries"]

HSR_DEFAULT_MPS = 5.5  # 19.8 km/h, the usual high-speed-running threshold in football
TEAM_OFFICIALS = 2  # roster team of referees / officials (never in a team's totals)
FALLBACK_COLOURS = {0: "#1f5fbf", 1: "#d62728", 2: "#555555", 3: "#2ca02c", -1: "#2ca02c"}
_SUMS = ("playing_time_s", "distance_m", "sprint_distance_m", "sprint_time_s", "sprint_count", "jog_time_s",
         "accelerations", "decelerations")


def team_entries(players) -> dict:
    """player_id -> the roster entries (``PlayerProfile``) of ``players`` that name a team (0, 1, 2 officials):
    those announced after Hello (e.g. the live kit-colour teams); a measured body profile without one (team 3)
    leaves the team known before standing."""
    return {int(p.player_id): p for p in players if int(p.team) in (0, 1, TEAM_OFFICIALS)}


def zone_lower_edge(name: str) -> float:
    """The lower edge (m/s) of a zone named "5.5-7" or "7+"."""
    return float(str(name).split("-")[0].rstrip("+"))


def hsr_choices(zone_names: Iterable[str]) -> list[float]:
    """The thresholds HSR distance can be computed at: the zone edges above 0 (m/s)."""
    return sorted({e for e in (zone_lower_edge(z) for z in zone_names) if e > 0})


def hsr_distance(zone_distance_m: dict[str, float], threshold_mps: float) -> float:
    """Distance (m) covered at or above ``threshold_mps``: the sum of the zones whose lower edge is at or
    above it. Exact when the threshold is a zone edge (`hsr_choices`); otherwise it counts from the next
    edge up (the zones cannot be split)."""
    return float(sum(v for z, v in zone_distance_m.items() if zone_lower_edge(z) >= threshold_mps - 1e-9))


def team_colours(roster: dict[int, dict]) -> dict[int, str]:
    """team -> "#rrggbb": the most common non-zero ``kit_rgb`` of the team's roster entries, else a fixed
    fallback colour per team (team 3 / -1: not known)."""
    kits: dict[int, Counter] = {}
    for info in roster.values():
        team, kit = int(info.get("team", -1)), int(info.get("kit_rgb", 0) or 0)
        if kit:
            kits.setdefault(team, Counter())[kit] += 1
    out = dict(FALLBACK_COLOURS)
    for team, counts in kits.items():
        out[team] = f"#{counts.most_common(1)[0][0] & 0xFFFFFF:06x}"
    return out


def combine_rows(old: dict, new: dict | None) -> dict:
    """One player's totals over two runs of a server: sums added, the higher top speed, mean speed and
    m/min from the summed distance and time, current speed and zones of ``new`` added in; ``new`` None:
    the player is not in the current run (current speed 0)."""
    if new is None:
        return {**old, "speed_mps": 0.0}
    out = dict(new)
    for k in _SUMS:
        out[k] = old.get(k, 0) + new.get(k, 0)
    out["top_speed_mps"] = max(float(old.get("top_speed_mps", 0.0)), float(new.get("top_speed_mps", 0.0)))
    t = out["playing_time_s"]
    out["mean_speed_mps"] = out["distance_m"] / t if t > 0 else 0.0
    out["metres_per_minute"] = 60.0 * out["mean_speed_mps"]
    for k in ("zone_time_s", "zone_distance_m"):
        a, b = old.get(k) or {}, new.get(k) or {}
        out[k] = {z: float(a.get(z, 0.0)) + float(b.get(z, 0.0)) for z in {*a, *b}}
    return out


class ServerTotals:
    """Whole-game totals from successive ``/stats.json`` documents.

    A document from a new run of the server (its clock's start changed, or its totals went back: a lower
    ``frame_id`` or a player with less playing time) is a server restart when its clock starts at or after
    the last capture time seen (a live server started again): the previous run's totals are carried and
    added, even when the dashboard missed the first documents of the new run. When time went back too (a replay started
    over, a seek back) or the game id changed, the totals start again.

    Attributes:
        game_id: the game of the documents folded so far.
        restarts: server restarts carried over.
        doc: the latest document.
    """

    def __init__(self) -> None:
        self.game_id: str | None = None
        self.restarts = 0
        self.doc: dict | None = None
        self._carry: dict[int, dict] = {}
        self._current: dict[int, dict] = {}
        self._last_frame: int | None = None
        self._last_us: int | None = None
        self._start_us: int | None = None  # the first run's first capture time (the game clock's origin)
        self._run_start: int | None = None  # the current run's first capture time

    def update(self, doc: dict) -> None:
        """Fold in one document (``{"game_id", "frame_id", "clock", "players": [...], ...}``)."""
        players = {int(p["player_id"]): p for p in doc.get("players") or []}
        clock = doc.get("clock") or {}
        start_us, latest_us = clock.get("start_us"), clock.get("latest_us")
        frame = doc.get("frame_id")
        if doc.get("game_id") != self.game_id:
            self._reset(doc.get("game_id"))
        elif self._went_back(frame, players) or (start_us is not None and self._run_start is not None
                                                  and int(start_us) != self._run_start):
            later = start_us is not None and self._last_us is not None and start_us >= self._last_us
            if later:
                self._carry = self._merged()
                self.restarts += 1
            else:
                self._reset(self.game_id)
        if self._start_us is None and start_us is not None:
            self._start_us = int(start_us)
        if start_us is not None:
            self._run_start = int(start_us)
        self._current = players
        self.doc = doc
        if frame is not None:
            self._last_frame = int(frame)
        if latest_us is not None:
            self._last_us = int(latest_us)

    def _reset(self, game_id: str | None) -> None:
        self.game_id, self._carry, self._current, self.restarts = game_id, {}, {}, 0
        self._last_frame = self._last_us = self._start_us = self._run_start = None

    def _went_back(self, frame, players: dict[int, dict]) -> bool:
        if frame is not None and self._last_frame is not None and int(frame) < self._last_frame:
            return True
        return any(float(p.get("playing_time_s", 0.0)) < float(self._current[pid].get("playing_time_s", 0.0)) - 0.5
                   for pid, p in players.items() if pid in self._current)

    def _merged(self) -> dict[int, dict]:
        out = {pid: combine_rows(row, self._current.get(pid)) for pid, row in self._carry.items()}
        for pid, row in self._current.items():
            out.setdefault(pid, dict(row))
        return out

    def players(self) -> list[dict]:
        """Every player's whole-game row (the `stats_document` player keys), sorted by id."""
        rows = self._merged()
        return [rows[k] for k in sorted(rows)]

    @property
    def elapsed_s(self) -> float | None:
        """The game clock: seconds from the game's first frame (over every run of the server) to the
        latest Stats; None before a document with a clock."""
        if self._start_us is None or self._last_us is None:
            return None
        return max(0.0, (self._last_us - self._start_us) / 1e6)
