"""Kalman motion model of a player's box centre, batched over all tracks.

The model matrices come from filterpy (``Q_discrete_white_noise``); predict and update are the
equations of ``filterpy.kalman.KalmanFilter`` (Joseph-form covariance update) applied to every track at
once with numpy, so one frame costs a few small batched matrix products instead of a Python call per
track (the test checks it against filterpy's own filter, step by step).

Constant velocity (``cv``), state ``s = [x, y, z, vx, vy, vz]``::

    F = [[I, dt I], [0, I]],   H = [I 0],   Q = q * Q_dwn(dt) per axis,   R = r^2 I

Constant acceleration (``ca``) adds ``[ax, ay, az]`` with ``F = [[I, dt I, dt^2/2 I], [0, I, dt I], [0, 0, I]]``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from filterpy.common import Q_discrete_white_noise

from perception.errors import ConfigError
from perception.tracking import kernels

__all__ = ["KalmanModel"]


@dataclass
class KalmanModel:
    """Shared matrices of one motion model and batched predict / update."""

    F: np.ndarray  # (n, n) transition
    Q: np.ndarray  # (n, n) process noise
    H: np.ndarray  # (3, n) measurement: the box centre
    R: np.ndarray  # (3, 3) measurement noise
    P0: np.ndarray  # (n, n) covariance of a new track

    @property
    def dim(self) -> int:
        return int(self.F.shape[0])

    @staticmethod
    def build(motion: str, dt: float, process_noise: float, measurement_noise_m: float) -> KalmanModel:
        """Matrices for ``motion`` ("cv" or "ca") at time step ``dt`` seconds.

        Raises:
            ConfigError: for an unknown motion model or a non-positive dt.
        """
        if dt <= 0:
            raise ConfigError("tracking.dt", f"time step must be > 0, got {dt}")
        order = {"cv": 2, "ca": 3}.get(motion)
        if order is None:
            raise ConfigError("tracking.motion", f"'{motion}' is not one of cv, ca")
        n = 3 * order
        F = np.eye(n)
        for k in range(1, order):
            F += np.eye(n, k=3 * k) * dt ** k / np.prod(np.arange(1, k + 1))
        Q = Q_discrete_white_noise(dim=order, dt=dt, var=process_noise, block_size=3, order_by_dim=False)
        H = np.zeros((3, n))
        H[:, :3] = np.eye(3)
        R = np.eye(3) * measurement_noise_m ** 2
        P0 = np.eye(n)
        P0[:3, :3] *= measurement_noise_m ** 2
        P0[3:6, 3:6] *= 4.0 ** 2  # unknown velocity: a few m/s
        if order == 3:
            P0[6:, 6:] *= 3.0 ** 2
        return KalmanModel(F, np.asarray(Q, dtype=np.float64), H, R, P0)

    def initiate(self, centers: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """States (M, n) and covariances (M, n, n) of new tracks at ``centers`` (M, 3), at rest."""
        c = np.asarray(centers, dtype=np.float64).reshape(-1, 3)
        x = np.zeros((len(c), self.dim))
        x[:, :3] = c
        return x, np.broadcast_to(self.P0, (len(c), self.dim, self.dim)).copy()

    def predict(self, x: np.ndarray, P: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """One step ahead for every track: ``x = F x``, ``P = F P F^T + Q``."""
        return x @ self.F.T, self.F @ P @ self.F.T + self.Q

    def update(self, x: np.ndarray, P: np.ndarray, z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Correct tracks (M, n), (M, n, n) with measured centres (M, 3) (Joseph form, as filterpy; the
        measurement matrix is the ``H = [I 0]`` that ``build`` makes)."""
        if len(x) == 0:
            return x, P
        if kernels.HAVE_NUMBA:  # the same equations compiled (perception.tracking.kernels)
            return kernels.kalman_update(x, P, z, self.R)
        R = self.R
        # H = [I 0] picks the centre: the products with H are column / row selections (bit-identical)
        y = z - x[:, :3]
        PHt = P[:, :, :3]  # (M, n, 3)
        S = PHt[:, :3, :] + R  # (M, 3, 3)
        K = PHt @ np.linalg.inv(S)  # (M, n, 3)
        x = x + (K @ y[:, :, None])[:, :, 0]
        IKH = np.tile(np.eye(self.dim), (len(x), 1, 1))
        IKH[:, :, :3] -= K
        P = IKH @ P @ IKH.transpose(0, 2, 1) + K @ R @ K.transpose(0, 2, 1)
        return x, P
