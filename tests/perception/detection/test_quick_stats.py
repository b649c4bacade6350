"""The detector's quick ``cov`` / ``percentile`` equal numpy's to the bit."""

import numpy as np
import pytest

from perception.detection.quick_stats import cov_rows, percentiles


@pytest.mark.parametrize("n", [1, 2, 3, 7, 33, 34, 35, 100, 257, 1000])
def test_percentiles_equal_numpys(n):
    rng = np.random.default_rng(n)
    for scale in (1e-3, 1.0, 40.0):
        u = rng.normal(0, scale, n)
        for q in ((3.0, 97.0), (2.0, 98.0), (0.0, 50.0, 100.0)):
            assert percentiles(u, q) == np.percentile(u, q).tolist()
    assert percentiles(np.full(n, 0.25), (3.0, 97.0)) == np.percentile(np.full(n, 0.25), (3.0, 97.0)).tolist()


@pytest.mark.parametrize("n", [2, 3, 17, 300])
def test_cov_rows_equal_numpys(n):
    rng = np.random.default_rng(n)
    xy = rng.normal(0, 2.0, (n, 2))
    m = (xy - xy.mean(axis=0)).T  # a transposed view, as the box fit passes it
    np.testing.assert_array_equal(cov_rows(m), np.cov(m))
    np.testing.assert_array_equal(cov_rows(np.ascontiguousarray(m)), np.cov(np.ascontiguousarray(m)))


def test_percentiles_of_nothing_is_refused():
    with pytest.raises(ValueError):
        percentiles(np.zeros(0), (3.0,))
