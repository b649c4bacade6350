"""Id swaps between the two teams, undone in the recorded samples by the kit team each identity was seen in.

A tracker swap in a scrum between two players of different teams (procedural 99, 33 s: track 4 from player 5
onto player 8) that the identity layer and the look judges never undo leaves a mark no swap between team-mates
leaves: each identity's kit team flips, one from A's team to B's, the other the other way, and each holds the
new team from there on. Given each sample's kit team (the recorded team of its track at its frame, e.g.
``perception.analytics.teams.TeamClassifier.recorded_team``; anything but the two teams, 0 and 1, is no
evidence), each identity's samples are cut into **team runs** (consecutive samples of one team); the runs
shorter than ``hold_s`` are dropped (a kit misread in a crowd, a swap there and back) and the neighbours of one
team joined. A **flip** is the step between two kept runs of different teams. Two identities whose flips go
opposite ways, the step of one (from its last sample of the old team to its first of the new) within ``pair_s``
of the other's, and whose samples came within ``contact_m`` of each other in a common frame from ``lead_s``
before the earlier step up to the earlier first sample of the new team (the kit vote lags the swap), were
swapped by the tracker at their nearest approach there (the contact; the latest of equals): from the frame
after it to the end of the shorter of the two new-team runs, the two identities exchange their samples. The pair of nearest steps is undone first and the
flips read again after each undo. Recorded figures only; the live layer and its identities are untouched.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

from perception.identity.looks import with_identities

__all__ = ["KitSwapConfig", "KitSwap", "kit_swaps", "undo_kit_swaps"]


@dataclass(frozen=True)
class KitSwapConfig:
    hold_s: float = 8.0  # a team run this long counts (shorter: a misread kit, a swap there and back)
    pair_s: float = 3.0  # the two identities' flip steps this near in time
    contact_m: float = 1.5  # ... and the two identities this near in a common frame around them
    lead_s: float = 5.0  # ... from this long before the earlier step (the kit vote lags a swap)

    def __post_init__(self) -> None:
        from perception.errors import ConfigError

        for name in ("hold_s", "contact_m"):
            if not getattr(self, name) > 0:
                raise ConfigError(f"kit_swaps.{name}", f"must be > 0, got {getattr(self, name)!r}")
        for name in ("pair_s", "lead_s"):
            if not getattr(self, name) >= 0:
                raise ConfigError(f"kit_swaps.{name}", f"must be >= 0, got {getattr(self, name)!r}")


@dataclass(frozen=True)
class KitSwap:
    """Identities ``ident_a`` (team ``team_a`` before) and ``ident_b`` exchanged their samples of frames
    ``first``..``last`` (``first``: the frame after their contact)."""

    ident_a: int
    ident_b: int
    team_a: int
    first: int
    last: int


@dataclass(frozen=True)
class _Flip:
    ident: int
    old: int  # team before
    new: int  # team after
    end_old: int  # last frame of the old team's run
    start_new: int  # first frame of the new team's run
    end_new: int  # last frame of the new team's run


def _runs(frames: np.ndarray, teams: np.ndarray, hold: int) -> list[list[int]]:
    """[team, first frame, last frame] of the kept team runs of one identity (frames in order), short runs
    dropped and neighbours of one team joined."""
    runs: list[list[int]] = []
    for f, tm in zip(frames.tolist(), teams.tolist(), strict=True):
        if tm not in (0, 1):
            continue
        if runs and runs[-1][0] == tm:
            runs[-1][2] = f
        else:
            runs.append([tm, f, f])
    kept: list[list[int]] = []
    for r in runs:
        if r[2] - r[1] < hold:
            continue
        if kept and kept[-1][0] == r[0]:
            kept[-1][2] = r[2]
        else:
            kept.append(list(r))
    return kept


def _flips(frame: np.ndarray, ids: np.ndarray, kit: np.ndarray, hold: int) -> list[_Flip]:
    out = []
    for ident in np.unique(ids[ids > 0]).tolist():
        m = np.flatnonzero(ids == ident)
        m = m[np.argsort(frame[m], kind="stable")]
        runs = _runs(frame[m], kit[m], hold)
        out.extend(_Flip(ident, a[0], b[0], a[2], b[1], b[2]) for a, b in zip(runs, runs[1:], strict=False))
    return out


def _contact(
    frame: np.ndarray, ids: np.ndarray, xy: np.ndarray, a: int, b: int, lo: int, hi: int, contact_m: float
) -> int | None:
    """The frame in [lo, hi] where identities a and b, both seen, came nearest (the latest of equals), if
    within ``contact_m``; None: never that near."""
    sa = np.flatnonzero((ids == a) & (frame >= lo) & (frame <= hi))
    sb = np.flatnonzero((ids == b) & (frame >= lo) & (frame <= hi))
    pos_b = {int(frame[i]): xy[i] for i in sb}
    near = [
        (round(float(np.hypot(*(xy[i] - pos_b[int(frame[i])]))), 3), int(frame[i]))
        for i in sa
        if int(frame[i]) in pos_b
    ]
    best = min(near, key=lambda dn: (dn[0], -dn[1]), default=None)
    return best[1] if best is not None and best[0] <= contact_m else None


def _best_pair(flips: list[_Flip], frame, ids, xy, cfg: KitSwapConfig, rate_hz: float, done: set):
    """The pair of opposite flips with the nearest steps that met (see the module docstring), as a KitSwap."""
    pair, lead = round(cfg.pair_s * rate_hz), round(cfg.lead_s * rate_hz)
    best, best_gap = None, None
    for i, fa in enumerate(flips):
        for fb in flips[i + 1 :]:
            if fa.ident == fb.ident or (fa.old, fa.new) != (fb.new, fb.old):
                continue
            gap = max(0, max(fa.end_old, fb.end_old) - min(fa.start_new, fb.start_new))
            if gap > pair or (best_gap is not None and gap >= best_gap):
                continue
            lo, hi = min(fa.end_old, fb.end_old) - lead, min(fa.start_new, fb.start_new)
            c = _contact(frame, ids, xy, fa.ident, fb.ident, lo, hi, cfg.contact_m)
            if c is None:
                continue
            swap = KitSwap(fa.ident, fb.ident, fa.old, c + 1, min(fa.end_new, fb.end_new))
            if swap not in done:
                best, best_gap = swap, gap
    return best


def kit_swaps(
    samples: pd.DataFrame, kit: np.ndarray, rate_hz: float, config: KitSwapConfig | None = None
) -> tuple[np.ndarray, list[KitSwap]]:
    """Per sample of ``samples`` (t, player_id, x, y) the identity with the cross-team swaps undone, and the
    swaps; ``kit``: each sample's kit team (0 / 1; anything else: not known)."""
    cfg = config or KitSwapConfig()
    frame = np.round(samples["t"].to_numpy() * rate_hz).astype(np.int64)
    ids = samples["player_id"].to_numpy().astype(np.int64).copy()
    kit = np.asarray(kit, np.int64)
    if len(kit) != len(ids):
        raise ValueError(f"kit: {len(kit)} teams for {len(ids)} samples")
    xy = samples[["x", "y"]].to_numpy(np.float64)
    hold = round(cfg.hold_s * rate_hz)
    found: list[KitSwap] = []
    for _ in range(len(np.unique(ids)) * 2):
        swap = _best_pair(_flips(frame, ids, kit, hold), frame, ids, xy, cfg, rate_hz, set(found))
        if swap is None:
            break
        on = (frame >= swap.first) & (frame <= swap.last)
        a, b = on & (ids == swap.ident_a), on & (ids == swap.ident_b)
        ids[a], ids[b] = swap.ident_b, swap.ident_a
        found.append(swap)
    return ids, found


def undo_kit_swaps(
    samples: pd.DataFrame, kit: np.ndarray, rate_hz: float, config: KitSwapConfig | None = None
) -> tuple[pd.DataFrame, list[KitSwap]]:
    """``samples`` with the cross-team swaps undone (see the module docstring), and the swaps."""
    ids, found = kit_swaps(samples, kit, rate_hz, config)
    return with_identities(samples, ids), found
