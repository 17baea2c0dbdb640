"""n-step-ahead Kalman predictor, paper equations (40)-(41):

    X(k+n|k) = F^n X(k|k)
    P(k+n|k) = F^n P(k|k) (F^n)^T + sum_{j=0}^{n-1} F^j G Q G^T (F^j)^T

over any leading axes (runs): states (..., 4), covariances (..., 4, 4). ``n_step_matrices``
gives F^n and the accumulated noise, ``apply_n_step`` applies them.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray


def n_step_matrices(
    transition: ArrayLike, process_noise: ArrayLike, n: int
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """F^n and sum_{j=0}^{n-1} F^j G Q G^T (F^j)^T of (40)-(41): constant for a fixed T_s."""
    if n < 0:
        raise ValueError(f"prediction horizon n must be >= 0, got {n}")
    transition = np.asarray(transition, dtype=float)
    process_noise = np.asarray(process_noise, dtype=float)
    f_n = np.linalg.matrix_power(transition, n)
    accumulated = np.zeros(transition.shape)
    f_j = np.eye(transition.shape[0])
    for _ in range(n):
        accumulated += f_j @ process_noise @ f_j.T
        f_j = transition @ f_j
    return f_n, accumulated


def apply_n_step(
    state: ArrayLike,
    covariance: ArrayLike,
    f_n: NDArray[np.float64],
    accumulated: NDArray[np.float64],
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """(40)-(41) with the matrices of ``n_step_matrices``."""
    state = np.asarray(state, dtype=float)
    covariance = np.asarray(covariance, dtype=float)
    return state @ f_n.T, f_n @ covariance @ f_n.T + accumulated
