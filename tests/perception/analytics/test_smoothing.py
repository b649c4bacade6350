"""Windowed smoothers: Savitzky-Golay equals scipy's, every smoother keeps a straight run, cuts noise."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.signal import savgol_filter

from perception.analytics.batch import smoother_for
from perception.analytics.config import AnalyticsConfig
from perception.analytics.smoothing import make_smoother, window_samples
from perception.errors import ConfigError


def test_window_is_odd_and_long_enough():
    assert window_samples(1.3, 10.0) == 13
    assert window_samples(1.2, 10.0) == 13
    assert window_samples(0.1, 10.0, 5) == 5
    assert make_smoother("none", 1.3, 10.0).window == 1


def test_savgol_equals_scipy_interp_mode():
    rng = np.random.default_rng(0)
    x = rng.normal(size=(57, 2))
    sm = make_smoother("savgol", 1.3, 10.0, savgol_order=3)
    np.testing.assert_allclose(sm.smooth(x), savgol_filter(x, 13, 3, axis=0, mode="interp"), atol=1e-12)
    short = x[:7]  # shorter than the window: one polynomial over the whole segment
    fit = np.polynomial.polynomial.polyfit(np.arange(7), short, 3)
    np.testing.assert_allclose(sm.smooth(short), np.polynomial.polynomial.polyval(np.arange(7), fit).T,
                               atol=1e-9)


@pytest.mark.parametrize("kind", ["savgol", "butterworth", "kalman"])
def test_rows_sum_to_one_and_straight_runs_survive(kind):
    sm = smoother_for(AnalyticsConfig(smoothing=kind), None, 10.0)  # the configured windows
    assert sm.centre.sum() == pytest.approx(1.0, abs=1e-5)
    np.testing.assert_allclose(sm.matrix(6).sum(axis=1), 1.0, atol=1e-6)
    t = np.arange(80) * 0.1
    line = np.stack([3.0 + 7.0 * t, 1.0 - 2.0 * t], axis=1)
    # interior samples are (near) exact for every smoother; the ends within 3 mm
    np.testing.assert_allclose(sm.smooth(line)[sm.lag:-sm.lag], line[sm.lag:-sm.lag], atol=1e-4)
    np.testing.assert_allclose(sm.smooth(line), line, atol=3e-3)


@pytest.mark.parametrize("kind", ["savgol", "butterworth", "kalman"])
def test_noise_is_reduced(kind):
    rng = np.random.default_rng(1)
    noise = rng.normal(0, 0.05, (2000, 2))
    out = smoother_for(AnalyticsConfig(smoothing=kind), None, 10.0).smooth(noise)
    assert np.std(np.diff(out, axis=0)) < 0.2 * np.std(np.diff(noise, axis=0))


def test_unknown_smoother_is_a_config_error():
    with pytest.raises(ConfigError):
        make_smoother("auto", 1.3, 10.0)
    with pytest.raises(ConfigError):
        make_smoother("savgol", 1.3, 0.0)
