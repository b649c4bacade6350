import numpy as np
import pytest
from filterpy.kalman import KalmanFilter

from perception.errors import ConfigError
from perception.tracking.kalman import KalmanModel


@pytest.mark.parametrize("motion", ["cv", "ca"])
def test_batched_equals_filterpy(motion):
    m = KalmanModel.build(motion, 0.1, 6.0, 0.08)
    rng = np.random.default_rng(1)
    starts = rng.normal(size=(3, 3))
    x, P = m.initiate(starts)
    refs = []
    for i in range(3):
        kf = KalmanFilter(dim_x=m.dim, dim_z=3)
        kf.F, kf.Q, kf.H, kf.R = m.F.copy(), m.Q.copy(), m.H.copy(), m.R.copy()
        kf.x = x[i].reshape(-1, 1).copy()
        kf.P = P[i].copy()
        refs.append(kf)
    for step in range(15):
        x, P = m.predict(x, P)
        z = starts + 0.3 * step + rng.normal(0, 0.05, (3, 3))
        x, P = m.update(x, P, z)
        for i, kf in enumerate(refs):
            kf.predict()
            kf.update(z[i])
            assert np.allclose(kf.x.ravel(), x[i], atol=1e-9)
            assert np.allclose(kf.P, P[i], atol=1e-9)
    # a constant-velocity walk is learnt: the velocity estimate approaches 3 m/s per axis
    assert np.allclose(x[:, 3:6], 3.0, atol=0.6)


def test_bad_model():
    with pytest.raises(ConfigError, match="motion"):
        KalmanModel.build("jerk", 0.1, 1.0, 0.1)
    with pytest.raises(ConfigError, match="dt"):
        KalmanModel.build("cv", 0.0, 1.0, 0.1)
