"""Nearly-constant-velocity model, paper equation (29), state X = [x, vx, y, vy]:

X(k+1) = F X(k) + G w(k),  w ~ N(0, Q),  Q = q^2 I_2 (white acceleration, std q in m/s^2)
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray


def transition_matrix(dt: float) -> NDArray[np.float64]:
    """F(dt) = [[1, dt, 0, 0], [0, 1, 0, 0], [0, 0, 1, dt], [0, 0, 0, 1]]."""
    return np.array(
        [[1.0, dt, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 1.0, dt], [0.0, 0.0, 0.0, 1.0]]
    )


def noise_gain(dt: float) -> NDArray[np.float64]:
    """G(dt) = [[dt^2/2, 0], [dt, 0], [0, dt^2/2], [0, dt]]."""
    return np.array([[0.5 * dt**2, 0.0], [dt, 0.0], [0.0, 0.5 * dt**2], [0.0, dt]])


def process_noise(dt: float, accel_std: float) -> NDArray[np.float64]:
    """G Q G^T with Q = accel_std^2 I_2: the state process-noise covariance (4x4, rank 2)."""
    gain = noise_gain(dt)
    return accel_std**2 * gain @ gain.T
