import numpy as np

from perception.pose.profile import BodyProfileTracker
from perception.skeleton import BONES
from perception.types import Pose


def test_profile_is_the_median_over_the_history(skeletons):
    tr = BodyProfileTracker(min_frames=3)
    rng = np.random.default_rng(0)
    gt = skeletons[1]
    true_len = np.array([np.linalg.norm(gt[c] - gt[p]) for p, c in BONES])
    for k in range(9):
        jt = gt + rng.normal(0, 0.005, gt.shape)
        if k == 4:
            jt = jt + np.array([0.0, 0.0, 0.5])  # a jump: bones count, height does not
        if k == 6:
            jt = jt[2] + 1.5 * (jt - jt[2])  # one bad frame does not move the medians
        tr.update(Pose(7, jt, np.full(15, 0.9)))
        if k == 1:
            assert tr.estimate(7) is None  # not enough history yet
    est = tr.estimates()[7]
    assert abs(est.height_m - (gt[:, 2].max() - gt[:, 2].min() + 0.25)) < 0.02
    np.testing.assert_allclose(est.bone_lengths_m, true_len, atol=0.015)
    assert 0.5 < est.confidence <= 1.0 and est.frames == 8  # the jump gives no height


def test_column_nanmedians_equal_numpy_bit_for_bit():
    import warnings

    from perception.pose.profile import column_nanmedians

    rng = np.random.default_rng(3)
    for t in range(300):
        n = int(rng.integers(1, 301))
        x = rng.normal(0.4, 0.1, (n, 14))
        if t % 3 == 0:
            x = np.round(x, 2)  # ties
        if t % 2 == 0:
            x[rng.random((n, 14)) < rng.random()] = np.nan
        if t % 5 == 0:
            x[:, int(rng.integers(14))] = np.nan  # a bone never seen
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            want = np.nanmedian(x, axis=0)
        np.testing.assert_array_equal(column_nanmedians(x), want)
    assert np.isnan(column_nanmedians(np.zeros((0, 14)))).all()
