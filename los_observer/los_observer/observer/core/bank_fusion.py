"""The fusion of a filter bank's estimates (a rule of ``fusion``) over runs that may fuse
different sensors (the health monitor's verdicts): runs grouped by their pattern of sensors,
each group fused at once; and the fused estimate's mode probabilities."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from los_observer.observer.core import linalg
from los_observer.observer.core.fusion import FusedBatch, fuse_batch

Array = NDArray[np.float64]


def fuse_filters(
    cross: Array,
    active: NDArray[np.intp],
    states: Array,
    covariances: Array,
    chosen: NDArray[np.bool_],
    rule: str,
) -> FusedBatch:
    """The fusion (``rule``) of each run's filters ``active`` where ``chosen`` (M, A), runs
    grouped by that pattern, from the combined ``states`` (M, N, d), ``covariances``
    (M, N, d, d) and the bank's ``cross`` (M, N, N, d, d): state (M, d), covariance
    (M, d, d), weights (M, N), failed (M,); NaN state and covariance for a run that chose
    none."""
    runs, n, d = states.shape[0], cross.shape[1], states.shape[-1]
    on = linalg.whole(active, n)
    patterns = list(linalg.patterns(chosen))
    if len(patterns) == 1 and patterns[0][0].all() and isinstance(on, slice):
        # every run fuses every filter (the usual step): the fusion's arrays as they are
        return fuse_batch(states, _blocks(covariances, cross, active, active), rule)
    state, cov = np.full((runs, d), np.nan), np.full((runs, d, d), np.nan)
    weights, failed = np.zeros((runs, n)), np.zeros(runs, dtype=bool)
    for pattern, members in patterns:
        picked = np.flatnonzero(pattern)
        if not len(picked):
            continue
        blocks = _blocks(covariances[members][:, on], cross[members], picked, active)
        fused = fuse_batch(states[members][:, active[picked]], blocks, rule)
        state[members], cov[members] = fused.state, fused.covariance
        failed[members] = fused.failed
        rows = weights[members]
        rows[:, active[picked]] = fused.weights
        weights[members] = rows
    return FusedBatch(state, cov, weights, failed)


def fused_modes(weights: Array, mu: Array) -> Array:
    """The mode probabilities (M, r) of a fusion: the filters' (M, A, r) by their weights."""
    # np.clip(weights, 0, None) and mode.sum(...) as the ufuncs they call
    mode = linalg.einsum("mi,mir->mr", np.maximum(weights, 0.0), mu)
    return mode / np.maximum(np.add.reduce(mode, axis=1, keepdims=True), 1e-300)


def _blocks(
    covariances: Array, cross: Array, chosen: NDArray[np.intp], index: NDArray[np.intp]
) -> Array:
    """The block matrix (M, S, S, d, d) of the filters ``chosen`` among ``index``: P_ii from
    ``covariances`` (M, len(index), d, d), P_ij from ``cross`` (M, N, N, d, d)."""
    sensors = linalg.whole(index[chosen], cross.shape[1])
    blocks = cross.copy() if isinstance(sensors, slice) else cross[:, sensors][:, :, sensors]
    for a, c in enumerate(chosen):
        blocks[:, a, a] = covariances[:, c]
    return blocks
