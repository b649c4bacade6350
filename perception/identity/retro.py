"""Retro-correction of recorded identities: an undone id swap re-labelled back to the crossing where it began.

The identity layer undoes a tracker id swap only once each track's appearance resembles the other's
identity (about a second after the crossing, often more). Until then each identity followed the other
player, and the recorded samples credit each with the other's path, plus a jump when the swap is undone.
When, at some frame, a track takes the identity that another track held the frame before, and that other
track takes its identity (an exchange), the two tracks' samples are exchanged back to their crossing: the frame of
closest approach in the latest stretch of frames the two tracks were within ``contact_m`` of each other,
looking back at most ``window_s``: the
recorded figures are corrected after the fact (the live ones are right from the exchange on). An
exchange with no such crossing in the window is left as it is.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

__all__ = ["RetroConfig", "retro_correct", "exchanges"]


@dataclass(frozen=True)
class RetroConfig:
    window_s: float = 10.0  # how far back an exchange may be carried
    contact_m: float = 1.0  # the two tracks this near: the crossing where the swap is taken to begin

    def __post_init__(self) -> None:
        from perception.errors import ConfigError

        if not self.window_s > 0:
            raise ConfigError("retro.window_s", f"must be > 0, got {self.window_s!r}")
        if not self.contact_m > 0:
            raise ConfigError("retro.contact_m", f"must be > 0, got {self.contact_m!r}")


def exchanges(samples: pd.DataFrame, rate_hz: float) -> list[tuple[int, int, int]]:
    """(frame, track a, track b) where tracks a and b exchanged their identities between frame - 1 and frame."""
    frame = np.round(samples["t"].to_numpy() * rate_hz).astype(np.int64)
    ident = dict(zip(zip(frame.tolist(), samples["track_id"].tolist(), strict=True),
                     samples["player_id"].tolist(), strict=True))
    holder = {(f, i): tr for (f, tr), i in ident.items()}
    out = []
    for (f, tr), i in sorted(ident.items()):
        before = ident.get((f - 1, tr))
        if before is None or before == i:
            continue
        other = holder.get((f - 1, i))  # the track that held my new identity a frame ago
        if other is not None and other != tr and tr < other and ident.get((f, other)) == before:
            out.append((f, int(tr), int(other)))
    return out


def _crossing(pos: dict[tuple[int, int], np.ndarray], f: int, a: int, b: int, back: int, contact_m: float) -> int | None:
    """The frame of closest approach of tracks a and b in their latest contact (both seen within
    ``contact_m``) in [f - back, f); None without one."""
    best, best_d, inside = None, np.inf, False
    for g in range(f - 1, f - back - 1, -1):
        pa, pb = pos.get((g, a)), pos.get((g, b))
        d = np.linalg.norm(pa - pb) if pa is not None and pb is not None else np.inf
        if d <= contact_m:
            inside = True
            if d < best_d:
                best, best_d = g, d
        elif inside and pa is not None and pb is not None:
            break  # the contact began here
    return best


def retro_correct(samples: pd.DataFrame, rate_hz: float, config: RetroConfig | None = None) -> pd.DataFrame:
    """``samples`` (t, player_id, x, y, track_id) with each undone exchange carried back to its crossing."""
    cfg = config or RetroConfig()
    if samples.empty:
        return samples
    out = samples.copy()
    frame = np.round(out["t"].to_numpy() * rate_hz).astype(np.int64)
    track = out["track_id"].to_numpy()
    pos = {(int(f), int(tr)): xy for f, tr, xy in zip(frame, track, out[["x", "y"]].to_numpy(), strict=True)}
    back = max(1, int(round(cfg.window_s * rate_hz)))
    ids = out["player_id"].to_numpy().copy()
    for f, a, b in exchanges(out, rate_hz):
        start = _crossing(pos, f, a, b, back, cfg.contact_m)
        if start is None:
            continue
        held_a, held_b = _before(ids, frame, track, f, a), _before(ids, frame, track, f, b)
        span = (frame > start) & (frame < f)
        on_a = span & (track == a) & (ids == held_a)
        on_b = span & (track == b) & (ids == held_b)
        ids[on_a], ids[on_b] = held_b, held_a
    out["player_id"] = ids
    return out.drop_duplicates(["t", "player_id"], keep="first").sort_values(["player_id", "t"], ignore_index=True)


def _before(ids: np.ndarray, frame: np.ndarray, track: np.ndarray, f: int, tr: int) -> int:
    """The identity track ``tr`` held at frame ``f - 1``."""
    sel = ids[(frame == f - 1) & (track == tr)]
    return int(sel[0]) if len(sel) else -1
