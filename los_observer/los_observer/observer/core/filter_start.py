"""The start of a tracker's local filters: each from its sensor's first detection (one-point
start), with the cross-covariances of filters started together; and the restart of a filter
the health monitor takes back.

Filters started at the same step share the velocity prior (0 +- v0) (and the turn-rate
prior), so their velocity errors are the same random variable: P_ij = diag(0, v0^2, 0,
v0^2). The position errors come from independent sensor noise and are uncorrelated. A
filter started later than others gets P_ij = 0 with them (an approximation).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from los_interfaces_py.measurement import STATE_DIM, VX, VY
from los_observer.observer.core.ct import OMEGA
from los_observer.observer.core.filter_bank import FilterBank
from los_observer.observer.core.imm import ModelSet
from los_observer.observer.core.sensor_set import SensorSet

Array = NDArray[np.float64]


def start_filters(
    bank: FilterBank,
    sensors: SensorSet,
    models: ModelSet,
    velocity_std: float,
    z: Array,
    reported: NDArray[np.bool_],
) -> None:
    """Start the filters of sensors reporting for the first time."""
    if bank.started.all():  # the usual step: every filter runs
        return
    starting = np.flatnonzero(reported & ~bank.started)
    if not len(starting):
        return
    r = models.r
    for i in starting:
        state, cov = sensors.one_point_start(z, int(i), velocity_std, models)
        bank.x[:, i] = state[:, None, :]
        bank.p[:, i] = cov[:, None, :, :]
        bank.mu[:, i] = np.asarray(models.initial, dtype=float)[:r]
    shared_prior = np.zeros((models.dim,) * 2)
    shared_prior[VX, VX] = shared_prior[VY, VY] = velocity_std**2
    if models.dim > STATE_DIM:
        shared_prior[OMEGA, OMEGA] = models.initial_turn_rate_std**2
    for i in starting:
        for j in range(bank.n):
            if j != i:
                value = shared_prior if j in starting else 0.0
                bank.cross[:, i, j] = value
                bank.cross[:, j, i] = value
    bank.started[starting] = True


def restart_filter(
    bank: FilterBank,
    sensors: SensorSet,
    models: ModelSet,
    velocity_std: float,
    i: int,
    z: Array,
    runs: NDArray[np.bool_],
) -> None:
    """Start filter i again from its measurement in ``runs`` (M,): after it was left out, its
    prediction has drifted for as long; its errors are then independent of the others'
    (P_ij = 0)."""
    state, cov = sensors.one_point_start(z, int(i), velocity_std, models)
    bank.x[runs, i] = state[runs, None, :]
    bank.p[runs, i] = cov[runs, None, :, :]
    bank.mu[runs, i] = np.asarray(models.initial, dtype=float)[: models.r]
    bank.cross[runs, i] = 0.0
    bank.cross[runs, :, i] = 0.0
    bank.factors[runs, i] = np.eye(models.dim)
