"""Tracking one object (target or robot) with N sensors, for M runs at once (the node runs
one): N local filters, the cross-covariance of every pair (34), the fusion (the paper's
scalar rule (35)-(37) or another of ``fusion.FUSION_RULES``) and, as the reference, a
centralised filter over the stacked measurements.

Each filter is an IMM over the tracker's ``ModelSet`` (``imm``): with the paper's one NCV
model it is the EKF (30)-(33) itself. Time enters as an argument of ``step``; a step runs
the time update of every started filter, the measurement update of each sensor that
reported (a measurement that fails the chi-square gate leaves its filter as predicted), and
the fusion. Which sensors reported is the same in every run; the measurements differ.

Cross-covariance under model mixing (an approximation, stated): each filter's step is taken
as one linear step with the mode-weighted transition F_i = sum_j c_j F_j (predicted mode
probabilities) and update factor L_i = sum_j mu_j (I - K_j H_j) (posterior ones), and the
process noise shared by two filters as the mean of their mode-weighted Q. With one model this
is (34) exactly.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Mapping, Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from los_interfaces_py.measurement import STATE_DIM, VX, VY
from los_observer.observer.core import ekf, imm
from los_observer.observer.core.centralised import CentralisedEKF
from los_observer.observer.core.config import SensorModel
from los_observer.observer.core.ct import OMEGA
from los_observer.observer.core.fusion import FusedEstimate, fuse_batch
from los_observer.observer.core.imm import KnownMotion, ModelSet, NcvModel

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
    """Everything one tracker step produced, for M runs; states [x, vx, y, vy] (the first four
    of the tracker's d states; ``full_*`` hold all d, for the predictor)."""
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
    full_state: Array                       # (M, d)
    full_covariance: Array                  # (M, d, d)
    mode_probabilities: Array               # (M, r) of the fused estimate

    def run(self, m: int) -> TrackEstimate:
        central = self.centralised_state
        fused = FusedEstimate(self.fused_state[m], self.fused_covariance[m], self.weights[m])
        return TrackEstimate(self.t, fused, self.local_states[m], self.local_covariances[m], self.reported,
                             None if central is None else central[m],
                             None if self.centralised_covariance is None else self.centralised_covariance[m],
                             bool(self.fallback[m]))


class FusionTracker:
    """N local filters + cross-covariances + fusion for one tracked object, over M runs."""

    def __init__(self, sensors: Sequence[SensorModel], accel_std: float, initial_velocity_std: float,
                 with_centralised: bool = True, innovation_gate: float = 0.0, runs: int = 1,
                 fusion_rule: str = "scalar", models: ModelSet | None = None) -> None:
        if not sensors:
            raise ValueError("a tracker needs at least one sensor")
        self.sensors = list(sensors)
        n = len(self.sensors)
        self.models = models if models is not None else ModelSet((NcvModel(float(accel_std)),))
        r, d = self.models.r, self.models.dim
        self.positions = np.array([s.position for s in self.sensors], dtype=float)          # (N, 2)
        self.sigmas = np.array([[s.sigma_range, s.sigma_bearing] for s in self.sensors])  # (N, 2)
        self.noise = np.stack([np.diag(s**2) for s in self.sigmas])                       # (N, 2, 2)
        self.accel_std, self.initial_velocity_std = float(accel_std), float(initial_velocity_std)
        self.gate, self.fusion_rule = float(innovation_gate), fusion_rule
        self.x = np.full((runs, n, r, d), np.nan)
        self.p = np.full((runs, n, r, d, d), np.nan)
        self.mu = np.full((runs, n, r), np.nan)
        self.cross = np.zeros((runs, n, n, d, d))  # P_ij of the combined estimates, i != j
        self.factors = np.broadcast_to(np.eye(d), (runs, n, d, d)).copy()  # L_i = I - K_i H_i of the last step
        self.nis = np.full((runs, n), np.nan)       # y^T S^-1 y of each sensor's last measurement
        self.started = np.zeros(n, dtype=bool)
        self.centralised = (CentralisedEKF(self.positions, self.sigmas, accel_std, runs, innovation_gate,
                                           self.models) if with_centralised else None)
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

    def combined(self) -> tuple[Array, Array]:
        """Each local filter's combined estimate (M, N, d) and covariance (M, N, d, d)."""
        return imm.combine(self.mu, self.x, self.p)

    def step_one(self, t: float, measurements: Mapping[int, ArrayLike]) -> TrackEstimate | None:
        """One run's step from {sensor index: [range, bearing]}: ``step`` with M = 1."""
        z, reported = measurement_arrays(measurements, self.n_sensors)
        estimate = self.step(t, z, reported)
        return None if estimate is None else estimate.run(0)

    def step(self, t: float, z: Array, reported: NDArray[np.bool_],
             known: KnownMotion | None = None) -> TrackStep | None:
        """Advance to time t [s] with detections z (M, N, 2) [range, bearing] (rows of sensors
        that did not report are ignored) and, for a model set with a known input, what is known
        of the motion since the last step. Returns None until a first measurement has started
        the track."""
        reported = np.asarray(reported, dtype=bool)
        if self.last_time is not None:
            dt = float(t) - self.last_time
            if dt < 0.0:
                raise ValueError(f"tracker time went backwards: {self.last_time} -> {t}")
            self._local_updates(dt, z, reported, known)
        self._start_filters(z, reported)
        self._centralised_step(t, z, reported, known)
        if not self.initialised:
            return None
        self.last_time = float(t)
        return self._estimate(float(t), reported)

    def _local_updates(self, dt: float, z: Array, reported: NDArray[np.bool_], known: KnownMotion | None) -> None:
        """Time update of every started filter, measurement update of each that reported, and
        the cross-covariances (34) of every started pair."""
        active = np.flatnonzero(self.started)
        c, x0, p0 = imm.mix(self.mu[:, active], self.models.markov(dt), self.x[:, active], self.p[:, active])
        x, p, f, q = self.models.predict(x0, p0, dt, known)
        mu, factors = c, np.broadcast_to(np.eye(self.models.dim), x.shape[:-2] + (x.shape[-1],) * 2).copy()
        self.nis[:, active] = np.nan
        updated = np.flatnonzero(reported[active])
        if len(updated):
            x, p, mu, factors = self._measurement_updates(active, updated, z, x, p, mu, factors)
        self.x[:, active], self.p[:, active], self.mu[:, active] = x, p, mu
        self.factors[:, active] = factors
        self._propagate_cross(active, imm.effective(c, f), imm.effective(c, q), factors)

    def _measurement_updates(self, active, updated, z, x, p, c, factors):
        """The update of the filters ``active[updated]``: each model's EKF, the gate on the
        combined prediction, the mode probabilities from the models' likelihoods."""
        sensors = active[updated]
        xu, pu, cu = x[:, updated], p[:, updated], c[:, updated]
        positions, noise = self.positions[sensors][:, None, None, :], self.noise[sensors][:, None]
        out = ekf.update_full(xu, pu, z[:, sensors][:, :, None, :], positions, noise)
        mean, cov = imm.combine(cu, xu, pu)
        nis = ekf.innovation_distance(mean, cov, z[:, sensors], self.positions[sensors], self.noise[sensors])
        self.nis[:, sensors] = nis
        accept = nis <= self.gate if self.gate > 0.0 else np.ones(nis.shape, dtype=bool)
        self.local_gated += np.sum(~accept, axis=1)
        mu_post = cu if self.models.r == 1 else imm.mode_posterior(
            cu, imm.gaussian_log_likelihood(ekf.normalised_innovation(out.residual, out.s), out.s))
        x, p, c, factors = x.copy(), p.copy(), c.copy(), factors.copy()
        x[:, updated] = np.where(accept[..., None, None], out.x, xu)
        p[:, updated] = np.where(accept[..., None, None, None], out.p, pu)
        c[:, updated] = np.where(accept[..., None], mu_post, cu)
        factors[:, updated] = np.where(accept[..., None, None], imm.effective(mu_post, out.factor),
                                       factors[:, updated])
        return x, p, c, factors

    def _propagate_cross(self, active: NDArray[np.int64], f: Array, q: Array, factors: Array) -> None:
        """(34) for every started pair, with each filter's mode-weighted F_i, Q_i and L_i."""
        for a, i in enumerate(active):
            for b in range(a + 1, len(active)):
                j = active[b]
                shared_q = q[:, a] if self.models.r == 1 else 0.5 * (q[:, a] + q[:, b])
                predicted = f[:, a] @ self.cross[:, i, j] @ np.swapaxes(f[:, b], -1, -2) + shared_q
                self.cross[:, i, j] = factors[:, a] @ predicted @ np.swapaxes(factors[:, b], -1, -2)
                self.cross[:, j, i] = np.swapaxes(self.cross[:, i, j], -1, -2)

    def _start_filters(self, z: Array, reported: NDArray[np.bool_]) -> None:
        """Start the filters of sensors reporting for the first time.

        Filters started at the same step share the velocity prior (0 +- v0) (and the turn-rate
        prior), so their velocity errors are the same random variable: P_ij = diag(0, v0^2, 0,
        v0^2). The position errors come from independent sensor noise and are uncorrelated. A
        filter started later than others gets P_ij = 0 with them (an approximation).
        """
        starting = np.flatnonzero(reported & ~self.started)
        r = self.models.r
        for i in starting:
            state, cov = self.models.embed_start(*ekf.one_point_start(
                z[:, i], self.positions[i], self.sigmas[i, 0], self.sigmas[i, 1],
                self.initial_velocity_std))
            self.x[:, i] = state[:, None, :]
            self.p[:, i] = cov[:, None, :, :]
            self.mu[:, i] = np.asarray(self.models.initial, dtype=float)[:r]
        shared_prior = np.zeros((self.models.dim,) * 2)
        shared_prior[VX, VX] = shared_prior[VY, VY] = self.initial_velocity_std**2
        if self.models.dim > STATE_DIM:
            shared_prior[OMEGA, OMEGA] = self.models.initial_turn_rate_std**2
        for i in starting:
            for j in range(self.n_sensors):
                if j != i:
                    value = shared_prior if j in starting else 0.0
                    self.cross[:, i, j] = value
                    self.cross[:, j, i] = value
        self.started[starting] = True

    def _centralised_step(self, t: float, z: Array, reported: NDArray[np.bool_], known: KnownMotion | None) -> None:
        central = self.centralised
        if central is None:
            return
        if not central.initialised and reported.any():
            central.start(z, reported, self.initial_velocity_std)
        elif central.initialised and self.last_time is not None:
            central.predict(float(t) - self.last_time, known)
            central.update(z, reported)

    def _estimate(self, t: float, reported: NDArray[np.bool_]) -> TrackStep:
        active = np.flatnonzero(self.started)
        states, covariances = self.combined()
        blocks = self.cross[:, active][:, :, active].copy()
        for a, i in enumerate(active):
            blocks[:, a, a] = covariances[:, i]
        fused = fuse_batch(states[:, active], blocks, self.fusion_rule)
        self.fusion_failures += fused.failed
        weights = np.zeros((self.x.shape[0], self.n_sensors))
        weights[:, active] = fused.weights
        mode = np.einsum("mi,mir->mr", np.clip(weights[:, active], 0.0, None), self.mu[:, active])
        mode /= np.maximum(mode.sum(axis=1, keepdims=True), 1e-300)
        states = np.where(self.started[None, :, None], states, np.nan)
        covariances = np.where(self.started[None, :, None, None], covariances, np.nan)
        central = self.centralised if self.centralised is not None and self.centralised.initialised else None
        central_state = None if central is None else central.combined()
        return TrackStep(t, fused.state[:, :STATE_DIM], fused.covariance[:, :STATE_DIM, :STATE_DIM], weights,
                         fused.failed, states[..., :STATE_DIM], covariances[..., :STATE_DIM, :STATE_DIM], reported,
                         None if central_state is None else central_state[0][:, :STATE_DIM],
                         None if central_state is None else central_state[1][:, :STATE_DIM, :STATE_DIM],
                         fused.state, fused.covariance, mode)

    def keep(self, mask: NDArray[np.bool_]) -> None:
        """Drop the runs where ``mask`` is False."""
        self.x, self.p, self.mu, self.cross = self.x[mask], self.p[mask], self.mu[mask], self.cross[mask]
        self.factors, self.nis = self.factors[mask], self.nis[mask]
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
