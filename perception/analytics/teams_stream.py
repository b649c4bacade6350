"""The live kit-colour teams (``perception.analytics.teams_live``) on a stream's ids, roster and Stats.

A stream keys its Stats and roster by player identity where the identity layer runs (else by track id): each
observed track's team goes to its key (``identity_id`` or ``track_id``); a key keeps its last known team while
its current track has none yet. Per frame ``StreamTeams.apply``

- leaves the officials (team 2) out of the Stats, so no player or team total includes them (their tracks stay
  in the Frames), as a team sheet's officials are;
- returns the roster entries (``pb.PlayerProfile``) whose team or kit colour changed: team 0 / 1 / 2, the
  team's measured kit colour in ``kit_rgb``, over the key's latest measured body profile (a viewer replaces
  an entry by ``player_id``, so the height and bone lengths stay); a measured profile re-announced later gets
  the key's team and kit too. A team's kit is announced again when a channel moved ``kit_step`` or more.

Ids a team sheet binds are left alone: the sheet's team, number and kit win there.
"""

from __future__ import annotations

from perception.types import OBSERVED_STATUSES

__all__ = ["StreamTeams"]

_OFFICIAL = 2


class StreamTeams:
    """Live teams onto one stream (see the module docstring)."""

    def __init__(self, live, bound=(), kit_step: int = 12):
        self.live = live
        self.bound = set(int(b) for b in bound)
        self.kit_step = int(kit_step)
        self.team: dict[int, int] = {}  # key -> its known team (0, 1, 2)
        self._sent: dict[int, tuple[int, int]] = {}  # key -> (team, kit_rgb) announced
        self._kits_sent: dict[int, tuple[int, int, int]] = {}  # team -> kit (B, G, R) announced
        self._profiles: dict[int, object] = {}  # key -> its latest measured profile entry

    def apply(self, tracks, stats: dict | None, roster: list | None) -> tuple[dict | None, list | None]:
        """This frame's Stats without the officials and its roster entries with the teams (None: none)."""
        self._update(tracks)
        if stats:
            stats = {k: v for k, v in stats.items() if self.team.get(int(k)) != _OFFICIAL or int(k) in self.bound}
        return stats, self._roster(roster)

    def _update(self, tracks) -> None:
        live = self.live.teams()
        for t in tracks.tracks:
            if t.status not in OBSERVED_STATUSES:
                continue
            team = live.get(int(t.track_id), -1)
            key = int(t.identity_id or t.track_id)
            if team >= 0 and key not in self.bound:
                self.team[key] = team

    def _note_kits(self, kits: dict) -> None:
        """Each team's kit colour to announce: a new one, or one that moved ``kit_step``."""
        for team, bgr in kits.items():
            old = self._kits_sent.get(team)
            if old is None or max(abs(a - b) for a, b in zip(old, bgr, strict=True)) >= max(self.kit_step, 1):
                self._kits_sent[team] = bgr

    def _roster(self, incoming: list | None) -> list | None:
        from perception.io.wire import pb, rgb_from_bgr

        self._note_kits(self.live.kits())
        rgb = {t: rgb_from_bgr(c) for t, c in self._kits_sent.items()}
        out: dict[int, object] = {}
        for entry in incoming or ():
            key = int(entry.player_id)
            kept = pb.PlayerProfile()
            kept.CopyFrom(entry)
            self._profiles[key] = kept
            if key in self.team:
                entry.team, entry.kit_rgb = self.team[key], rgb.get(self.team[key], 0)
                self._sent[key] = (int(entry.team), int(entry.kit_rgb))
            out[key] = entry
        for key, team in self.team.items():
            now = (team, rgb.get(team, 0))
            if key in out or self._sent.get(key) == now:
                continue
            entry = pb.PlayerProfile()
            if key in self._profiles:
                entry.CopyFrom(self._profiles[key])
            entry.player_id, entry.team, entry.kit_rgb = key, now[0], now[1]
            self._sent[key] = now
            out[key] = entry
        return list(out.values()) or (list(incoming) if incoming else None)
