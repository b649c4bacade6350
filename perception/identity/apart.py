"""Identity changes between tracks that never met, undone in the recorded samples.

The tracker moves a track onto another player only where the two players meet (a contact, a missed frame
beside someone). The identity layer, though, may move identities between two tracks it sees at once however
far apart they are: its joint assignment weighs the tracks' looks against the identities' galleries, and the
crossing gate that would forbid such a change is off by default (``IdentityConfig.crossing_m``). So an
identity's samples can jump from one track to another tens of metres away — in a three-way change, a
goalkeeper's identity onto an outfield player's track and back — and each identity is credited with another
player's path. An **apart change** is a change of a track T from identity O to N (between two of T's
samples at most ``gap_s`` apart; T does not hold O again within ``settle_s``: a shorter one is a passing change,
the retro-correction's) whose N was last seen, up to ``held_s`` before, on another track H that T was never
within ``apart_m`` of in the ``window_s`` before (both seen, and together for at least ``together_s`` of it:
a track that began only after H ended may be a new track on H's player, as on procedural 89): no tracker swap
can have put N's player on T. It
is undone: T's samples from the change go back to O until T holds O again, misses more than ``gap_s``, or takes
an identity in a lasting change that is not apart (from a track it met, or from none); shorter changes in
between are given back too. The changes are undone in time order and the rest read again after each (so the
second step of a chain through a third track reads as the change it is). The tracks then keep the identities
they had, and a swap the layer was correcting late (a tracker swap at the tracks' last crossing, long before)
is left to the look judges that run after (``perception.identity.cold_start``, ``contact_judge``), whose
profiles no longer mix the two players. Recorded figures only; the live layer and its identities are untouched.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

from perception.identity.retro import Change, identity_index, last_holder

__all__ = ["ApartConfig", "apart_changes", "undo_apart_changes"]


@dataclass(frozen=True)
class ApartConfig:
    apart_m: float = 5.0  # the two tracks never this near in the window: no tracker swap between them
    window_s: float = 10.0  # how far back the two tracks' meeting is looked for
    gap_s: float = 0.5  # a change between two samples of a track at most this far apart
    held_s: float = 2.0  # ... to an identity another track held at most this long before
    settle_s: float = 2.0  # a change counts when the track does not hold its old identity again this long
    together_s: float = 1.0  # ... and the two tracks were both seen at least this long in the window (0: any)

    def __post_init__(self) -> None:
        from perception.errors import ConfigError

        for name in ("apart_m", "window_s", "gap_s", "held_s", "settle_s"):
            if not getattr(self, name) > 0:
                raise ConfigError(f"apart.{name}", f"must be > 0, got {getattr(self, name)!r}")
        if not self.together_s >= 0:
            raise ConfigError("apart.together_s", f"must be >= 0, got {self.together_s!r}")


def _met(
    pos: dict[int, dict[int, np.ndarray]],
    a: int,
    b: int,
    f: int,
    back: int,
    apart_m: float,
    together: int = 0,
) -> bool:
    """Tracks a and b both seen within ``apart_m`` of each other in a frame of [f - back, f), or both seen in
    fewer than ``together`` frames of it (too little seen together to say they never met)?"""
    pa, pb = pos.get(a, {}), pos.get(b, {})
    common = [g for g in range(max(0, f - back), f) if g in pa and g in pb]
    return len(common) < together or any(float(np.hypot(*(pa[g] - pb[g]))) <= apart_m for g in common)


def apart_changes(
    samples: pd.DataFrame, rate_hz: float, config: ApartConfig | None = None
) -> tuple[np.ndarray, list]:
    """Per sample of ``samples`` (t, player_id, x, y, track_id) the identity with every apart change undone, and
    the undone changes (``retro.Change``), in time order (see the module docstring)."""
    cfg = config or ApartConfig()
    frame = np.round(samples["t"].to_numpy() * rate_hz).astype(np.int64)
    track = samples["track_id"].to_numpy().astype(np.int64)
    ids = samples["player_id"].to_numpy().astype(np.int64).copy()
    xy = samples[["x", "y"]].to_numpy()
    pos: dict[int, dict[int, np.ndarray]] = {}
    for f, tr, p in zip(frame.tolist(), track.tolist(), xy, strict=True):
        pos.setdefault(tr, {})[f] = p
    back, gap = max(1, round(cfg.window_s * rate_hz)), max(1, round(cfg.gap_s * rate_hz))
    held, settle = round(cfg.held_s * rate_hz), round(cfg.settle_s * rate_hz)
    together = round(cfg.together_s * rate_hz)
    undone, after = [], -1
    while True:
        found = [ch for ch in _changes(frame, track, ids, gap, held, settle) if ch.frame > after]
        todo = [ch for ch in found if _apart(pos, ch, back, cfg.apart_m, together)]
        if not todo:
            return ids, undone
        first = min(ch.frame for ch in todo)
        stops = {
            (ch.track, ch.frame)
            for ch in found
            if ch.frame > first and not _apart(pos, ch, back, cfg.apart_m, together)
        }
        for ch in (ch for ch in todo if ch.frame == first):
            _give_back(frame, track, ids, ch, gap, stops)
            undone.append(ch)
        after = first


def _changes(
    frame: np.ndarray, track: np.ndarray, ids: np.ndarray, gap: int, held: int, settle: int
) -> list[Change]:
    """Each change of a track's identity from O to N between two samples at most ``gap`` frames apart after which
    the track does not hold O again for ``settle`` frames; its holder: the other track N's last sample before it
    was on, at most ``held`` frames before (None: none, or the same track)."""
    by_ident = identity_index(frame, track, ids)
    order = np.lexsort((frame, track))
    f, tr, i = frame[order], track[order], ids[order]
    out = []
    for k in np.flatnonzero((tr[1:] == tr[:-1]) & (i[1:] != i[:-1]) & (np.diff(f) <= gap)) + 1:
        on = (tr == tr[k]) & (f > f[k]) & (f <= f[k] + settle) & (i == i[k - 1])
        if on.any():
            continue  # the track holds its old identity again within settle: a passing change
        holder, _ = last_holder(*by_ident[int(i[k])], int(f[k]), int(tr[k]), held)
        out.append(Change(int(f[k]), int(tr[k]), int(i[k - 1]), int(i[k]), holder))
    return out


def _apart(pos: dict[int, dict[int, np.ndarray]], ch, back: int, apart_m: float, together: int = 0) -> bool:
    """A change from a holder that never met the track in the window (see the module docstring)."""
    return ch.holder is not None and not _met(pos, ch.track, ch.holder, ch.frame, back, apart_m, together)


def _give_back(frame: np.ndarray, track: np.ndarray, ids: np.ndarray, ch, gap: int, stops: set) -> None:
    """``ch.track``'s samples from ``ch.frame`` go back to ``ch.old`` (steps of at most ``gap``) until the track
    holds ``ch.old`` again or takes an identity in a lasting change that is not apart (``stops``)."""
    sel = np.flatnonzero((track == ch.track) & (frame >= ch.frame))
    sel = sel[np.argsort(frame[sel], kind="stable")]
    prev = ch.frame
    for k in sel:
        if ids[k] == ch.old or frame[k] - prev > gap or (ch.track, int(frame[k])) in stops:
            break
        ids[k], prev = ch.old, frame[k]


def undo_apart_changes(
    samples: pd.DataFrame, rate_hz: float, config: ApartConfig | None = None
) -> tuple[pd.DataFrame, int]:
    """``samples`` with every apart change undone (see the module docstring), and the samples given back; where
    a given-back sample and another track's sample name one identity in a frame, the other one is kept."""
    if samples.empty:
        return samples, 0
    ids, _ = apart_changes(samples, rate_hz, config)
    moved = ids != samples["player_id"].to_numpy()
    out = samples.assign(player_id=ids, _moved=moved)
    out = out.sort_values(["t", "_moved"], kind="stable").drop_duplicates(["t", "player_id"], keep="first")
    return out.drop(columns="_moved").sort_values(["player_id", "t"], ignore_index=True), int(moved.sum())
