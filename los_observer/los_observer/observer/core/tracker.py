"""Tracking one object (target or robot) with N sensors, for M runs at once (the node runs
one): N local EKFs (30)-(33), the cross-covariance of every pair (34), the fusion (the
paper's scalar rule (35)-(37) or another of ``fusion.FUSION_RULES``) and, as the reference, a centralised EKF over the stacked measurements.

Time enters as an argument of ``step``; a step runs the time update of every started
filter, the measurement update of each sensor that reported (a measurement that fails the
chi-square gate leaves its filter as predicted), and the fusion. Which sensors reported is
the same in every run; the measurements differ.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Mapping, Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from los_interfaces_py.measurement import STATE_DIM, VX, VY
from los_observer.observer.core import ekf
from los_observer.observer.core.centralised import CentralisedEKF
from los_observer.observer.core.config import SensorModel
from los_observer.observer.core.fusion import FusedEstimate, fuse_batch, propagate_cross_covariance
from los_observer.observer.core.ncv import process_noise, transition_matrix

Array = NDArray[np.float64]


@dataclass(frozen=True)
class TrackEstimate:
    """Everything one tracker step produced for one run."""
    t: float
    fused: FusedEstimate
    local_states: Array                     # (N, 4); NaN rows for filters not yet started
    local_covariances: Array                # (N, 4, 4)
    reported: NDArray[np.bool_]             # (N,) which sensors updated at this step
    centralised_state: Array | None
    centralised_covariance: Array | None
    fusion_fallback: bool                   # fusion failed; the best local estimate was used


@dataclass(frozen=True)
class TrackStep:
    """Everything one tracker step produced, for M runs."""
    t: float
    fused_state: Array                      # (M, 4)
    fused_covariance: Array                 # (M, 4, 4)
    weights: Array                          # (M, N)
    fallback: NDArray[np.bool_]             # (M,)
    local_states: Array                     # (M, N, 4); NaN for filters not yet started
    local_covariances: Array                # (M, N, 4, 4)
    reported: NDArray[np.bool_]             # (N,)
    centralised_state: Array | None         # (M, 4), None without a started centralised EKF
    centralised_covariance: Array | None

    def run(self, m: int) -> TrackEstimate:
        central = self.centralised_state
        return TrackEstimate(self.t, FusedEstimate(self.fused_state[m], self.fused_covariance[m], self.weights[m]),
                             self.local_states[m], self.local_covariances[m], self.reported,
                             None if central is None else central[m],
                             None if self.centralised_covariance is None else self.centralised_covariance[m],
                             bool(self.fallback[m]))


class FusionTracker:
    """N local EKFs + cross-covariances + fusion for one tracked object, over M runs."""

    def __init__(self, sensors: Sequence[SensorModel], accel_std: float, initial_velocity_std: float,
                 with_centralised: bool = True, innovation_gate: float = 0.0, runs: int = 1,
                 fusion_rule: str = "scalar") -> None:
        if not sensors:
            raise ValueError("a tracker needs at least one sensor")
        self.sensors = list(sensors)
        n = len(self.sensors)
        self.positions = np.array([s.position for s in self.sensors], dtype=float)          # (N, 2)
        self.sigmas = np.array([[s.sigma_range, s.sigma_bearing] for s in self.sensors])  # (N, 2)
        self.noise = np.stack([np.diag(s**2) for s in self.sigmas])                       # (N, 2, 2)
        self.accel_std, self.initial_velocity_std = float(accel_std), float(initial_velocity_std)
        self.gate = float(innovation_gate)
        self.fusion_rule = fusion_rule
        self.x = np.full((runs, n, STATE_DIM), np.nan)
        self.p = np.full((runs, n, STATE_DIM, STATE_DIM), np.nan)
        self.cross = np.zeros((runs, n, n, STATE_DIM, STATE_DIM))  # P_ij for i != j
        self.factors = np.broadcast_to(np.eye(STATE_DIM), (runs, n, STATE_DIM, STATE_DIM)).copy()  # I - K_i H_i
        self.started = np.zeros(n, dtype=bool)
        self.centralised = (CentralisedEKF(self.positions, self.sigmas, accel_std, runs, innovation_gate)
                            if with_centralised else None)
        self.last_time: float | None = None
        self.local_gated = np.zeros(runs, dtype=np.int64)
        self.fusion_failures = np.zeros(runs, dtype=np.int64)

    @property
    def n_sensors(self) -> int:
        return len(self.sensors)

    @property
    def initialised(self) -> bool:
        return bool(self.started.any())

    @property
    def gated(self) -> NDArray[np.int64]:
        """Measurements the local filters rejected at the chi-square gate so far, per run."""
        return self.local_gated

    def step_one(self, t: float, measurements: Mapping[int, ArrayLike]) -> TrackEstimate | None:
        """One run's step from {sensor index: [range, bearing]}: ``step`` with M = 1."""
        z, reported = measurement_arrays(measurements, self.n_sensors)
        estimate = self.step(t, z, reported)
        return None if estimate is None else estimate.run(0)

    def step(self, t: float, z: Array, reported: NDArray[np.bool_]) -> TrackStep | None:
        """Advance to time t [s] with detections z (M, N, 2) [range, bearing] (rows of sensors
        that did not report are ignored). Returns None until a first measurement has started
        the track."""
        reported = np.asarray(reported, dtype=bool)
        if self.last_time is not None:
            dt = float(t) - self.last_time
            if dt < 0.0:
                raise ValueError(f"tracker time went backwards: {self.last_time} -> {t}")
            self._local_updates(dt, z, reported)
        self._start_filters(z, reported)
        self._centralised_step(t, z, reported)
        if not self.initialised:
            return None
        self.last_time = float(t)
        return self._estimate(float(t), reported)

    def _local_updates(self, dt: float, z: Array, reported: NDArray[np.bool_]) -> None:
        """Time update of every started filter, measurement update of each that reported, and
        the cross-covariances (34) of every started pair."""
        f, q = transition_matrix(dt), process_noise(dt, self.accel_std)
        runs = z.shape[0]
        active = np.flatnonzero(self.started)
        self.x[:, active], self.p[:, active] = ekf.predict(self.x[:, active], self.p[:, active], f, q)
        factors = np.broadcast_to(np.eye(STATE_DIM), (runs, self.n_sensors, STATE_DIM, STATE_DIM)).copy()
        updated = np.flatnonzero(self.started & reported)
        if len(updated):
            x, p, zu = self.x[:, updated], self.p[:, updated], z[:, updated]
            x_new, p_new, f_new = ekf.update(x, p, zu, self.positions[updated][:, None, :], self.noise[updated])
            if self.gate > 0.0:
                distance = ekf.innovation_distance(x, p, zu, self.positions[updated], self.noise[updated])
                accept = distance <= self.gate
                self.local_gated += np.sum(~accept, axis=1)
                x_new = np.where(accept[..., None], x_new, x)
                p_new = np.where(accept[..., None, None], p_new, p)
                f_new = np.where(accept[..., None, None], f_new, factors[:, updated])
            self.x[:, updated], self.p[:, updated], factors[:, updated] = x_new, p_new, f_new
        for a, i in enumerate(active):
            for j in active[a + 1:]:
                self.cross[:, i, j] = propagate_cross_covariance(self.cross[:, i, j], f, q, factors[:, i],
                                                                 factors[:, j])
                self.cross[:, j, i] = np.swapaxes(self.cross[:, i, j], -1, -2)
        self.factors = factors

    def _start_filters(self, z: Array, reported: NDArray[np.bool_]) -> None:
        """Start the filters of sensors reporting for the first time.

        Filters started at the same step share the velocity prior (0 +- v0), so their
        velocity errors are the same random variable: P_ij = diag(0, v0^2, 0, v0^2). The
        position errors come from independent sensor noise and are uncorrelated. A filter
        started later than others gets P_ij = 0 with them (an approximation).
        """
        starting = np.flatnonzero(reported & ~self.started)
        for i in starting:
            self.x[:, i], self.p[:, i] = ekf.one_point_start(z[:, i], self.positions[i], *self.sigmas[i],
                                                             self.initial_velocity_std)
        shared_prior = np.zeros((STATE_DIM, STATE_DIM))
        shared_prior[VX, VX] = shared_prior[VY, VY] = self.initial_velocity_std**2
        for i in starting:
            for j in range(self.n_sensors):
                if j != i:
                    value = shared_prior if j in starting else 0.0
                    self.cross[:, i, j] = value
                    self.cross[:, j, i] = value
        self.started[starting] = True

    def _centralised_step(self, t: float, z: Array, reported: NDArray[np.bool_]) -> None:
        central = self.centralised
        if central is None:
            return
        if not central.initialised and reported.any():
            central.start(z, reported, self.initial_velocity_std)
        elif central.initialised and self.last_time is not None:
            central.predict(float(t) - self.last_time)
            central.update(z, reported)

    def _estimate(self, t: float, reported: NDArray[np.bool_]) -> TrackStep:
        active = np.flatnonzero(self.started)
        blocks = self.cross[:, active][:, :, active].copy()
        for a, i in enumerate(active):
            blocks[:, a, a] = self.p[:, i]
        fused = fuse_batch(self.x[:, active], blocks, self.fusion_rule)
        self.fusion_failures += fused.failed
        weights = np.zeros((self.x.shape[0], self.n_sensors))
        weights[:, active] = fused.weights
        states = np.where(self.started[None, :, None], self.x, np.nan)
        covariances = np.where(self.started[None, :, None, None], self.p, np.nan)
        central = self.centralised if self.centralised is not None and self.centralised.initialised else None
        return TrackStep(t, fused.state, fused.covariance, weights, fused.failed, states, covariances, reported,
                         None if central is None else central.x.copy(),
                         None if central is None else central.p.copy())

    def keep(self, mask: NDArray[np.bool_]) -> None:
        """Drop the runs where ``mask`` is False."""
        self.x, self.p, self.cross, self.factors = self.x[mask], self.p[mask], self.cross[mask], self.factors[mask]
        self.local_gated, self.fusion_failures = self.local_gated[mask], self.fusion_failures[mask]
        if self.centralised is not None:
            self.centralised.keep(mask)


def measurement_arrays(measurements: Mapping[int, ArrayLike], n_sensors: int) -> tuple[Array, NDArray[np.bool_]]:
    """{sensor index: [range, bearing]} of one run as (z (1, N, 2), reported (N,))."""
    z = np.zeros((1, n_sensors, 2))
    reported = np.zeros(n_sensors, dtype=bool)
    for i, value in measurements.items():
        if not 0 <= int(i) < n_sensors:
            raise ValueError(f"measurement from unknown sensor index {i} (have {n_sensors})")
        z[0, int(i)] = np.asarray(value, dtype=float).reshape(-1)[:2]
        reported[int(i)] = True
    return z, reported
