"""Shared test fixtures."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]


def _find_shared() -> Path:
    env = os.environ.get("COURTSIDE_SHARED")
    if env:
        return Path(env)
    for base in (REPO, *REPO.parents):
        cand = base / "shared"
        if (cand / "data" / "basketball-sample").exists():
            return cand
        cand = base.parent / "shared"
        if (cand / "data" / "basketball-sample").exists():
            return cand
    return REPO.parent / "shared"


SHARED = _find_shared()


@pytest.fixture(scope="session")
def basketball_sample() -> Path:
    """The one real frame of the paper's BasketBall dataset (../shared/data/basketball-sample)."""
    path = SHARED / "data" / "basketball-sample"
    if not path.exists():
        pytest.skip(f"the paper's sample is not at {path}")
    return path
