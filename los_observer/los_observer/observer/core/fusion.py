"""Optimal information fusion of N local estimates (Sun & Deng 2004), paper equations
(34)-(37), over a leading runs axis: the paper's scalar-weighted rule and the two others of
Sun & Deng, the diagonal-matrix-weighted and the matrix-weighted rule (``FUSION_RULES``).

Cross-covariance of the estimation errors of local filters i and j (34):
    P_ij(k|k) = [I - K_i H_i] [F P_ij(k-1|k-1) F^T + G Q G^T] [I - K_j H_j]^T
Weights in the linear-minimum-variance sense, for N sensors:
    lambda = Sigma^-1 e / (e^T Sigma^-1 e),  Sigma_ij = tr P_ij,  e = [1, ..., 1]^T
which for N = 2 is (35). Fused estimate (36) and covariance (37):
    X_0 = sum_i lambda_i X_i,  P_0 = sum_ij lambda_i lambda_j P_ij
Diagonal-matrix-weighted: the scalar rule on each state component s on its own
(Sigma^(s)_ij = P_ij(s, s)), A_i = diag(a_i^(1), ..., a_i^(n)), P_0 = sum_ij A_i P_ij A_j^T.
Matrix-weighted, with Sigma = [P_ij] (nN x nN) and e = [I_n, ..., I_n]^T:
    [A_1, ..., A_N] = (e^T Sigma^-1 e)^-1 e^T Sigma^-1,  X_0 = sum_i A_i X_i,
    P_0 = (e^T Sigma^-1 e)^-1
Each rule is linear minimum variance within its class of weights: tr P_0 of the matrix rule
is at most that of the other two, and its P_0 <= P_ii in the Loewner order.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from los_interfaces_py.scenario import FUSION_RULES
from los_observer.observer.core import linalg


class FusionError(ValueError):
    """The local covariances cannot be fused (not finite, or Sigma has no usable inverse)."""


#: Sigma's eigenvalues at or below this fraction of its largest count as zero. Local filters
#: started together share their velocity (and turn-rate) prior, so until their own
#: measurements tell them apart their errors there are identical and Sigma is singular up to
#: round-off; solving it as if regular returns weights of 1e10 and a P_0 that is not positive.
RCOND = 1e-10
_TINY = np.finfo(float).tiny


def where_runs(keep: NDArray[np.bool_], values: NDArray, fill: float) -> NDArray:
    """``np.where(keep, values, fill)`` with ``keep`` (M,) over the leading runs axis of
    ``values``; ``values`` itself (not a copy: read it only) when every run is kept."""
    if keep.all():
        return values
    return np.where(keep.reshape(keep.shape + (1,) * (values.ndim - 1)), values, fill)


def lmv_solve(sigma: NDArray[np.float64], rhs: NDArray[np.float64]) -> NDArray[np.float64]:
    """Sigma^-1 rhs for symmetric (M, K, K) and rhs (K, c), the runs whose Sigma is well
    conditioned by ``np.linalg.solve``; the others by the pseudo-inverse of Sigma's positive
    part (eigenvalues at or below RCOND x the largest, and negative ones, which only an
    approximate cross-covariance gives, dropped). That is the linear-minimum-variance solution
    of Sun & Deng when e lies in Sigma's range (the estimates agree exactly where Sigma is
    singular, so any weighting of them there is as good). Each run is solved on its own."""
    runs = sigma.shape[0]
    eig, vec = linalg.eigh(0.5 * (sigma + sigma.mT))
    # the reductions of ndarray.max and .all, without their Python wrappers
    cutoff = RCOND * np.maximum.reduce(np.abs(eig), axis=-1, keepdims=True)
    well = np.logical_and.reduce(eig > cutoff, axis=-1)
    if well.all():  # the usual case: every run solved at once
        return linalg.solve(sigma, linalg.repeated(rhs, (runs,)))
    out = np.full((runs,) + rhs.shape, np.nan)
    if well.any():
        out[well] = linalg.solve(sigma[well], linalg.repeated(rhs, (int(well.sum()),)))
    poor = ~well
    if poor.any():
        inverse = np.where(
            eig[poor] > cutoff[poor], 1.0 / np.where(eig[poor] > 0, eig[poor], 1.0), 0.0
        )
        v = vec[poor]
        out[poor] = v @ (inverse[..., None] * (np.swapaxes(v, -1, -2) @ rhs))
    return out


def propagate_cross_covariance(
    cross_covariance: NDArray[np.float64],
    transition_i: NDArray[np.float64],
    transition_j: NDArray[np.float64],
    shared_noise: NDArray[np.float64],
    update_i: NDArray[np.float64],
    update_j: NDArray[np.float64],
) -> NDArray[np.float64]:
    """Equation (34): P_ij(k|k) = L_i [F_i P_ij(k-1|k-1) F_j^T + Q_ij] L_j^T, over any leading
    axes (runs); arrays only. The tracker's: F_i, F_j and L_i = I - K_i H_i (the identity when
    sensor i had no measurement) each filter's mode-weighted one, Q_ij the process noise the
    two share (with one model F_i = F_j = F and Q_ij = G Q G^T: the paper's (34)).

    For i == j this is not P_ii: the local filter's own covariance also carries
    K_i R_i K_i^T, which has no counterpart between independent sensors.
    """
    predicted = transition_i @ cross_covariance @ transition_j.mT + shared_noise
    return update_i @ predicted @ update_j.mT


def trace_matrix(covariance_blocks: ArrayLike) -> NDArray[np.float64]:
    """Sigma_ij = tr P_ij (..., N, N) from (..., N, N, n, n) covariance blocks."""
    blocks = np.asarray(covariance_blocks, dtype=float)
    return blocks.trace(axis1=-2, axis2=-1)


def scalar_weights_batch(sigma: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.bool_]]:
    """lambda = Sigma^-1 e / (e^T Sigma^-1 e) for trace matrices (M, N, N): (weights (M, N),
    usable (M,)). A singular Sigma (two identical, fully correlated estimates) takes the
    minimum-norm solution, which still minimises lambda^T Sigma lambda subject to
    sum(lambda) = 1; a run whose Sigma is not finite or gives no weights is not usable."""
    sigma = np.asarray(sigma, dtype=float)
    runs, n = sigma.shape[0], sigma.shape[-1]
    finite = np.logical_and.reduce(np.isfinite(sigma), axis=(1, 2))  # .all(axis=(1, 2))
    e = linalg.ones_column(n)
    if finite.all():
        solved = lmv_solve(sigma, e)[..., 0]
    else:
        solved = np.full((runs, n), np.nan)
        if finite.any():
            solved[finite] = lmv_solve(sigma[finite], e)[..., 0]
    denominator = np.add.reduce(solved, axis=1)  # solved.sum(axis=1)
    usable = finite & np.isfinite(denominator) & (np.abs(denominator) >= _TINY)
    with np.errstate(invalid="ignore", divide="ignore"):
        weights = solved / denominator[:, None]
    return where_runs(usable, weights, np.nan), usable


@dataclass(frozen=True)
class FusedEstimate:
    """A fused estimate as a track step holds it (``TrackStep.fused``): (M, ...) for M runs,
    without the runs axis in one run's view."""

    state: NDArray[np.float64]  # X_0, (M, n)
    covariance: NDArray[np.float64]  # P_0, (M, n, n)
    weights: NDArray[np.float64]  # lambda, (M, N)


@dataclass(frozen=True)
class FusedBatch:
    """The fusion of M runs; a run whose local estimates could not be fused (``failed``) takes
    the local estimate of least tr P_ii (its weight 1)."""

    state: NDArray[np.float64]  # (M, n)
    covariance: NDArray[np.float64]  # (M, n, n)
    weights: NDArray[
        np.float64
    ]  # (M, N): lambda_i, or tr(A_i) / n of a matrix rule (they sum to 1)
    failed: NDArray[np.bool_]  # (M,)


def _finite_runs(states: NDArray[np.float64], blocks: NDArray[np.float64]) -> NDArray[np.bool_]:
    return np.logical_and.reduce(np.isfinite(states), axis=(1, 2)) & np.logical_and.reduce(
        np.isfinite(blocks), axis=(1, 2, 3, 4)
    )


def scalar_rule(states: NDArray[np.float64], blocks: NDArray[np.float64]) -> FusedBatch:
    """(35)-(37): one weight per sensor from Sigma_ij = tr P_ij."""
    finite = _finite_runs(states, blocks)
    safe = where_runs(finite, blocks, 0.0)
    weights, usable = scalar_weights_batch(where_runs(finite, trace_matrix(safe), np.nan))
    usable &= finite
    w = where_runs(usable, weights, 0.0)
    fused_state = linalg.einsum("ma,mab->mb", w, where_runs(finite, states, 0.0))
    cov = linalg.einsum("mi,mj,mijab->mab", w, w, safe)
    return FusedBatch(fused_state, 0.5 * (cov + cov.mT), weights, ~usable)


def diagonal_rule(states: NDArray[np.float64], blocks: NDArray[np.float64]) -> FusedBatch:
    """The scalar rule per state component: A_i = diag(a_i^(s)), P_0 = sum_ij A_i P_ij A_j^T."""
    runs, n_est, dim = states.shape
    finite = _finite_runs(states, blocks)
    safe = np.where(finite[:, None, None, None, None], blocks, 0.0)
    per_component = np.diagonal(safe, axis1=-2, axis2=-1)  # (M, N, N, n): P_ij(s, s)
    sigma = np.moveaxis(per_component, -1, 1).reshape(runs * dim, n_est, n_est)
    a, usable = scalar_weights_batch(
        np.where(np.repeat(finite, dim)[:, None, None], sigma, np.nan)
    )
    a = a.reshape(runs, dim, n_est)  # a[m, s, i] = a_i^(s)
    usable = finite & np.all(usable.reshape(runs, dim), axis=1)
    w = np.where(usable[:, None, None], a, 0.0)
    fused_state = np.einsum("msi,mis->ms", w, np.where(finite[:, None, None], states, 0.0))
    cov = np.einsum("mai,mijab,mbj->mab", w, safe, w)
    weights = np.where(usable[:, None], np.mean(w, axis=1), np.nan)
    return FusedBatch(fused_state, 0.5 * (cov + np.swapaxes(cov, -1, -2)), weights, ~usable)


def matrix_rule(states: NDArray[np.float64], blocks: NDArray[np.float64]) -> FusedBatch:
    """[A_1 .. A_N] = (e^T Sigma^-1 e)^-1 e^T Sigma^-1 with Sigma the block matrix [P_ij]."""
    runs, n_est, dim = states.shape
    finite = _finite_runs(states, blocks)
    safe = np.where(finite[:, None, None, None, None], blocks, 0.0)
    big = safe.transpose(0, 1, 3, 2, 4).reshape(runs, n_est * dim, n_est * dim)
    e = np.tile(np.eye(dim), (n_est, 1))  # (nN, n)
    sigma_inv_e = np.full((runs, n_est * dim, dim), np.nan)
    if finite.any():
        sigma_inv_e[finite] = lmv_solve(big[finite], e)
    information = np.einsum("ka,mkb->mab", e, sigma_inv_e)  # e^T Sigma^-1 e
    usable = finite & np.all(np.isfinite(information), axis=(1, 2))
    info_eig = np.linalg.eigvalsh(np.where(usable[:, None, None], information, np.eye(dim)))
    usable &= info_eig[:, 0] > RCOND * np.abs(info_eig[:, -1])  # P_0 finite and positive
    cov = np.linalg.inv(np.where(usable[:, None, None], information, np.eye(dim)))
    gains = cov @ np.swapaxes(
        np.where(usable[:, None, None], sigma_inv_e, 0.0), -1, -2
    )  # (M, n, nN)
    fused_state = (
        gains @ np.where(finite[:, None, None], states, 0.0).reshape(runs, -1)[..., None]
    )[..., 0]
    weights = np.trace(gains.reshape(runs, dim, n_est, dim), axis1=1, axis2=3) / dim
    return FusedBatch(
        fused_state,
        0.5 * (cov + np.swapaxes(cov, -1, -2)),
        np.where(usable[:, None], weights, np.nan),
        ~usable,
    )


def intersection_rule(states: NDArray[np.float64], blocks: NDArray[np.float64]) -> FusedBatch:
    """Covariance intersection (Julier & Uhlmann 1997) with the fast weights omega_i ~ 1 /
    tr P_ii (Niehsen 2002): P_0^-1 = sum_i omega_i P_ii^-1, X_0 = P_0 sum_i omega_i P_ii^-1 X_i.
    It ignores the cross-covariances and is consistent whatever they are: the sensor health
    monitor's reference (the fusion of the other sensors) uses it, since a reference more
    confident than its errors would leave healthy sensors out. Not one of FUSION_RULES."""
    runs, n_est, dim = states.shape
    finite = _finite_runs(states, blocks)
    own = np.diagonal(np.where(finite[:, None, None, None, None], blocks, 0.0), axis1=1, axis2=2)
    own = np.moveaxis(own, -1, 1)  # (M, N, n, n): P_ii
    own = np.where(finite[:, None, None, None], own, np.eye(dim))
    inverse_trace = 1.0 / np.trace(own, axis1=-2, axis2=-1)
    omega = inverse_trace / inverse_trace.sum(axis=1, keepdims=True)
    information_i = np.linalg.inv(own)  # (M, N, n, n)
    information = np.einsum("mi,miab->mab", omega, information_i)
    usable = finite & np.all(np.isfinite(information), axis=(1, 2))
    cov = np.linalg.inv(np.where(usable[:, None, None], information, np.eye(dim)))
    projected = np.einsum(
        "mi,miab,mib->ma", omega, information_i, np.where(finite[:, None, None], states, 0.0)
    )
    fused_state = np.einsum("mab,mb->ma", cov, projected)
    return FusedBatch(
        fused_state,
        0.5 * (cov + np.swapaxes(cov, -1, -2)),
        np.where(usable[:, None], omega, np.nan),
        ~usable,
    )


_RULES = {
    "scalar": scalar_rule,
    "diagonal": diagonal_rule,
    "matrix": matrix_rule,
    "intersection": intersection_rule,
}


def fuse_batch(
    states: ArrayLike, covariance_blocks: ArrayLike, rule: str = "scalar"
) -> FusedBatch:
    """Fuse M runs of N local estimates with ``rule`` (one of FUSION_RULES): ``states``
    (M, N, n) and ``covariance_blocks`` (M, N, N, n, n) with block [i, j] = P_ij (P_ii the
    local covariances, P_ji = P_ij^T). A run that cannot be fused takes the local estimate of
    least tr P_ii (``failed``)."""
    if rule not in _RULES:
        raise ValueError(f"fusion rule must be one of {', '.join(FUSION_RULES)}, got {rule!r}")
    states = np.asarray(states, dtype=float)
    blocks = np.asarray(covariance_blocks, dtype=float)
    if states.shape[1] == 1:
        return _one_estimate(states, blocks)
    fused = _RULES[rule](states, blocks)
    if fused.failed.any():
        _fall_back_to_best_local(fused, states, blocks)
    return fused


def _one_estimate(states: NDArray[np.float64], blocks: NDArray[np.float64]) -> FusedBatch:
    """The fusion of one estimate by any rule: the estimate itself, weight 1 (what each rule
    gives, without its linear algebra: the health monitor's reference of two sensors fuses
    one)."""
    cov = blocks[:, 0, 0]
    return FusedBatch(
        states[:, 0].copy(),
        0.5 * (cov + cov.mT),
        np.ones(states.shape[:2]),
        ~_finite_runs(states, blocks),
    )


def _fall_back_to_best_local(
    fused: FusedBatch, states: NDArray[np.float64], blocks: NDArray[np.float64]
) -> None:
    local_traces = np.trace(
        np.diagonal(blocks, axis1=1, axis2=2).transpose(0, 3, 1, 2), axis1=-2, axis2=-1
    )
    best = np.argmin(np.where(np.isfinite(local_traces), local_traces, np.inf), axis=1)
    for m in np.flatnonzero(fused.failed):
        fused.state[m], fused.covariance[m] = states[m, best[m]], blocks[m, best[m], best[m]]
        fused.weights[m] = 0.0
        fused.weights[m, best[m]] = 1.0
