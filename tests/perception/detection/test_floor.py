"""Floor-plane fit: tilt, unevenness, clutter, refusal."""

from __future__ import annotations

import numpy as np
import pytest

from perception.detection.floor import fit_floor
from perception.errors import PipelineError


def _floor(rng, n=20000, a=0.01, b=-0.006, c=0.03, bump=0.015):
    xy = rng.uniform(-15, 15, size=(n, 2))
    z = a * xy[:, 0] + b * xy[:, 1] + c + bump * np.sin(xy[:, 0]) + rng.normal(scale=0.01, size=n)
    return np.c_[xy, z]


def test_tilted_uneven_floor_with_people_is_recovered():
    rng = np.random.default_rng(3)
    floor = _floor(rng)
    clutter = np.c_[rng.uniform(-3, 3, size=(6000, 2)), rng.uniform(0.2, 2.0, size=6000)]
    plane = fit_floor(np.r_[floor, clutter])
    assert plane.a == pytest.approx(0.01, abs=0.002)
    assert plane.b == pytest.approx(-0.006, abs=0.002)
    assert plane.c == pytest.approx(0.03, abs=0.01)
    assert 0.5 < plane.tilt_deg < 0.8
    h = plane.height(clutter)
    assert np.all(h > 0.1)


def test_floor_far_from_zero_is_found():
    rng = np.random.default_rng(4)
    plane = fit_floor(_floor(rng, c=-1.23, a=0.0, b=0.0))
    assert plane.c == pytest.approx(-1.23, abs=0.01)


def test_too_few_points_and_steep_planes_are_refused():
    rng = np.random.default_rng(5)
    with pytest.raises(PipelineError, match="cannot fit a floor"):
        fit_floor(rng.normal(size=(10, 3)))
    with pytest.raises(PipelineError, match="tilted"):
        fit_floor(_floor(rng, a=0.3, bump=0.0), band_m=2.0, max_tilt_deg=5.0)
