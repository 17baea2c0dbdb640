"""Reference: the n-step predictor (40)-(41) of one run."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray


def predict_n_steps(
    state: ArrayLike,
    covariance: ArrayLike,
    transition: ArrayLike,
    process_noise: ArrayLike,
    n: int,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """(X(k+n|k), P(k+n|k)) from (X(k|k), P(k|k)), F and G Q G^T; n = 0 returns the input."""
    if n < 0:
        raise ValueError(f"prediction horizon n must be >= 0, got {n}")
    state = np.asarray(state, dtype=float)
    covariance = np.asarray(covariance, dtype=float)
    transition = np.asarray(transition, dtype=float)
    process_noise = np.asarray(process_noise, dtype=float)
    f_n = np.linalg.matrix_power(transition, n)
    accumulated = np.zeros_like(covariance)
    f_j = np.eye(transition.shape[0])
    for _ in range(n):
        accumulated += f_j @ process_noise @ f_j.T
        f_j = transition @ f_j
    return f_n @ state, f_n @ covariance @ f_n.T + accumulated
