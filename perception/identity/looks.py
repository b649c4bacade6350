"""Appearance looks of recorded samples, shared by the recorded corrections (contact judge, detours, cold start).

A look is the unit mean of standardised appearance features (each dimension standardised over every feature
of the recording); two tracks' looks against two identities' profiles tell a swap.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

__all__ = ["standardised", "unit_mean", "swapped_by", "with_identities"]


def standardised(features: dict, frame: np.ndarray, track: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per (frame, track) sample its standardised feature (rows of zeros where none) and whether it has one."""
    allf = np.asarray(list(features.values()), np.float64)
    mean, scale = allf.mean(axis=0), allf.std(axis=0) + 1e-6
    z = np.zeros((len(frame), allf.shape[1]))
    has = np.zeros(len(frame), bool)
    for k, key in enumerate(zip(frame.tolist(), track.tolist(), strict=True)):
        f = features.get(key)
        if f is not None:
            z[k], has[k] = (np.asarray(f, np.float64).ravel() - mean) / scale, True
    return z, has


def unit_mean(z: np.ndarray, sel: np.ndarray, min_features: int) -> np.ndarray | None:
    """The unit mean of the rows ``sel`` of ``z`` (None: fewer than ``min_features`` or a zero mean)."""
    if int(sel.sum()) < min_features:
        return None
    m = z[sel].mean(axis=0)
    n = float(np.linalg.norm(m))
    return m / n if n > 0 else None


def swapped_by(prof: list, va: np.ndarray, vb: np.ndarray) -> float:
    """How much more tracks a, b read as identities y, x than as x, y (``prof``: [x, y]; sum of two cosines)."""
    return float(va @ prof[1] + vb @ prof[0] - va @ prof[0] - vb @ prof[1])


def with_identities(samples: pd.DataFrame, ids: np.ndarray) -> pd.DataFrame:
    """``samples`` under the identities ``ids``, one sample per (t, identity), sorted by identity and time."""
    out = samples.copy()
    out["player_id"] = ids
    out = out.drop_duplicates(["t", "player_id"], keep="first")
    return out.sort_values(["player_id", "t"], ignore_index=True)
