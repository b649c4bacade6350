"""Officials from a team sheet's head count: the tracks most like officials, at most as many as it lists.

Kit colour alone cannot keep officials out of a team dressed like them, nor a player whose kit reads dark
out of the officials. A team sheet that lists ``count`` officials bounds them: each frame the live tracks
(seen in the last ``live_frames`` frames) are scored by how official they look, the larger of

- the faded share of their frames on or outside the boundary lines (assistant referees run the touchlines;
  players rarely stand on them), and
- where their colour lies between the two teams' kits and the officials' — ``d_team / (d_team + d_off)``
  of the median of their latest crops, 0.5 halfway — with the officials' kit measured on the tracks that
  stay on the lines (the assistant referees), else the colour cluster named officials, else the sheet's
  (not used when the sheet's officials' kit is within ``official_gap`` of a team's: the sheet says that
  team dresses like them);

and of the tracks scoring at least ``min_score`` (an official of the frame before: ``keep_score``, by the share
of his crops alone) the ``count`` best ranked are the officials, ranked by the entry score (the lesser of the
crop share and the median's place, a held official's ``min_score - keep_score`` ahead;
``TeamConfig.official_rank_entry``), so a player taken while the referee was out of view gives him the place
when he comes (a held player's share saturates like the referee's: Hawk-Eye sim seed 18,
docs/bench/history/analytics-e2e.md, session 20); every other track keeps its team vote between the two teams
and is never an official. While fewer tracks than ``count`` hold a place, the live teams show no team for the
best-ranked others (one per empty place, ``TeamConfig.official_doubt``): an official whose kit reads between
the teams' scores below ``min_score`` for a while, and his track's team vote is then no evidence. Recorded
(``TeamConfig.official_doubt_recorded``), a frame so withheld is an official's when the same track holds an
official place somewhere in the same side segment (``doubted_official``: the referee whose skin fills his
crops drops out of the place and waits next in line for it: Hawk-Eye sim 171, session 25).
"""

from __future__ import annotations

from bisect import bisect_right
from dataclasses import dataclass

import numpy as np

__all__ = ["LineEvidence", "colour_scores", "crop_share_scores", "doubted_official", "mark_run", "next_official",
           "official_centre", "official_crops", "official_onset", "pick_officials", "on_line"]


@dataclass
class LineEvidence:
    """A track's faded count of frames on or outside the boundary lines."""

    line: float = 0.0  # faded count of frames on or outside the lines
    frames: float = 0.0  # faded count of frames with a position
    last: int = -1  # the last frame the track was seen

    def share(self) -> float:
        return self.line / self.frames if self.frames > 0 else 0.0


def on_line(court, xy, margin_m: float) -> bool:
    """Whether ``xy`` is on a boundary line or outside the playing area (within ``margin_m`` of the edge)."""
    return not bool(court.contains(np.asarray(xy, np.float64).reshape(1, 2), -margin_m)[0])


def official_centre(colours: dict[int, np.ndarray], lines: dict[int, float], fallback: np.ndarray | None,
                    min_share: float = 0.8) -> np.ndarray | None:
    """The officials' kit: the median colour of the tracks on the lines at least ``min_share`` of their frames,
    else ``fallback``."""
    on = [colours[t] for t, s in lines.items() if s >= min_share and t in colours]
    return np.median(np.stack(on), axis=0) if on else fallback


def colour_scores(colours: dict[int, np.ndarray], teams: np.ndarray, official: np.ndarray | None) -> dict[int, float]:
    """track -> ``d_team / (d_team + d_off)`` of its colour (``teams``: (2, 3) the teams' centres)."""
    if official is None or not colours:
        return {}
    out = {}
    for tid, c in colours.items():
        d_team = float(np.min(np.linalg.norm(teams - c, axis=1)))
        d_off = float(np.linalg.norm(official - c))
        out[tid] = d_team / (d_team + d_off) if d_team + d_off > 0 else 0.5
    return out


def crop_share_scores(recent: dict[int, np.ndarray], teams: np.ndarray, official: np.ndarray | None,
                      share: float, prior: float = 5.0) -> tuple[dict[int, float], float]:
    """(track -> how official its latest crops look, the share of crops that reads 0.5). The share of a
    track's crops nearer the officials' kit than to either team's (``recent``: track -> (n, 3) crop
    colours, shrunk towards 0 by ``prior`` crops) above the live tracks' median share (most tracks are
    players: what shading and shorts make of a player's kit), scaled so that ``share`` of the way from that
    median to 1 reads 0.5 (clipped to 0..1). An official's shading and dark shorts put the median of his
    crops between the kits, but most of them still lie nearest his kit."""
    if official is None or not recent:
        return {}, 1.0
    frac = {tid: official_crops(r, teams, official) / (len(r) + prior) for tid, r in recent.items()}
    base = float(np.median(list(frac.values())))
    if base >= 1.0:
        return dict.fromkeys(frac, 0.0), 1.0
    scores = {tid: float(np.clip(0.5 * (f - base) / (share * (1.0 - base)), 0.0, 1.0)) for tid, f in frac.items()}
    return scores, base + share * (1.0 - base)


def pick_officials(scores: dict[int, float], count: int, min_score: float, held: set[int] | None = None,
                   keep_score: float | None = None, rank: dict[int, float] | None = None) -> set[int]:
    """The ``count`` best-ranked track ids scoring at least ``min_score``; a track in ``held`` (the
    officials of the frame before) needs only ``keep_score`` to stay in the running (hysteresis). ``rank``:
    track -> the score that orders the running tracks (None or a track not in it: its ``scores`` entry)."""
    if count <= 0:
        return set()
    held, keep, rank = held or set(), min_score if keep_score is None else keep_score, rank or {}
    ranked = sorted((rank.get(t, s), s, t) for t, s in scores.items() if s >= (keep if t in held else min_score))
    return {t for *_s, t in ranked[-count:]}


def official_crops(cols, teams: np.ndarray, official: np.ndarray) -> int:
    """How many of the crop colours ``cols`` lie nearer the officials' kit than to either team's."""
    if len(cols) == 0:
        return 0
    cen = np.concatenate([np.asarray(teams, np.float64), np.asarray(official, np.float64)[None]])
    d = np.linalg.norm(np.asarray(cols, np.float64)[:, None] - cen[None], axis=2)
    return int((d.argmin(axis=1) == len(cen) - 1).sum())


def official_onset(evidence: list[tuple[int, int, int, float]], end: int, floor: int) -> int:
    """Recorded: the frame an official's run on a track really began, from the track's per-frame
    ``(frame, official crops, crops, share)`` evidence before ``end`` (the frame it was taken for an
    official), no earlier than ``floor``: the start of the latest stretch whose crops lean to the
    officials' kit (the change point that maximises the summed ``official crops - share * crops`` from it
    to ``end``); ``end`` when no stretch leans that way."""
    best, gain, onset = 0.0, 0.0, end
    for frame, off, n, share in reversed(evidence):
        if frame >= end:
            continue
        if frame < floor:
            break
        gain += off - share * n
        if gain > best:
            best, onset = gain, frame
    return onset


def mark_run(runs: list[list[int]], frame: int) -> None:
    """Add ``frame`` to ``runs`` ([first, last] frame runs, in order): the last run grows by a next frame."""
    if runs and runs[-1][1] == frame - 1:
        runs[-1][1] = frame
    elif not runs or runs[-1][1] < frame:
        runs.append([frame, frame])


def doubted_official(frame: int, doubt: list[list[int]], labels: list[tuple[int, int]], last: int,
                     starts: list[int], official: int) -> bool:
    """Recorded: whether a track's ``frame`` withheld as next in line for an empty official place (``doubt``:
    its [first, last] runs) is an official's: the track's live ``labels`` ((frame, label) at each change, the
    last one lasting to ``last``) hold ``official`` somewhere in the side segment (``starts``: the recorded
    segments' first frames) around ``frame``."""
    i = bisect_right([a for a, _b in doubt], frame) - 1
    if i < 0 or doubt[i][1] < frame or not starts:
        return False
    j = max(bisect_right(starts, frame) - 1, 0)
    lo, hi = starts[j], starts[j + 1] if j + 1 < len(starts) else last + 1
    for k, (begin, label) in enumerate(labels):
        end = labels[k + 1][0] if k + 1 < len(labels) else last + 1
        if label == official and begin < hi and end > lo:
            return True
    return False


def next_official(runs: list[tuple[int, int]], i: int, lead_in: bool, unknown: int, official: int) -> int | None:
    """Recorded: the index of the official run in a track's ``(frame, live label)`` ``runs`` that frames of run
    ``i`` may be backdated into — the next run, or with ``lead_in`` the one after the first label when run ``i``
    is the track's unlabelled start (``TeamConfig.official_lead_in``); None when there is none."""
    if i + 1 < len(runs) and runs[i + 1][1] == official:
        return i + 1
    if lead_in and i == 0 and runs[0][1] == unknown and len(runs) > 2 and runs[2][1] == official:
        return 2
    return None
