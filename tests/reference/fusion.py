"""Reference: the scalar-weighted fusion (34)-(37) of one run (FusedEstimate, FusionError shared)."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from los_observer.observer.core.fusion import FusedEstimate, FusionError


def propagate_cross_covariance(
    cross_covariance: ArrayLike,
    transition: ArrayLike,
    process_noise: ArrayLike,
    update_i: ArrayLike,
    update_j: ArrayLike,
) -> NDArray[np.float64]:
    """Equation (34): P_ij(k|k) from P_ij(k-1|k-1).

    ``update_i`` is I - K_i H_i of filter i at this step (the identity when sensor i had no
    measurement). For i == j this is not P_ii: the local filter's own covariance also
    carries K_i R_i K_i^T, which has no counterpart between independent sensors.
    """
    transition = np.asarray(transition, dtype=float)
    predicted = transition @ np.asarray(cross_covariance, dtype=float) @ transition.T + np.asarray(
        process_noise
    )
    return np.asarray(update_i) @ predicted @ np.asarray(update_j).T


def trace_matrix(covariance_blocks: ArrayLike) -> NDArray[np.float64]:
    """Sigma_ij = tr P_ij from an (N, N, n, n) array of covariance blocks."""
    blocks = np.asarray(covariance_blocks, dtype=float)
    return np.trace(blocks, axis1=2, axis2=3)


def scalar_weights(sigma: ArrayLike) -> NDArray[np.float64]:
    """lambda = Sigma^-1 e / (e^T Sigma^-1 e) for the N x N trace matrix Sigma."""
    sigma = np.asarray(sigma, dtype=float)
    if sigma.ndim != 2 or sigma.shape[0] != sigma.shape[1] or not np.all(np.isfinite(sigma)):
        raise FusionError(f"trace matrix must be a finite square matrix, got {sigma!r}")
    ones = np.ones(sigma.shape[0])
    try:
        solved = np.linalg.solve(sigma, ones)
    except np.linalg.LinAlgError:
        # Singular Sigma (e.g. two identical, fully correlated estimates): the minimum-norm
        # solution still minimises lambda^T Sigma lambda subject to sum(lambda) = 1.
        solved = np.linalg.pinv(sigma) @ ones
    denominator = ones @ solved
    if not np.isfinite(denominator) or abs(denominator) < np.finfo(float).tiny:
        raise FusionError(f"trace matrix gives no weights: e^T Sigma^-1 e = {denominator!r}")
    return solved / denominator


def fuse(states: ArrayLike, covariance_blocks: ArrayLike) -> FusedEstimate:
    """Equations (35)-(37) for N local estimates.

    ``states``: (N, n) local estimates X_i; ``covariance_blocks``: (N, N, n, n) with
    block [i, j] = P_ij (P_ii the local covariances, P_ji = P_ij^T).
    """
    states = np.asarray(states, dtype=float)
    blocks = np.asarray(covariance_blocks, dtype=float)
    if not (np.all(np.isfinite(states)) and np.all(np.isfinite(blocks))):
        raise FusionError("local estimates or covariances are not finite")
    weights = scalar_weights(trace_matrix(blocks))
    fused_state = weights @ states
    fused_covariance = np.einsum("i,j,ijab->ab", weights, weights, blocks)
    return FusedEstimate(fused_state, 0.5 * (fused_covariance + fused_covariance.T), weights)
