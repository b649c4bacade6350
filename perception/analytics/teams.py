"""Teams from the images: jersey colours of each track's camera crops clustered into two teams + officials.

Each crop's torso (rows 15-55 %) is reduced to the median colour in CIE Lab of its pixels that differ from
the crop's border (the floor or pitch around the person). Colours are compared with the lightness scaled by
``lightness_weight`` (shading and a printed number change a kit's lightness far more than its hue). A
track's colour is the median of its latest ``history`` crops (robust to the crops of a passing player and
to an id swap); the tracks' colours are clustered with k-means (k = 3 when a third group lies at least
``official_gap`` units from both others, else k = 2); with three groups the one with the fewest tracks is
the officials (a team sheet can say there are none: ``officials`` False, and a far third group is then left
out of the teams' fit; ``officials`` True forces k = 3). Clusters are re-fitted every ``refit_frames``
frames and matched to the previous ones (Hungarian on centroid distance, whatever the number of clusters: a
third group that appears is the officials, the teams keep their labels), so labels stay put; after the first
``refit_settle`` frames a refit moves each matched centre only ``refit_step`` of the way to the new fit (a
centre that jumps at a refit flips every player whose kit reads between; the live product keeps whole refits,
``LiveTeamsConfig.refit_step``). A track's
side between the two teams is a run of segments split at change points (``perception.analytics.team_segments``:
a CUSUM on where its crops lie between the two kits; no team until the evidence is sure; a tracker swap to a
player of the other team is found within about half a second live, and a recorded game, ``recorded_team``,
is relabelled backward from the change point). Without a sheet's officials a third colour group is the
officials by a vote: each crop votes for its nearest centroid (a crop about as near two kits, within
``vote_margin``, abstains), older votes fade by ``decay`` a frame, and the vote changes only when another
group's votes exceed the current one's by ``hysteresis`` times (and by at least ``min_votes``). A team sheet's kit
colours (``kit_bgr``) name the clusters; without them the team first seen in the most tracks is 0.
``TeamClassifier.from_sheet`` takes a whole team sheet: its kits (the officials' too) name the clusters and
its officials bound who can be one (``perception.analytics.team_officials``: at most as many tracks as it
lists, the most official-like by colour and by time on the boundary lines; every other track is in a team,
except live while a place is empty: the tracks next in line for it show no team, ``official_doubt``).
"""

from __future__ import annotations

from bisect import bisect_right
from collections import deque
from dataclasses import dataclass, field, replace

import cv2
import numpy as np
from scipy.optimize import linear_sum_assignment

from perception.analytics.team_officials import (
    LineEvidence,
    colour_scores,
    crop_share_scores,
    doubted_official,
    mark_run,
    next_official,
    official_centre,
    official_crops,
    official_onset,
    on_line,
    pick_officials,
)
from perception.analytics.team_segments import SegmentConfig, SideSegments, side_score

__all__ = ["TEAM_UNKNOWN", "TEAM_OFFICIAL", "TeamConfig", "TeamClassifier", "torso_colour", "bgr_to_lab"]

TEAM_UNKNOWN = -1
TEAM_OFFICIAL = 2


@dataclass(frozen=True)
class TeamConfig:
    official_gap: float = 15.0  # distance of a third colour group from both teams to count as officials
    min_official_tracks: int = 2  # ... and the tracks it must hold (one odd track is noise, not a referee)
    refit_frames: int = 50  # re-cluster the tracks' colours this often
    # each refit after the first refit_settle frames moves a team's centre only this share of the way to the new
    # fit, a new group (the officials) taken whole (1: all the way; a centre that jumps at a refit flips the side
    # of a player whose kit lies between: procedural 405's black kit, L 30 -> 49 -> 25)
    refit_step: float = 0.2
    refit_settle: int = 100
    min_frames: int = 1  # a track votes only after this many crops
    hysteresis: float = 1.5  # another team's votes must exceed the current team's this many times
    min_votes: float = 5.0  # ... and by at least this many
    decay: float = 0.95  # a track's votes fade by this factor each frame it is seen (1 = never)
    lightness_weight: float = 0.5  # L's weight against a and b in colour distances
    history: int = 200  # a track's latest crop colours whose median is its colour for clustering
    vote_margin: float = 0.2  # a crop votes only when its nearest centre is this share nearer than the next
    officials: bool | None = None  # None: decide from the colours; True / False: a team sheet (roster) says
    line_margin_m: float = 0.6  # a track this near the boundary lines, or outside them, is "on the line"
    live_frames: int = 50  # a track seen within this many frames competes for the sheet's official places
    official_score: float = 0.5  # the least official-like score (0..1) of a track taken for an official
    official_history: int = 60  # a track's latest crop colours that give its official colour score
    official_share: float = 0.25  # ... the share of them nearest the officials' kit that scores 0.5
    official_keep: float = 0.4  # an official keeps the place while scoring at least this (hysteresis)
    official_rank_entry: bool = True  # places go to the best entry scores, a held one 0.1 ahead (False: share)
    official_lag: int = 10  # recorded: no team in this many frames before a track is taken for an official
    official_run: int = 30  # recorded: an official run this long (frames) is backdated to its crops' onset
    # > 0: live, a track this near (m) a sheet's official shows no team for official_contact_frames after
    # (a tracker swap there can hand the official to the player's track, which keeps the player's team until
    # its crops score an official: Hawk-Eye sim 22); the recorded teams are unchanged
    official_contact_m: float = 0.0
    official_contact_frames: int = 20
    # live, a sheet's official place no track holds: the best-ranked other tracks for it (one per empty place)
    # scoring at least official_doubt_score show no team rather than a team vote (an official taken over by a
    # player's track, or one whose kit reads between the teams' for a while: Hawk-Eye sim 22, 26); the
    # recorded teams are unchanged
    official_doubt: bool = True
    official_doubt_score: float = 0.1
    # recorded: a frame so withheld is an official's when the track holds an official place somewhere in the
    # same side segment (the referee out of his place while his skin fills his crops: Hawk-Eye sim 171, 207 -> 4
    # official frames in a team over the 31 tuning games, session 25)
    official_doubt_recorded: bool = True
    # recorded: a track's unlabelled first frames follow the official run after its first label when its onset
    # reaches them (an official's new track called a team for a moment: Hawk-Eye sim 182 9 -> 0, session 26)
    official_lead_in: bool = True
    # > 0: live, a track that held an official place since its last side change point ranks this far ahead for
    # the doubt (the referee out of his own place stays the one withheld rather than a player scoring near him)
    official_doubt_lead: float = 0.0
    segments: SegmentConfig = field(default_factory=SegmentConfig)  # the side between the two teams

    def __post_init__(self) -> None:
        from perception.errors import ConfigError

        if not 0 < self.decay <= 1:
            raise ConfigError("teams.decay", f"must be in (0, 1], got {self.decay!r}")
        if not self.lightness_weight > 0:
            raise ConfigError("teams.lightness_weight", f"must be > 0, got {self.lightness_weight!r}")
        if not self.official_contact_m >= 0 or self.official_contact_frames < 0:
            raise ConfigError("teams.official_contact_m", "official_contact_m and official_contact_frames must be >= 0")
        if not self.official_doubt_lead >= 0:
            raise ConfigError("teams.official_doubt_lead", f"must be >= 0, got {self.official_doubt_lead!r}")
        if not 0 < self.refit_step <= 1:
            raise ConfigError("teams.refit_step", f"must be in (0, 1], got {self.refit_step!r}")
        if self.history < 1 or self.refit_frames < 1:
            raise ConfigError("teams.history" if self.history < 1 else "teams.refit_frames", "must be >= 1")


def bgr_to_lab(bgr) -> np.ndarray:
    """(..., 3) BGR 0-255 -> CIE Lab (L 0-100, a and b about -128..127)."""
    arr = np.asarray(bgr, np.float32).reshape(-1, 1, 3) / 255.0
    return cv2.cvtColor(arr, cv2.COLOR_BGR2LAB).reshape(np.shape(bgr))


def torso_colour(crop: np.ndarray, background_gap: float = 30.0) -> np.ndarray | None:
    """The median Lab colour of a person crop's torso, its background left out; None when it cannot tell.

    The background is the median colour of the crop's border (floor or pitch around the person); torso
    pixels (rows 15-55 %) within ``background_gap`` Lab units of it are dropped. A crop wider than tall (a
    box clipped at the image edge) or with fewer than 3 torso pixels left gives None.
    """
    h, w = crop.shape[:2]
    if h < 4 or w < 2 or w > h:
        return None
    lab = bgr_to_lab(crop.reshape(-1, 3)).reshape(h, w, 3)
    border = np.concatenate([lab[0], lab[:, 0], lab[:, -1]])
    bg = np.median(border, axis=0)
    torso = lab[int(0.15 * h):max(int(0.55 * h), int(0.15 * h) + 1)].reshape(-1, 3)
    fg = torso[np.linalg.norm(torso - bg, axis=1) > background_gap]
    if len(fg) < 3:
        return None
    return np.median(fg, axis=0)


@dataclass
class _TrackColour:
    recent: deque = field(default_factory=deque)  # the latest crop colours (weighted space)
    n: int = 0
    votes: dict[int, float] = field(default_factory=dict)  # the vote over every colour cluster ...
    vote: int = TEAM_UNKNOWN  # ... and its result
    team: int = TEAM_UNKNOWN  # the live label
    seg: SideSegments = field(default_factory=SideSegments)  # the side between the two teams alone
    lines: LineEvidence = field(default_factory=LineEvidence)
    runs: list[tuple[int, int]] = field(default_factory=list)  # (frame, live label) at each label change
    offcrops: list[tuple[int, int, int]] = field(default_factory=list)  # (frame, crops like the officials', crops)
    doubt: list[list[int]] = field(default_factory=list)  # [first, last] frame runs next in line for a place

    def label(self, frame: int, label: int) -> None:
        if not self.runs or self.runs[-1][1] != label:
            self.runs.append((frame, label))


def _nearest(cen: np.ndarray, teams: list[int], c: np.ndarray, margin: float) -> int | None:
    """The team of the centre nearest ``c``; None when the next is within ``margin`` (a share) as near."""
    d = np.linalg.norm(cen - c, axis=1)
    if len(d) < 2:
        return teams[0]
    order = np.argsort(d)
    if d[order[0]] > (1.0 - margin) * d[order[1]]:
        return None
    return teams[int(order[0])]


def _next_in_line(scores: dict[int, float], rank: dict[int, float], held: set[int], empty: int,
                  min_score: float) -> set[int]:
    """The ``empty`` best-ranked tracks not in ``held`` scoring at least ``min_score`` (``rank``: the order,
    as ``pick_officials``'s; a track not in it by its score): those next in line for an empty official place."""
    if empty <= 0:
        return set()
    ranked = sorted((rank.get(t, s), t) for t, s in scores.items() if t not in held and s >= min_score)
    return {t for _r, t in ranked[-empty:]}


def _kmeans(x: np.ndarray, k: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    crit = (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_MAX_ITER, 50, 0.01)
    cv2.setRNGSeed(seed)
    _, labels, centres = cv2.kmeans(x.astype(np.float32), k, None, crit, 5, cv2.KMEANS_PP_CENTERS)
    return labels.ravel(), centres.astype(np.float64)


class TeamClassifier:
    """Online kit-colour teams per track id (``observe`` crops colours each frame, ``teams`` to read)."""

    def __init__(self, config: TeamConfig | None = None, kit_bgr: dict[int, tuple[int, int, int]] | None = None,
                 officials: int | None = None, court=None):
        self.config = config or TeamConfig()
        self._scale = np.array([self.config.lightness_weight, 1.0, 1.0])
        self._tracks: dict[int, _TrackColour] = {}
        self._centres: dict[int, np.ndarray] = {}  # team -> centre (weighted Lab)
        self._kits = {int(t): bgr_to_lab(np.array(c, np.float64)) * self._scale for t, c in (kit_bgr or {}).items()}
        self._frames = 0
        self._officials = officials  # a team sheet's head count of officials (None: not known)
        # a sheet that dresses a team like its officials: their colour is no evidence of being one
        off = self._kits.get(TEAM_OFFICIAL)
        self._colour_tells = off is None or all(np.linalg.norm(off - self._kits[t]) >= self.config.official_gap
                                                for t in (0, 1) if t in self._kits)
        self._court = court  # the playing area, for the on-the-line evidence (None: colour only)
        self._held: set[int] = set()  # the sheet's officials of the last frame
        self._unsure: dict[int, int] = {}  # track -> the last frame its side is withheld (official contact)
        self._doubt: set[int] = set()  # tracks next in line for an empty official place (no team shown live)

    @classmethod
    def from_sheet(cls, sheet, config: TeamConfig | None = None, court=None) -> TeamClassifier:
        """A classifier for a ``perception.analytics.teamsheet.TeamSheet``: its kits (the officials' too) name
        the colour clusters; its officials (or their absence) bound who can be an official."""
        config = config or TeamConfig()
        if not sheet.entries:
            return cls(config, sheet.kits_bgr(), court=court)
        count = sum(e.team == TEAM_OFFICIAL for e in sheet.entries)
        if not count and config.officials is None:
            config = replace(config, officials=False)  # a sheet without officials: no kit group is named so
        return cls(config, sheet.kits_bgr(), officials=count or None, court=court)

    @property
    def kit_lab(self) -> dict[int, np.ndarray]:
        """team -> the Lab centre of its kit (measured)."""
        return {t: c / self._scale for t, c in self._centres.items()}

    def kit_bgr(self) -> dict[int, tuple[int, int, int]]:
        """team -> its measured kit colour (B, G, R), for the roster."""
        out = {}
        for team, lab in self.kit_lab.items():
            bgr = cv2.cvtColor(np.array(lab, np.float32).reshape(1, 1, 3), cv2.COLOR_LAB2BGR).ravel()
            out[team] = tuple(int(round(v)) for v in np.clip(bgr * 255.0, 0, 255))
        return out

    def observe(self, colours: dict[int, list[np.ndarray]], xy: dict[int, tuple[float, float]] | None = None
                ) -> dict[int, int]:
        """One frame: track id -> its crops' torso colours (Lab), and optionally track id -> its court position
        (for a sheet's officials: the on-the-line evidence). Returns every known track's team."""
        scaled = {int(t): [np.asarray(c, np.float64) * self._scale for c in cols if c is not None]
                  for t, cols in colours.items()}
        for tid, cols in scaled.items():
            tc = self._tracks.setdefault(tid, _TrackColour(deque(maxlen=self.config.history)))
            tc.recent.extend(cols)
            tc.n += len(cols)
        self._frames += 1
        if not self._centres or self._frames % self.config.refit_frames == 0:
            self._refit()
        if self._centres:
            for tid, cols in scaled.items():
                self._vote(self._tracks[tid], cols)
        if self._officials:
            self._place_officials(scaled, xy or {})
        for tid in scaled:
            self._tracks[tid].label(self._frames, self._tracks[tid].team)
        return self.teams()

    def _place_officials(self, scaled: dict[int, list[np.ndarray]], xy: dict[int, tuple[float, float]]) -> None:
        """A sheet's officials (``perception.analytics.team_officials``): the most official-like live tracks."""
        cfg = self.config
        for tid in scaled:
            ev = self._tracks[tid].lines
            ev.last = self._frames
            if tid in xy and self._court is not None:
                ev.line = ev.line * cfg.decay + on_line(self._court, xy[tid], cfg.line_margin_m)
                ev.frames = ev.frames * cfg.decay + 1.0
        live = {t: tc for t, tc in self._tracks.items() if self._frames - tc.lines.last <= cfg.live_frames}
        lines = {t: tc.lines.share() for t, tc in live.items()}
        scores, rank = dict(lines), dict(lines)
        if self._colour_tells and 0 in self._centres and 1 in self._centres:
            colour, entry = self._colour_scores(live, lines, scaled)
            lead = cfg.official_score - cfg.official_keep  # a held official's lead in the ranking (hysteresis)
            for t, s in colour.items():
                scores[t] = max(scores.get(t, 0.0), s)
                rank[t] = max(rank.get(t, 0.0), entry[t] + lead * (t in self._held))
        chosen = pick_officials(scores, self._officials, cfg.official_score, self._held, cfg.official_keep,
                                rank if cfg.official_rank_entry else None)
        self._held = chosen
        if cfg.official_doubt_lead > 0:
            rank = {t: r + cfg.official_doubt_lead * self._former(t) for t, r in rank.items()}
        self._doubt = _next_in_line(scores, rank, chosen, self._officials - len(chosen), cfg.official_doubt_score) \
            if cfg.official_doubt else set()
        for tid in self._doubt:
            mark_run(self._tracks[tid].doubt, self._frames)
        if cfg.official_contact_m > 0:
            self._mark_contacts(chosen, xy)
        for tid, tc in self._tracks.items():
            tc.team = TEAM_OFFICIAL if tid in chosen else tc.seg.team

    def _former(self, tid: int) -> bool:
        """Whether track ``tid`` held an official place since its last side change point (live)."""
        tc = self._tracks[tid]
        since = tc.seg.starts[-1] if tc.seg.starts else 0
        return any(label == TEAM_OFFICIAL and (k + 1 == len(tc.runs) or tc.runs[k + 1][0] > since)
                   for k, (_f, label) in enumerate(tc.runs))

    def _colour_scores(self, live: dict[int, _TrackColour], lines: dict[int, float],
                       scaled: dict[int, list[np.ndarray]]) -> tuple[dict[int, float], dict[int, float]]:
        """(live track -> how official its kit looks, live track -> its entry score). How official: an official
        of the last frame by the share of its latest crops nearest the officials' kit (``crop_share_scores``),
        any other track by its entry score, the lesser of that share and where the median of those crops lies
        between the kits (``colour_scores``: entering takes both, so a player's shaded crops alone do not make
        him one). Logs each track's crops like the officials'."""
        cfg = self.config
        recent = {t: np.asarray(tc.recent)[-cfg.official_history:] for t, tc in live.items() if tc.recent}
        colours = {t: np.median(r, axis=0) for t, r in recent.items()}
        centre = official_centre(colours, lines, self._centres.get(TEAM_OFFICIAL, self._kits.get(TEAM_OFFICIAL)))
        if centre is None:
            return {}, {}
        teams = np.stack([self._centres[0], self._centres[1]])
        shares, rate = crop_share_scores(recent, teams, centre, cfg.official_share)
        medians = colour_scores(colours, teams, centre)
        for tid, cols in scaled.items():
            if cols:
                self._tracks[tid].offcrops.append((self._frames, official_crops(cols, teams, centre), len(cols), rate))
        entry = {t: min(s, medians.get(t, 0.0)) for t, s in shares.items()}
        return {t: s if t in self._held else entry[t] for t, s in shares.items()}, entry

    def _mark_contacts(self, officials: set[int], xy: dict[int, tuple[float, float]]) -> None:
        """Withhold the live team of every other track within ``official_contact_m`` of an official."""
        off = [xy[t] for t in officials if t in xy]
        others = [t for t in xy if t not in officials]
        if not off or not others:
            return
        d = np.linalg.norm(np.asarray([xy[t] for t in others])[:, None] - np.asarray(off)[None], axis=2)
        until = self._frames + self.config.official_contact_frames
        self._unsure = {t: u for t, u in self._unsure.items() if u >= self._frames}  # expired ones dropped
        for t in np.asarray(others)[d.min(axis=1) <= self.config.official_contact_m].tolist():
            self._unsure[int(t)] = until

    def teams(self) -> dict[int, int]:
        """track id -> its live team (TEAM_UNKNOWN until the evidence is sure; a side withheld while the track
        is next in line for an empty official place of a sheet, ``official_doubt``, and for a while after it
        met an official, ``official_contact_m``)."""
        f = self._frames
        return {tid: TEAM_UNKNOWN if tc.team in (0, 1) and (tid in self._doubt or self._unsure.get(tid, -1) >= f)
                else tc.team for tid, tc in self._tracks.items()}

    def withheld(self) -> set[int]:
        """The tracks whose side ``teams`` withholds now (official doubt or contact): a team vote that the
        official evidence says not to trust."""
        return {tid for tid, team in self.teams().items() if team == TEAM_UNKNOWN and self._tracks[tid].team in (0, 1)}

    @property
    def frame(self) -> int:
        """The number of frames observed (the last ``observe`` call's frame)."""
        return self._frames

    def recorded_team(self, track_id: int, frame: int) -> int:
        """The team of ``track_id`` at ``frame`` (1-based, ``frame`` after that ``observe``) for a recorded
        game: the live officials as they were, each official run of at least ``official_run`` frames
        backdated to where the track's crops began to lean to the officials' kit (``official_onset``: no earlier than the side segment's start nor
        ``official_history`` frames) and no team in the ``official_lag`` frames before that (unless it is the
        segment's change point); with ``official_doubt_recorded`` a frame the track was next in line for an
        empty official place is an official's when the track holds a place in the same side segment
        (``team_officials.doubted_official``); with ``official_lead_in`` a track's unlabelled first frames
        follow the official run after its first label when that run's onset reaches them; the side between the
        two teams relabelled backward from each
        change point and its first team back to its first frame (``perception.analytics.team_segments``)."""
        tc = self._tracks.get(int(track_id))
        if tc is None or not tc.runs:
            return TEAM_UNKNOWN
        team = self._recorded(tc, frame)
        if team != TEAM_OFFICIAL and self.config.official_doubt_recorded and tc.doubt and doubted_official(
                frame, tc.doubt, tc.runs, tc.lines.last, tc.seg.recorded(self.config.segments.min_segment)[0],
                TEAM_OFFICIAL):
            return TEAM_OFFICIAL
        return team

    def _recorded(self, tc: _TrackColour, frame: int) -> int:
        """``recorded_team`` without the doubted frames (``official_doubt_recorded``)."""
        i = max(bisect_right([f for f, _ in tc.runs], frame) - 1, 0)
        if tc.runs[i][1] == TEAM_OFFICIAL:
            return TEAM_OFFICIAL
        n = next_official(tc.runs, i, self.config.official_lead_in, TEAM_UNKNOWN, TEAM_OFFICIAL)
        if n is not None:
            end = tc.runs[n + 1][0] if n + 1 < len(tc.runs) else tc.lines.last + 1
            onset, cut = self._official_onset(tc, tc.runs[n][0]) \
                if end - tc.runs[n][0] >= self.config.official_run else (tc.runs[n][0], False)
            if frame >= onset:
                return TEAM_OFFICIAL
            if onset - frame <= self.config.official_lag and not cut:
                return TEAM_UNKNOWN  # just before it looked like an official: not sure which it was
        return tc.seg.team_at(frame, self.config.segments.min_segment)

    def _official_onset(self, tc: _TrackColour, end: int) -> tuple[int, bool]:
        """(the frame an official run that the live decision began at ``end`` really began, whether that is a
        side change point of the track)."""
        starts, _teams = tc.seg.recorded(self.config.segments.min_segment)
        seg = starts[bisect_right(starts, end) - 1] if starts and starts[0] <= end else -1
        floor = max(seg, end - self.config.official_history)
        onset = official_onset(tc.offcrops, end, floor)
        return onset, onset == seg and seg > 0 and len(starts) > 1 and seg != starts[0]

    def change_lags(self) -> list[int]:
        """Frames from each side change point to its live detection, over every track."""
        return [lag for tc in self._tracks.values() for lag in tc.seg.lags]

    def _vote(self, tc: _TrackColour, cols: list[np.ndarray]) -> None:
        """This frame's crops: the side between the two teams (change points), and without a sheet's
        officials the vote over every colour cluster (a third cluster: the officials)."""
        if tc.n < self.config.min_frames or not cols:
            return
        if 0 in self._centres and 1 in self._centres:
            tc.seg.update(self._frames, side_score(np.stack(cols), self._centres[0], self._centres[1]),
                          self.config.segments)
        if self._officials:
            return  # a sheet's officials: placed by _place_officials
        teams = list(self._centres)
        if TEAM_OFFICIAL not in teams:
            tc.team = tc.seg.team
            return
        cen = np.stack([self._centres[t] for t in teams])
        tc.vote = self._decide(tc.votes, tc.vote, [_nearest(cen, teams, c, self.config.vote_margin) for c in cols])
        tc.team = TEAM_OFFICIAL if tc.vote == TEAM_OFFICIAL else tc.seg.team

    def _decide(self, votes: dict[int, float], team: int, ballots: list[int | None]) -> int:
        """Fade ``votes``, add this frame's ``ballots`` (None: abstained) and return the team they now give
        (``team`` changes only past the hysteresis)."""
        cfg = self.config
        for t in votes:
            votes[t] *= cfg.decay
        for b in ballots:
            if b is not None:
                votes[b] = votes.get(b, 0.0) + 1.0
        if not votes:
            return team
        best, n = max(votes.items(), key=lambda kv: kv[1])
        cur = votes.get(team, 0.0) if team != TEAM_UNKNOWN else 0.0
        if team == TEAM_UNKNOWN or (best != team and n >= cfg.hysteresis * cur and n - cur >= cfg.min_votes):
            return best
        return team

    def _refit(self) -> None:
        ready = [tc for tc in self._tracks.values() if tc.n >= self.config.min_frames and tc.recent]
        if len(ready) < 2:
            return
        x = np.stack([np.median(np.asarray(tc.recent), axis=0) for tc in ready])
        labels, centres = self._cluster(x)
        counts = np.bincount(labels, minlength=len(centres))
        old, self._centres = self._centres, self._name(centres, counts)
        step = self.config.refit_step
        if step < 1.0 and self._frames > self.config.refit_settle:
            self._centres = {t: old[t] + step * (c - old[t]) if t in old else c for t, c in self._centres.items()}

    def _cluster(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(labels, centres) of the tracks' colours: two teams, or two teams and the officials. With
        ``officials`` False (a team sheet without them) a far third group is left out of the teams' fit."""
        want = self.config.officials
        if len(x) < 3:
            return _kmeans(x, 2)
        labels, centres = _kmeans(x, 3)
        if want is True:
            return labels, centres
        counts = np.bincount(labels, minlength=3)
        small = int(np.argmin(counts))
        others = [i for i in range(3) if i != small]
        gap = min(np.linalg.norm(centres[small] - centres[i]) for i in others)
        if np.linalg.norm(centres[others[0]] - centres[others[1]]) < self.config.official_gap \
                or gap < self.config.official_gap:
            return _kmeans(x, 2)
        if want is False or counts[small] < self.config.min_official_tracks:
            return _kmeans(x[labels != small], 2)  # odd tracks (or no officials): left out of the teams' fit
        return labels, centres

    def _name(self, centres: np.ndarray, counts: np.ndarray) -> dict[int, np.ndarray]:
        """Cluster -> team: by the team sheet's kits, else by the previous fit, else by size. Two clusters
        are only ever named 0 and 1; a third cluster that the reference does not name is the officials."""
        ref = self._kits or self._centres
        if len(centres) == 2:
            ref = {t: c for t, c in ref.items() if t != TEAM_OFFICIAL}
        if len(ref) >= 2:
            teams = list(ref)
            cost = np.linalg.norm(centres[:, None, :] - np.stack([ref[t] for t in teams])[None], axis=2)
            rows, cols = linear_sum_assignment(cost)
            named = {teams[c]: centres[r] for r, c in zip(rows, cols, strict=True)}
            left = [r for r in range(len(centres)) if r not in set(rows)]
            if left and TEAM_OFFICIAL not in named:
                named[TEAM_OFFICIAL] = centres[left[0]]
            if len(named) == len(centres) and {0, 1} <= set(named):
                return named
        order = np.argsort(-counts, kind="stable")
        named = {}
        for rank, i in enumerate(order):
            named[rank if rank < 2 else TEAM_OFFICIAL] = centres[i]
        return named
