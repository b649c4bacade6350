"""The identity layer: tracker ids -> player identities that outlive track fragments.

The tracker gives a player a new id whenever it loses and cannot regain them. The identity layer keeps
one identity per person and hands a new track id the identity of a person whose track has ended — the
one whose last position is nearest, within the distance a person can cover in the gap
(``margin_m + max_speed_mps * gap``), on the same team when both teams are known, assigned jointly over
all the new tracks of a frame (Hungarian). Once as many identities exist as the roster holds
(``roster_size``: players and officials of the team sheet), a new track always takes one of the lost
identities, the nearest (out of reach or on the other team only as the last resort; a wrong guess costs a
position jump that the stats engine breaks the trajectory on, never a split total) and a track beyond the
roster gets no identity (0) until one is free; below a full roster a new track out of every gate starts a
new identity.

**Id swaps.** When the kit-colour teams (``perception.analytics.teams``) put a track on the other team than
its identity's (the team the identity was seen on most), the tracker has swapped it onto another player.
Each frame the tracks in such a conflict are re-assigned jointly among their own identities and the lost
ones within reach (Hungarian, never onto an identity of another team): two tracks of a swap between the
teams exchange identities once both have flipped; a track that took over a lost player takes that
player's identity and frees its own, which goes to the lost player's track when it comes back (it likely
follows the freed identity's player; its kit team may still lag behind). A swap between team-mates is not seen (their kits are the same).

**Appearance.** Once the tracks carry appearance features (``Tracks.features``: the tracker with an
encoder on camera images) and ``appearance`` is on, each frame's observed tracks are instead assigned
jointly to every identity, one to one (Hungarian): a track keeping the identity it holds earns
``switch_cost``; a lost identity is offered within reach only (the roster cap above still applies); the
centred cosine between the track's recent descriptor and the identity's gallery
(``perception.identity.appearance``) is subtracted, weighted by ``appearance_weight``; a kit-team clash
adds ``team_cost`` (0 by default: a track's kit-colour vote lags a swap by seconds, and the whitened
appearance already tells the kits apart). A tracker id swap between two players — team-mates included — is undone as soon as
each track's descriptor resembles the other's identity by more than the switch cost, and a re-born track is
re-identified to the roster by how it looks as well as where it is. Below a full roster a track that no
identity within reach takes starts a new one.

**Crossing gate** (off unless ``crossing_m`` > 0). Two tracks change identities with each other (an exchange, or one taking the identity the
other holds) only where their paths came within ``crossing_m`` of each other in the last ``crossing_window_s``
since both took their identities — predicted positions of tracks missing a frame count — or at the frame
either track is found again after missing frames (``perception.identity.crossings``): a tracker swap needs a
crossing, so two tracks that stayed apart keep their identities however alike they look.

Built on the tracker's public outputs only (``perception.types.Tracks``): the observed confirmed tracks
of each frame, ``Tracks.merged`` (a regain that absorbed a young track) and ``Tracks.features``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import linear_sum_assignment

from perception.identity.appearance import AppearanceParams, Galleries
from perception.identity.crossings import Crossings
from perception.types import OBSERVED_STATUSES, Tracks

__all__ = ["IdentityConfig", "IdentityLayer", "Observation"]

_FAR = 1e6  # cost of a match outside the gate (allowed only when the roster is full)
_NEVER = 1e9  # cost of an identity change the crossing gate forbids (keeping one's own is always cheaper)


@dataclass(frozen=True)
class IdentityConfig:
    """Gates of the fragment merge."""

    roster_size: int = 0  # people on the team sheet (players + officials); 0 = not known (no cap)
    max_speed_mps: float = 8.0  # how fast a lost person may have moved on average over the gap
    margin_m: float = 2.0  # reach at a zero gap (box noise, a fragment starting a step away)
    max_gap_s: float = 120.0  # identities lost longer than this are not offered below a full roster
    # --- appearance (used once the tracks carry features: ``Tracks.features``) -------------------------
    appearance: bool = True  # assign jointly with the appearance galleries (perception.identity.appearance)
    appearance_weight: float = 1.0  # cost per unit of centred cosine between a track and a gallery
    switch_cost: float = 0.15  # what moving a track off the identity it holds costs (hysteresis)
    team_cost: float = 0.0  # a track on another kit team than the identity's (0: kit votes lag a swap by seconds)
    track_rate: float = 0.1  # exponential rate of a track's descriptor per feature
    gallery_rate: float = 0.01  # slowest update rate of a gallery per feature (a running mean before)
    gallery_warm: int = 50  # features a gallery holds before its gates apply
    gallery_margin: float = 0.1  # a warm gallery learns from a track most like it by this much
    gallery_hold_s: float = 3.0  # ... that has held its identity this long
    gallery_isolation_m: float = 1.0  # ... with no other track this near
    # --- the crossing gate (perception.identity.crossings) ----------------------------------------------
    # two tracks change identities only where they came this near (0: no gate, the default: 2.5 m fixed one
    # tuning game but cost the 10-minute game's purity and a held-out game's player, docs/bench/issues.md)
    crossing_m: float = 0.0
    crossing_window_s: float = 10.0  # ... within this long before the change
    found_s: float = 0.0  # ... or within this long of either track being found again after missing frames

    def params(self) -> AppearanceParams:
        return AppearanceParams(self.track_rate, self.gallery_rate, self.gallery_warm, self.gallery_margin,
                                self.gallery_hold_s, self.gallery_isolation_m)

    def __post_init__(self) -> None:
        from perception.errors import ConfigError

        if self.roster_size < 0:
            raise ConfigError("identity.roster_size", f"must be >= 0, got {self.roster_size}")
        for name in ("appearance_weight", "switch_cost", "team_cost", "gallery_margin", "gallery_hold_s",
                     "gallery_isolation_m", "gallery_warm", "crossing_m", "crossing_window_s", "found_s"):
            if getattr(self, name) < 0:
                raise ConfigError(f"identity.{name}", f"must be >= 0, got {getattr(self, name)!r}")
        for name in ("track_rate", "gallery_rate"):
            if not 0 < getattr(self, name) <= 1:
                raise ConfigError(f"identity.{name}", f"must be in (0, 1], got {getattr(self, name)!r}")
        for name in ("max_speed_mps", "margin_m", "max_gap_s"):
            if not getattr(self, name) > 0:
                raise ConfigError(f"identity.{name}", f"must be > 0, got {getattr(self, name)!r}")


@dataclass
class Observation:
    """One observed track in one frame."""

    track_id: int
    xy: np.ndarray  # (2,) court metres
    team: int = -1  # -1 = not known
    feature: np.ndarray | None = None  # (D,) unit appearance feature of this frame (Tracks.features)


@dataclass
class _Person:
    identity: int
    track_id: int
    xy: np.ndarray
    t_s: float
    team: int = -1
    tracks: list[int] = field(default_factory=list)
    team_frames: dict[int, int] = field(default_factory=dict)  # team -> frames this identity was seen on it
    team_fixed: bool = False  # set by set_team (a team sheet): the kit votes do not change it


class IdentityLayer:
    """Online track id -> identity map (identities 1, 2, ... in order of first appearance)."""

    def __init__(self, config: IdentityConfig | None = None):
        self.config = config or IdentityConfig()
        self._people: dict[int, _Person] = {}
        self._of_track: dict[int, int] = {}
        self._heir: dict[int, int] = {}  # track -> the identity freed when another track took its player
        self._inherited: dict[int, int] = {}  # track -> identity it inherited (its kit team may lag behind)
        self._galleries = Galleries(self.config.params())
        self._held_since: dict[int, float] = {}  # identity -> when its present track took it
        self._crossings = Crossings(self.config.crossing_m, self.config.found_s)

    @property
    def count(self) -> int:
        """Identities so far."""
        return len(self._people)

    def mapping(self) -> dict[int, int]:
        """Every track id seen -> its identity."""
        return dict(self._of_track)

    def holders(self) -> dict[int, int]:
        """Track id -> identity for the track each identity is on now (an older fragment is not listed)."""
        return {p.track_id: p.identity for p in self._people.values() if p.track_id >= 0}

    def tracks_of(self, identity: int) -> list[int]:
        """The track ids an identity was given, in order."""
        return list(self._people[identity].tracks)

    def team_of(self, identity: int) -> int:
        return self._people[identity].team

    def set_team(self, identity: int, team: int) -> None:
        """Bind an identity to a team (team sheet, manual assignment, the kit classifier)."""
        self._people[identity].team = int(team)
        self._people[identity].team_fixed = True

    def step_tracks(self, t_s: float, tracks: Tracks, teams: dict[int, int] | None = None) -> dict[int, int]:
        """``step`` on a tracker output: its observed confirmed tracks and its ``merged`` map."""
        feats = getattr(tracks, "features", None) or {}
        obs = [Observation(int(tr.track_id), np.asarray(tr.box[:2], np.float64), (teams or {}).get(tr.track_id, -1),
                           feats.get(tr.track_id))
               for tr in tracks.tracks if tr.status in OBSERVED_STATUSES and tr.time_since_update == 0]
        near = {int(tr.track_id): np.asarray(tr.box[:2], np.float64) for tr in tracks.tracks if tr.status in OBSERVED_STATUSES}
        return self.step(t_s, obs, tracks.merged, near)

    def step(self, t_s: float, observed: list[Observation], merged: dict[int, int] | None = None,
             near: dict[int, np.ndarray] | None = None) -> dict[int, int]:
        """Assign identities to this frame's observed tracks; returns track id -> identity for those that have
        one (a track beyond a full roster has none this frame). ``near``: every track's position this frame,
        predicted ones too (where the crossing gate sees tracks meet; default the observed ones)."""
        for young, old in (merged or {}).items():
            if young in self._of_track and old not in self._of_track:
                self._of_track[old] = self._of_track[young]
        seen = {ob.track_id: ob.xy for ob in observed}
        self._crossings.observe(t_s, seen, seen if near is None else {**near, **seen})
        if self.config.appearance:
            self._galleries.observe(t_s, {ob.track_id: ob.feature for ob in observed if ob.feature is not None})
            if self._galleries.active:
                return self._step_joint(t_s, observed, merged or {})
        out: dict[int, int] = {}
        claimed: set[int] = set()
        fresh: list[Observation] = []
        for ob in sorted(observed, key=lambda o: self._recency(o.track_id)):
            ident = self._of_track.get(ob.track_id)
            if ident is None or ident in claimed:
                heir = self._heir.pop(ob.track_id, 0)
                if not heir or heir in claimed or self._people[heir].track_id >= 0:
                    fresh.append(ob)
                    continue
                ident = self._inherited[ob.track_id] = heir
            claimed.add(ident)
            out[ob.track_id] = ident
        for ob, ident in zip(fresh, self._assign(t_s, fresh, claimed), strict=True):
            if ident:  # 0: more tracks than the roster holds (a duplicate or a stranger): retried next frame
                out[ob.track_id] = ident
                claimed.add(ident)
        self._unswap(t_s, [ob for ob in observed if ob.track_id in out], out, claimed)
        for ob in observed:
            if ob.track_id in out:
                self._update(out[ob.track_id], ob, t_s)
        return out

    def _step_joint(self, t_s: float, observed: list[Observation], merged: dict[int, int]) -> dict[int, int]:
        """The frame's observed tracks assigned jointly to every identity (see the module docstring)."""
        cfg = self.config
        for young, old in merged.items():
            for p in self._people.values():
                if p.track_id == young:
                    p.track_id = old
        capped = cfg.roster_size > 0 and self.count >= cfg.roster_size
        idents = list(self._people)
        out: dict[int, int] = {}
        if observed:
            # one "no identity" column per track: a new identity below a full roster (cheaper than one out
            # of reach), none at all once the roster is full (dearer than any identity)
            spare = np.full((len(observed), len(observed)), 3 * _FAR if capped else _FAR / 2)
            cost = np.concatenate([self._joint_cost(t_s, observed, idents, capped), spare], axis=1)
            for r, c in zip(*linear_sum_assignment(cost), strict=True):
                if c < len(idents):
                    out[observed[r].track_id] = idents[c]
        for ob in observed:
            if ob.track_id not in out and not (cfg.roster_size > 0 and self.count >= cfg.roster_size):
                out[ob.track_id] = self._new_identity(ob, t_s)
        given = set(out.values())
        for p in self._people.values():
            if p.identity not in given and p.track_id in out:
                p.track_id = -1  # its track took another identity: this one is lost now
        for ob in observed:
            if ob.track_id in out:
                if self._people[out[ob.track_id]].track_id != ob.track_id or out[ob.track_id] not in self._held_since:
                    self._held_since[out[ob.track_id]] = t_s
                self._update(out[ob.track_id], ob, t_s)
        self._galleries.learn(t_s, out, {ob.track_id: ob.feature for ob in observed if ob.feature is not None},
                              {ob.track_id: ob.xy for ob in observed}, self._held_since)
        return out

    def _joint_cost(self, t_s: float, observed: list[Observation], idents: list[int], capped: bool) -> np.ndarray:
        """(T, I) cost of giving each observed track each identity: keeping the one it holds earns the switch
        cost; a lost identity out of reach costs about ``_FAR`` (taken only by a full roster); minus the weighted
        appearance similarity; plus the team cost on a kit-team clash. Whole arrays, the same floats as one
        pair at a time."""
        cfg = self.config
        people = [self._people[ident] for ident in idents]
        tids = np.array([ob.track_id for ob in observed], np.int64)
        ptids = np.array([p.track_id for p in people], np.int64)
        cost = -cfg.appearance_weight * self._galleries.similarity(tids.tolist(), idents)
        if not people:
            return cost
        keep = tids[:, None] == ptids[None, :]
        holder = np.isin(ptids, tids)  # the identity's track is observed this frame
        cost = np.where(keep, cost - cfg.switch_cost, cost)
        if self._crossings.contact_m > 0:  # the crossing gate (always allowed without it)
            now = set(tids.tolist())
            held = {p.track_id: p.identity for p in people if p.track_id in now}
            for i, j in zip(*np.nonzero(holder[None, :] & ~keep), strict=True):
                if not self._may_change(t_s, observed[i].track_id, held, people[j]):
                    cost[i, j] += _NEVER  # two holders that never met since: no tracker swap between them
        lost = ~holder  # lost (or its track missed this frame): within reach only
        if lost.any():
            gap = np.maximum(t_s - np.array([p.t_s for p in people], np.float64), 0.0)
            dxy = (np.stack([np.asarray(ob.xy, np.float64) for ob in observed])[:, None, :]
                   - np.stack([np.asarray(p.xy, np.float64) for p in people])[None, :, :])
            d = np.hypot(dxy[..., 0], dxy[..., 1])
            out = (d > cfg.margin_m + cfg.max_speed_mps * gap) | (not capped and gap > cfg.max_gap_s)
            cost = np.where(out & lost, cost + (_FAR + 1e-3 * d), cost)  # the nearest first, never at a holder's expense
        if cfg.team_cost:
            teams = np.array([ob.team for ob in observed])[:, None]
            pteams = np.array([p.team for p in people])[None, :]
            cost = np.where((teams >= 0) & (pteams >= 0) & (teams != pteams), cost + cfg.team_cost, cost)
        return cost

    def _may_change(self, t_s: float, track_id: int, held: dict[int, int], holder: _Person) -> bool:
        """May ``track_id`` take the identity ``holder`` holds on another observed track (the crossing gate)?"""
        mine = held.get(track_id)
        if mine is None:
            return True  # a track with no identity: a re-identification, not an exchange
        since = max(self._held_since.get(mine, -np.inf), self._held_since.get(holder.identity, -np.inf),
                    t_s - self.config.crossing_window_s)
        return self._crossings.allowed(t_s, track_id, holder.track_id, since)

    def _clash(self, team: int, ident: int) -> bool:
        p = self._people[ident]
        return team >= 0 and p.team >= 0 and team != p.team

    def _unswap(self, t_s: float, held: list[Observation], out: dict[int, int], claimed: set[int]) -> None:
        """Re-assign the tracks whose team is not their identity's (see the module docstring)."""
        for ob in held:
            if self._inherited.get(ob.track_id) == out[ob.track_id] and not self._clash(ob.team, out[ob.track_id]):
                del self._inherited[ob.track_id]  # its kit team has caught up
        rows = [ob for ob in held if self._clash(ob.team, out[ob.track_id])
                and self._inherited.get(ob.track_id) != out[ob.track_id]]
        if not rows:
            return
        cfg = self.config
        lost = [p.identity for p in self._people.values() if p.identity not in claimed
                and t_s - p.t_s <= cfg.max_gap_s]
        cols = [out[ob.track_id] for ob in rows] + lost
        cost = np.full((len(rows), len(cols)), 1e12)
        for i, ob in enumerate(rows):
            for j, ident in enumerate(cols):
                p = self._people[ident]
                if ident == out[ob.track_id]:
                    cost[i, j] = 1.0  # keep the identity: the fallback
                elif self._clash(ob.team, ident) or p.team < 0:
                    continue
                elif j < len(rows):
                    cost[i, j] = 0.0  # the identity of another track in a conflict: a swap between the two
                else:
                    d = float(np.hypot(*(ob.xy - p.xy)))
                    reach = cfg.margin_m + cfg.max_speed_mps * max(t_s - p.t_s, 0.0)
                    if d <= reach:
                        cost[i, j] = 0.5 * d / reach
        rows_c, cols_c = linear_sum_assignment(cost)
        taken = {cols[c] for r, c in zip(rows_c, cols_c, strict=True) if cost[r, c] < 1.0}
        for r, c in zip(rows_c, cols_c, strict=True):
            ident, ob = cols[c], rows[r]
            if cost[r, c] < 1.0:
                old = self._people[out[ob.track_id]]
                if old.track_id == ob.track_id:
                    old.track_id = -1  # no track holds it now (another may take it below)
                lost_track = self._people[ident].track_id
                if c >= len(rows) and old.identity not in taken and lost_track >= 0:
                    self._heir[lost_track] = old.identity  # that track likely follows old's player now
                out[ob.track_id] = ident
                claimed.add(ident)

    def _recency(self, track_id: int) -> int:
        """Sort key: the track an identity holds now comes first (a reappearing old track yields to it)."""
        ident = self._of_track.get(track_id)
        return 0 if ident is not None and self._people[ident].track_id == track_id else 1

    def _assign(self, t_s: float, fresh: list[Observation], claimed: set[int]) -> list[int]:
        cfg = self.config
        full = cfg.roster_size > 0 and self.count >= cfg.roster_size
        lost = [p for p in self._people.values() if p.identity not in claimed
                and (full or t_s - p.t_s <= cfg.max_gap_s)]
        result = [0] * len(fresh)
        if fresh and lost:
            cost = np.full((len(fresh), len(lost)), np.inf)
            for i, ob in enumerate(fresh):
                for j, p in enumerate(lost):
                    d = float(np.hypot(*(ob.xy - p.xy)))
                    reach = cfg.margin_m + cfg.max_speed_mps * max(t_s - p.t_s, 0.0)
                    clash = ob.team >= 0 and p.team >= 0 and ob.team != p.team
                    if d <= reach and not clash:
                        cost[i, j] = d / reach
                    elif full:  # a full roster: out of reach, then the other team, as the last resort
                        cost[i, j] = (2 * _FAR if clash else _FAR) + d
            finite = np.where(np.isfinite(cost), cost, 1e12)
            rows, cols = linear_sum_assignment(finite)
            for r, c in zip(rows, cols, strict=True):
                if np.isfinite(cost[r, c]):
                    result[r] = lost[c].identity
        for i, ob in enumerate(fresh):
            if result[i] == 0 and not (cfg.roster_size > 0 and self.count >= cfg.roster_size):
                result[i] = self._new_identity(ob, t_s)
        return result

    def _new_identity(self, ob: Observation, t_s: float) -> int:
        ident = self.count + 1
        self._people[ident] = _Person(ident, ob.track_id, ob.xy.copy(), t_s, ob.team)
        return ident

    def _update(self, ident: int, ob: Observation, t_s: float) -> None:
        p = self._people[ident]
        if not p.tracks or p.tracks[-1] != ob.track_id:
            if ob.track_id not in p.tracks:
                p.tracks.append(ob.track_id)
        self._of_track[ob.track_id] = ident
        p.track_id, p.xy, p.t_s = ob.track_id, ob.xy.copy(), t_s
        if ob.team >= 0 and not p.team_fixed:
            p.team_frames[ob.team] = p.team_frames.get(ob.team, 0) + 1
            if p.team < 0 or p.team_frames[ob.team] > p.team_frames.get(p.team, 0):
                p.team = ob.team
