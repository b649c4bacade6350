"""Retro-correction of recorded identities: an identity change carried back to the crossing where it began.

The identity layer undoes a tracker id swap only once each track's appearance resembles the other's
identity (about a second after the crossing, often more; in a scrum, several seconds later and through a
chain of changes). Until then each identity followed another player, and the recorded samples credit it with
that player's path, plus a jump when the change comes. So, for every **change** — a track taking, between two
of its samples at most ``gap_s`` apart, an identity that another track (its **holder**) held up to ``held_s``
before, and keeping it at least ``settle_s`` — the track's samples under its old identity are given the new
one back to the two tracks' crossing: the frame of closest approach in the latest stretch of frames the
track and the holder were within ``contact_m`` of each other (up to ``contact_slack_s``, 1 s, farther apart
does not end the stretch), looking back at most ``window_s``. A two-track
exchange is two such changes with one crossing; a three-way change in a scrum is three, each carried back to
the crossing with its own holder. Where a carried-back sample and the holder's own recorded sample name the
same identity in one frame, the carried-back one is kept (the holder was, by then, on someone else). With
``give_holder`` (on) the holder's samples of the new identity since the crossing take the track's old identity
instead (the change's own holder only; an earlier holder too with ``give_earlier``, off: procedural 405), where that identity has no other sample in the frame: the exchange's other half, which the layer never
made when the holder ended and the old identity went to a new track later (procedural 97).

**Earlier holders** (``earlier_holders``, on; its first form, without ``earlier_at_end``, cost session 21's held-out
procedural 87 a player): the tracks that held the new identity before its holder, within
``window_s``, are holders too, latest first: where the holder never met the track (an identity lost, then
briefly on a third player before the layer found its own again: procedural 79), the crossing is the track's
latest contact with one of them. A holder that held the identity under ``brief_s`` (1 s) is tried after them:
in a scrum the identity passes through a track for a few frames on its way back, and the latest contact with
that track comes after the real swap (procedural 81: the track's contact with the brief holder is 1.6 s after
its swap with the identity's own track). Neither applies to a change that lasts only because the recording ends
(``earlier_at_end``, off: procedural 87's layer change in the last frame, carried through the identity's earlier
track to a contact 4 s before, all 34 samples wrong). A change
with no crossing in the window, with no recent holder (an identity found again after it was lost) or that
does not last ``settle_s`` is left as it is — unless it lasts to the recording's end (``end_settles``, on): the
layer's last word, which nothing after it can take back (procedural 73: an exchange 0.5 s before the end, after
1.4 s of two identities on each other's players). Recorded figures only: the live ones are right from the change
on.

A **passing change** (``undo_passing``) is one the layer takes back: a track's identity A gives way to
another — or to several in turn — for at most ``passing_s`` (None: ``settle_s``) and then A comes back to the
same track (its samples never more than ``gap_s`` apart), A having held the track at least ``passing_s`` before
and after
(or from the recording's start / to its end: in a scrum, where identities pass through a track on their
way elsewhere, the layer's changes are left to the carrying back below). The track is taken to have followed A's player throughout, and its samples in between are
given A back, first, before the lasting changes are carried; such a sample wins a frame it shares with
another track's sample of A (that track held A only while the layer was wrong). On the tuning games these
were two tracks exchanging identities for 1-2 s and exchanging back, each track on its own player all along;
procedural 403's was 2.4 s, over ``settle_s``, and carried back 5 s to the tracks' earlier contact (a passing
limit of its own, 3 s: docs/bench/history/analytics-e2e.md, "Session 24 (passing)"); procedural 603's was a
4.8-s rotation of three identities among three tracks 5-13 m apart, carried to wrong holders (5 s: "Session 25
(passing)").
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

__all__ = ["Change", "RetroConfig", "changes", "passing", "retro_correct"]


@dataclass(frozen=True)
class RetroConfig:
    window_s: float = 10.0  # how far back a change may be carried
    contact_m: float = 1.0  # the two tracks this near: the crossing where the swap is taken to begin
    gap_s: float = 0.5  # a change between two samples of a track at most this far apart
    held_s: float = 2.0  # ... to an identity another track held at most this long before
    settle_s: float = 2.0  # ... and kept on the track at least this long (a passing change is not carried)
    undo_passing: bool = True  # a track's identity that leaves it for under passing_s and comes back: never left
    # the passing change's limit (s): how long the identity may be away, and held before and after; None: settle_s
    # (the rule before session 24); 3 (session 24): procedural 403's wrong 2.4-s exchange, taken back by the layer,
    # is undone; 5 (session 25): procedural 603's 4.8-s rotation of three identities among tracks that never met
    passing_s: float | None = 5.0
    end_settles: bool = True  # a change kept to the recording's end counts as lasting, however short
    earlier_holders: bool = True  # the identity's earlier tracks in window_s are holders too (False: old rule)
    brief_s: float = 1.0  # ... and a holder that held the identity under this long is tried after them
    earlier_at_end: bool = False  # ... also for a change lasting only by end_settles (False: holder alone)
    # a contact goes on through up to this long (s) with both tracks seen farther than contact_m apart (two
    # players walking side by side drift past contact_m for a moment; procedural 93); 0: it ends at once
    contact_slack_s: float = 1.0
    # a change's holder's samples under the new identity since the crossing take the track's old one, where that
    # identity has no other sample in the frame (the exchange's other half when the layer never made it: procedural 97)
    give_holder: bool = True
    give_earlier: bool = False  # ... also where the crossing is with an earlier holder (procedural 405: wrong)

    def __post_init__(self) -> None:
        from perception.errors import ConfigError

        for name in ("window_s", "contact_m", "gap_s", "held_s"):
            if not getattr(self, name) > 0:
                raise ConfigError(f"retro.{name}", f"must be > 0, got {getattr(self, name)!r}")
        for name in ("settle_s", "brief_s", "contact_slack_s", "passing_s"):
            if getattr(self, name) is not None and not getattr(self, name) >= 0:
                raise ConfigError(f"retro.{name}", f"must be >= 0, got {getattr(self, name)!r}")


    @property
    def passing_limit_s(self) -> float:
        """The passing change's limit: ``passing_s``, or ``settle_s`` where it is None."""
        return self.settle_s if self.passing_s is None else self.passing_s


@dataclass(frozen=True)
class Change:
    """Track ``track`` took identity ``new`` (from ``old``) at ``frame``; ``holder``: the track that held
    ``new`` last before, None when no other track held it within ``held_s``."""

    frame: int
    track: int
    old: int
    new: int
    holder: int | None
    earlier: tuple[int, ...] = ()  # the other tracks that held ``new`` before the holder, latest first
    brief: bool = False  # the holder held ``new`` under ``brief_s``: the earlier tracks are tried first


def _columns(samples: pd.DataFrame, rate_hz: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    frame = np.round(samples["t"].to_numpy() * rate_hz).astype(np.int64)
    return frame, samples["track_id"].to_numpy().astype(np.int64), samples["player_id"].to_numpy().astype(np.int64)


def _held_to(f: np.ndarray, tr: np.ndarray, ids: np.ndarray, k: int, gap: int) -> int:
    """The last frame the identity at sorted sample ``k`` stays on its track from there (steps of at most
    ``gap``)."""
    q = k
    while q + 1 < len(f) and tr[q + 1] == tr[k] and ids[q + 1] == ids[k] and f[q + 1] - f[q] <= gap:
        q += 1
    return int(f[q])


def identity_index(frame: np.ndarray, track: np.ndarray, ids: np.ndarray) -> dict[int, tuple[np.ndarray, np.ndarray]]:
    """Identity -> (its samples' frames, their tracks), in time order."""
    out: dict[int, tuple[np.ndarray, np.ndarray]] = {}
    by_time = np.lexsort((frame, ids))
    for idx in np.split(by_time, np.flatnonzero(np.diff(ids[by_time])) + 1):
        if len(idx):
            out[int(ids[idx[0]])] = (frame[idx], track[idx])
    return out


def last_holder(frames_j: np.ndarray, tracks_j: np.ndarray, f: int, track: int, held: int) -> tuple[int | None, int]:
    """The other track an identity (its ``identity_index`` entry) was last on before frame ``f``, at most ``held``
    frames before (None: none, or ``track`` itself), and the index of that last sample (-1: none)."""
    p = int(np.searchsorted(frames_j, f)) - 1
    holder = int(tracks_j[p]) if p >= 0 and tracks_j[p] != track and frames_j[p] >= f - held else None
    return holder, p


def changes(samples: pd.DataFrame, rate_hz: float, config: RetroConfig | None = None) -> list[Change]:
    """Every lasting identity change of a track in ``samples`` (t, player_id, track_id), in track then time
    order (see the module docstring)."""
    cfg = config or RetroConfig()
    frame, track, ids = _columns(samples, rate_hz)
    gap, held = max(1, round(cfg.gap_s * rate_hz)), round(cfg.held_s * rate_hz)
    settle, back = round(cfg.settle_s * rate_hz), max(1, int(round(cfg.window_s * rate_hz)))
    of_ident = identity_index(frame, track, ids)
    order = np.lexsort((frame, track))
    f, tr, i = frame[order], track[order], ids[order]
    out, last = [], int(frame.max()) if len(frame) else 0
    for k in np.flatnonzero((tr[1:] == tr[:-1]) & (i[1:] != i[:-1]) & (np.diff(f) <= gap)) + 1:
        held_to = _held_to(f, tr, i, int(k), gap)
        if held_to - f[k] < settle and not (cfg.end_settles and held_to == last):
            continue
        frames_j, tracks_j = of_ident[int(i[k])]
        holder, p = last_holder(frames_j, tracks_j, int(f[k]), int(tr[k]), held)
        earlier = ()
        if cfg.earlier_holders and holder is not None and (cfg.earlier_at_end or held_to - f[k] >= settle):
            earlier = _earlier(frames_j, tracks_j, p, int(tr[k]), holder, int(f[k]) - back)
        brief = bool(earlier) and _run_frames(frames_j, tracks_j, p, gap) < cfg.brief_s * rate_hz
        out.append(Change(int(f[k]), int(tr[k]), int(i[k - 1]), int(i[k]), holder, earlier, brief))
    return out


def _run_frames(frames_j: np.ndarray, tracks_j: np.ndarray, p: int, gap: int) -> int:
    """Frames an identity's run on one track lasted up to its sample ``p`` (steps of at most ``gap``)."""
    q = p
    while q > 0 and tracks_j[q - 1] == tracks_j[p] and frames_j[q] - frames_j[q - 1] <= gap:
        q -= 1
    return int(frames_j[p] - frames_j[q])


def _earlier(
    frames_j: np.ndarray, tracks_j: np.ndarray, p: int, track: int, holder: int, since: int
) -> tuple[int, ...]:
    """The tracks other than ``track`` and ``holder`` an identity held from its sample ``p`` back to frame
    ``since``, latest first."""
    out: list[int] = []
    q = p
    while q >= 0 and frames_j[q] >= since:
        t = int(tracks_j[q])
        if t not in (track, holder) and t not in out:
            out.append(t)
        q -= 1
    return tuple(out)


def _crossing(pos: dict[tuple[int, int], np.ndarray], f: int, a: int, b: int, back: int, contact_m: float,
              slack: int = 0) -> int | None:
    """The frame of closest approach of tracks a and b in their latest contact (both seen within
    ``contact_m``; up to ``slack`` frames in a row seen farther apart do not end it) in [f - back, f); None
    without one."""
    best, best_d, inside, out = None, np.inf, False, 0
    for g in range(f - 1, f - back - 1, -1):
        pa, pb = pos.get((g, a)), pos.get((g, b))
        d = np.linalg.norm(pa - pb) if pa is not None and pb is not None else np.inf
        if d <= contact_m:
            inside, out = True, 0
            if d < best_d:
                best, best_d = g, d
        elif inside and pa is not None and pb is not None:
            out += 1
            if out > slack:
                break  # the contact began here
    return best


def passing(samples: pd.DataFrame, rate_hz: float, config: RetroConfig | None = None) -> np.ndarray:
    """Per sample of ``samples`` (t, player_id, track_id) the identity with every passing change undone (see
    the module docstring)."""
    cfg = config or RetroConfig()
    frame, track, ids = _columns(samples, rate_hz)
    gap, settle = max(1, round(cfg.gap_s * rate_hz)), round(cfg.passing_limit_s * rate_hz)
    order = np.lexsort((frame, track))
    f, tr, i = frame[order], track[order], ids[order]
    cut = np.flatnonzero((tr[1:] != tr[:-1]) | (i[1:] != i[:-1]) | (np.diff(f) > gap)) + 1
    starts, ends = np.r_[0, cut], np.r_[cut, len(f)] - 1  # runs of one identity on one track, no gap
    first, last = int(f.min()), int(f.max())

    def steady(r: int) -> bool:  # a run held the limit, or up to the recording's start or end
        return f[ends[r]] - f[starts[r]] >= settle or f[starts[r]] == first or f[ends[r]] == last

    fixed = i.copy()
    for r in range(len(starts)):
        q = r + 1  # the runs after r on its track, joined without a gap, while they last under settle
        while (q < len(starts) and tr[starts[q]] == tr[ends[r]] and f[starts[q]] - f[ends[q - 1]] <= gap
               and f[starts[q]] - f[ends[r]] <= settle and i[starts[q]] != i[ends[r]]):
            q += 1
        back = q > r + 1 and q < len(starts) and tr[starts[q]] == tr[ends[r]] and i[starts[q]] == i[ends[r]]
        if back and f[starts[q]] - f[ends[q - 1]] <= gap and f[starts[q]] - f[ends[r]] <= settle \
                and steady(r) and steady(q):
            fixed[ends[r] + 1:starts[q]] = i[ends[r]]
    out = np.empty_like(ids)
    out[order] = fixed
    return out


def _undo_passing(samples: pd.DataFrame, rate_hz: float, cfg: RetroConfig) -> pd.DataFrame:
    """``samples`` with their passing changes undone; an undone sample wins the frame it shares with another
    sample of its identity."""
    out = samples.copy()
    ids = passing(out, rate_hz, cfg)
    out["_kept"] = ids == out["player_id"].to_numpy()
    out["player_id"] = ids
    out = out.sort_values(["t", "_kept"], kind="stable").drop_duplicates(["t", "player_id"], keep="first")
    return out.drop(columns="_kept").reset_index(drop=True)


def retro_correct(samples: pd.DataFrame, rate_hz: float, config: RetroConfig | None = None) -> pd.DataFrame:
    """``samples`` (t, player_id, x, y, track_id) with each passing identity change undone (``undo_passing``)
    and each lasting one carried back to its crossing."""
    cfg = config or RetroConfig()
    if samples.empty:
        return samples
    out = _undo_passing(samples, rate_hz, cfg) if cfg.undo_passing else samples.copy()
    frame, track, ids0 = _columns(out, rate_hz)
    pos = {(int(f), int(tr)): xy for f, tr, xy in zip(frame, track, out[["x", "y"]].to_numpy(), strict=True)}
    back = max(1, int(round(cfg.window_s * rate_hz)))
    slack = int(round(cfg.contact_slack_s * rate_hz))
    ids = ids0.copy()
    moved, given = np.zeros(len(out), bool), np.zeros(len(out), bool)
    for ch in changes(out, rate_hz, cfg):
        start, holder = None, None
        tried = (*ch.earlier, ch.holder) if ch.brief else (ch.holder, *ch.earlier)
        for holder in () if ch.holder is None else tried:
            start = _crossing(pos, ch.frame, ch.track, holder, back, cfg.contact_m, slack)
            if start is not None:
                break
        if start is None:
            continue
        span = (frame > start) & (frame < ch.frame)
        sel = span & (track == ch.track) & (ids0 == ch.old)
        ids[sel], moved, given = ch.new, moved | sel, given & ~sel
        if cfg.give_holder and (cfg.give_earlier or holder == ch.holder):  # the holder's samples of N: O's
            mine = span & (track == holder) & (ids == ch.new) & ~moved
            ids[mine], given = ch.old, given | mine
    out["player_id"] = ids
    # a carried-back sample first (it wins a frame it shares with the holder's own), a given one last
    out["_rank"] = np.where(moved, 0, np.where(given, 2, 1))
    out = out.sort_values(["t", "_rank"], kind="stable").drop_duplicates(["t", "player_id"], keep="first")
    return out.drop(columns="_rank").sort_values(["player_id", "t"], ignore_index=True)
