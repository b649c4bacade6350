"""Per-sequence sampling weights of ``courtside train pose --data-weights``."""

from __future__ import annotations

import numpy as np

from perception.errors import ConfigError
from perception.pose.samples import SampleSet

__all__ = ["check_weights", "weighted"]


def check_weights(weights: list[float] | None, n_data: int) -> list[float]:
    """One weight per ``--data`` directory (all 1.0 when not given).

    Raises:
        ConfigError: a count that does not match ``--data`` or a weight that is not > 0 and finite.
    """
    if weights is None:
        return [1.0] * n_data
    if len(weights) != n_data:
        raise ConfigError("--data-weights", f"needs one weight per --data directory ({n_data}), got {len(weights)}")
    for w in weights:
        if not (np.isfinite(w) and w > 0):
            raise ConfigError("--data-weights", f"every weight must be > 0, got {w}")
    return [float(w) for w in weights]


def weighted(samples: SampleSet, weight: float, rng: np.random.Generator) -> SampleSet:
    """``samples`` drawn ``weight`` times per epoch: ``floor(weight)`` copies of every sample and a random
    ``weight - floor(weight)`` fraction of them once more (without replacement; fixed for the run by ``rng``).
    A weight of 1 returns ``samples`` itself and draws nothing from ``rng``."""
    n = len(samples)
    if weight == 1.0 or n == 0:
        return samples
    whole, frac = int(np.floor(weight)), weight - np.floor(weight)
    parts = [np.arange(n)] * whole
    extra = int(round(frac * n))
    if extra:
        parts.append(np.sort(rng.choice(n, extra, replace=False)))
    idx = np.concatenate(parts) if parts else np.arange(0)
    if not len(idx):
        raise ConfigError("--data-weights", f"weight {weight} leaves no sample of {samples.source or 'a --data set'}")
    return samples.subset(idx)
