"""Tracking one object (target or robot) with N sensors, for M runs at once (the node runs
one): N local filters, the cross-covariance of every pair (34), the fusion (the paper's
scalar rule (35)-(37) or another of ``fusion.FUSION_RULES``) and, as the reference, a
centralised filter over the stacked measurements.

Each filter is an IMM over the tracker's ``ModelSet`` (``imm``): with the paper's one NCV
model it is the EKF (30)-(33) itself. Time enters as an argument of ``step``; a step runs
the time update of every started filter, the measurement update of each sensor that
reported (a measurement that fails the chi-square gate leaves its filter as predicted), and
the fusion. Which sensors reported is the same in every run; the measurements differ.

With a health monitor (``health.HealthSettings``, on when its window is > 0) each reporting
sensor's normalised innovations, against its own filter and against the fused prediction of
the other sensors in (``reference_nis``), decide per run which sensors are in
(``in_fusion``): a sensor left out is not updated (its filter predicts, so its measurements
cannot pull it) and not fused, until it is consistent again. Runs may differ in who is in;
the fusion groups the runs by that pattern.

Cross-covariance under model mixing (an approximation, stated): each filter's step is taken
as one linear step with the mode-weighted transition F_i = sum_j c_j F_j (predicted mode
probabilities) and update factor L_i = sum_j mu_j (I - K_j H_j) (posterior ones), and the
process noise shared by two filters as the mean of their mode-weighted Q. With one model this
is (34) exactly.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from los_interfaces_py.measurement import (
    STATE_DIM,
    VX,
    VY,
    X,
    Y,
    polar_to_cartesian_covariance,
    position_from_range_bearing,
)
from los_observer.observer.core import ekf, imm, linalg
from los_observer.observer.core.centralised import CentralisedEKF
from los_observer.observer.core.config import SensorModel
from los_observer.observer.core.ct import OMEGA
from los_observer.observer.core.fusion import FusedEstimate, fuse_batch
from los_observer.observer.core.health import HealthMonitor, HealthSettings
from los_observer.observer.core.imm import KnownMotion, ModelSet, NcvModel

Array = NDArray[np.float64]


@dataclass(frozen=True)
class TrackEstimate:
    """Everything one tracker step produced for one run."""

    t: float
    fused: FusedEstimate
    local_states: Array  # (N, 4); NaN rows for filters not yet started
    local_covariances: Array  # (N, 4, 4)
    reported: NDArray[np.bool_]  # (N,) which sensors updated at this step
    centralised_state: Array | None
    centralised_covariance: Array | None
    fusion_fallback: bool  # fusion failed; the best local estimate was used
    in_fusion: NDArray[np.bool_] | None = None  # (N,) the sensors the health monitor kept in


@dataclass(frozen=True)
class TrackStep:
    """Everything one tracker step produced, for M runs; states [x, vx, y, vy] (the first four
    of the tracker's d states; ``full_*`` hold all d, for the predictor)."""

    t: float
    fused_state: Array  # (M, 4)
    fused_covariance: Array  # (M, 4, 4)
    weights: Array  # (M, N)
    fallback: NDArray[np.bool_]  # (M,)
    local_states: Array  # (M, N, 4); NaN for filters not yet started
    local_covariances: Array  # (M, N, 4, 4)
    reported: NDArray[np.bool_]  # (N,)
    centralised_state: Array | None  # (M, 4), None without a started centralised EKF
    centralised_covariance: Array | None
    full_state: Array  # (M, d)
    full_covariance: Array  # (M, d, d)
    mode_probabilities: Array  # (M, r) of the fused estimate
    in_fusion: NDArray[np.bool_] | None = None  # (M, N) the sensors in each run's fusion

    def run(self, m: int) -> TrackEstimate:
        central = self.centralised_state
        fused = FusedEstimate(self.fused_state[m], self.fused_covariance[m], self.weights[m])
        return TrackEstimate(
            self.t,
            fused,
            self.local_states[m],
            self.local_covariances[m],
            self.reported,
            None if central is None else central[m],
            None if self.centralised_covariance is None else self.centralised_covariance[m],
            bool(self.fallback[m]),
            None if self.in_fusion is None else self.in_fusion[m],
        )


class FusionTracker:
    """N local filters + cross-covariances + fusion for one tracked object, over M runs."""

    #: The arrays of its state (besides ``last_time``, the health monitor's and the
    #: centralised reference's): what a checkpoint keeps (``checkpoint``).
    STATE = (
        "x",
        "p",
        "mu",
        "cross",
        "factors",
        "nis",
        "reference_nis",
        "started",
        "local_gated",
        "fusion_failures",
    )

    def __init__(
        self,
        sensors: Sequence[SensorModel],
        accel_std: float,
        initial_velocity_std: float,
        with_centralised: bool = True,
        innovation_gate: float = 0.0,
        runs: int = 1,
        fusion_rule: str = "scalar",
        models: ModelSet | None = None,
        health: HealthSettings | None = None,
    ) -> None:
        if not sensors:
            raise ValueError("a tracker needs at least one sensor")
        self.sensors = list(sensors)
        n = len(self.sensors)
        self.models = models if models is not None else ModelSet((NcvModel(float(accel_std)),))
        r, d = self.models.r, self.models.dim
        self.positions = np.array([s.position for s in self.sensors], dtype=float)  # (N, 2)
        self.sigmas = np.array([[s.sigma_range, s.sigma_bearing] for s in self.sensors])  # (N, 2)
        self.noise = np.stack([np.diag(s**2) for s in self.sigmas])  # (N, 2, 2)
        self.accel_std, self.initial_velocity_std = float(accel_std), float(initial_velocity_std)
        self.gate, self.fusion_rule = float(innovation_gate), fusion_rule
        self.x = np.full((runs, n, r, d), np.nan)
        self.p = np.full((runs, n, r, d, d), np.nan)
        self.mu = np.full((runs, n, r), np.nan)
        self.cross = np.zeros((runs, n, n, d, d))  # P_ij of the combined estimates, i != j
        self.factors = np.broadcast_to(
            np.eye(d), (runs, n, d, d)
        ).copy()  # L_i = I - K_i H_i of the last step
        self.nis = np.full((runs, n), np.nan)  # y^T S^-1 y of each sensor's last measurement
        # ... and against the fused prediction of the other sensors in (NaN without a monitor)
        self.reference_nis = np.full((runs, n), np.nan)
        self.health = (
            HealthMonitor(n, runs, health) if health is not None and health.enabled else None
        )
        self.started = np.zeros(n, dtype=bool)
        self.centralised = (
            CentralisedEKF(
                self.positions, self.sigmas, accel_std, runs, innovation_gate, self.models
            )
            if with_centralised
            else None
        )
        self.last_time: float | None = None
        self.local_gated = np.zeros(runs, dtype=np.int64)
        self.fusion_failures = np.zeros(runs, dtype=np.int64)
        self._everyone = linalg.frozen(np.ones((runs, n), dtype=bool))  # ``in_fusion``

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

    @property
    def in_fusion(self) -> NDArray[np.bool_]:
        """(M, N): the sensors each run fuses (all without a health monitor: then one read-only
        array, kept while the runs stay)."""
        if self.health is None:
            if self._everyone.shape != self.nis.shape:
                self._everyone = linalg.frozen(np.ones(self.nis.shape, dtype=bool))
            return self._everyone
        return self.health.healthy

    def combined(self) -> tuple[Array, Array]:
        """Each local filter's combined estimate (M, N, d) and covariance (M, N, d, d)."""
        return imm.combine(self.mu, self.x, self.p)

    def step_one(self, t: float, measurements: Mapping[int, ArrayLike]) -> TrackEstimate | None:
        """One run's step from {sensor index: [range, bearing]}: ``step`` with M = 1."""
        z, reported = measurement_arrays(measurements, self.n_sensors)
        estimate = self.step(t, z, reported)
        return None if estimate is None else estimate.run(0)

    def step(
        self, t: float, z: Array, reported: NDArray[np.bool_], known: KnownMotion | None = None
    ) -> TrackStep | None:
        """Advance to time t [s] with detections z (M, N, 2) [range, bearing] (rows of sensors
        that did not report are ignored) and, for a model set with a known input, what is known
        of the motion since the last step. Returns None until a first measurement has started
        the track."""
        reported = np.asarray(reported, dtype=bool)
        if self.last_time is not None:
            dt = float(t) - self.last_time
            if dt < 0.0:
                raise ValueError(f"tracker time went backwards: {self.last_time} -> {t}")
            self._local_updates(float(t), dt, z, reported, known)
        self._start_filters(z, reported)
        self._centralised_step(t, z, reported, known)
        if not self.initialised:
            return None
        self.last_time = float(t)
        return self._estimate(float(t), reported)

    def _local_updates(
        self, t: float, dt: float, z: Array, reported: NDArray[np.bool_], known: KnownMotion | None
    ) -> None:
        """Time update of every started filter, the health check of the sensors that reported,
        measurement update of each that reported and is in, and the cross-covariances (34) of
        every started pair."""
        active = self.started.nonzero()[0]
        on = linalg.whole(active, self.n_sensors)  # a view of the filters when all started
        c, x0, p0 = imm.mix(self.mu[:, on], self.models.markov(dt), self.x[:, on], self.p[:, on])
        x, p, f, q = self.models.predict(x0, p0, dt, known)
        f, q = imm.effective(c, f), imm.effective(c, q)  # before self.mu changes (c may view it)
        mu, factors = c, linalg.identity(self.models.dim)  # I - K H of a filter not updated
        self.nis[:, on] = np.nan
        self.reference_nis[:, on] = np.nan
        updated = reported[on].nonzero()[0]
        restart = None  # (M, U) the filters taken back at this step; None without a monitor
        if len(updated):
            usable, restart, own = self._check_health(t, dt, known, active, updated, z, (x, p, c))
            # one model: the combined prediction is the model's, linearised once for both
            at_model = own.with_models_axis() if self.models.r == 1 else None
            x, p, mu, factors = self._measurement_updates(
                active,
                updated,
                z,
                (x, p, mu),
                usable if restart is None else usable & ~restart,
                at_model,
            )
        self.x[:, on], self.p[:, on], self.mu[:, on] = x, p, mu
        self.factors[:, on] = factors
        self._propagate_cross(active, f, q, self.factors[:, on])
        if restart is not None:
            for u in np.flatnonzero(restart.any(axis=0)):
                self._restart_filter(active[updated[u]], z, restart[:, u])

    def _measurement_updates(self, active, updated, z, predicted, usable, linearised):
        """The update of the filters ``active[updated]`` that are ``usable`` (M, U) (in the
        fusion): each model's EKF (at ``linearised``, each model's h, H and residual, when
        given), the gate on the combined prediction, the mode probabilities from the models'
        likelihoods. ``predicted``: (x, P, mode probabilities) of the filters ``active``;
        returns them updated and the factors I - K H (the posterior arrays themselves when
        every filter was updated in every run)."""
        x, p, c = predicted
        sensors = active[updated]
        up, at = linalg.whole(updated, len(active)), linalg.whole(sensors, self.n_sensors)
        xu, pu, cu = x[:, up], p[:, up], c[:, up]
        positions, noise = self.positions[at][:, None, None, :], self.noise[at][:, None]
        out = ekf.update_full(xu, pu, z[:, at][:, :, None, :], positions, noise, linearised)
        accept = usable
        if self.gate > 0.0:
            passed = self.nis[:, at] <= self.gate
            self.local_gated += np.sum(usable & ~passed, axis=1)
            accept = passed & usable
        mu_post = (
            cu
            if self.models.r == 1
            else imm.mode_posterior(
                cu,
                imm.gaussian_log_likelihood(ekf.normalised_innovation(out.residual, out.s), out.s),
            )
        )
        if isinstance(up, slice) and accept.all():
            return out.x, out.p, mu_post, imm.effective(mu_post, out.factor)
        x, p, c = x.copy(), p.copy(), c.copy()
        factors = linalg.repeated(linalg.identity(x.shape[-1]), x.shape[:-2])
        x[:, up] = _where(accept, out.x, xu)
        p[:, up] = _where(accept, out.p, pu)
        c[:, up] = _where(accept, mu_post, cu)
        factors[:, up] = _where(accept, imm.effective(mu_post, out.factor), factors[:, up])
        return x, p, c, factors

    def _check_health(self, t, dt, known, active, updated, z, predicted):
        """Each reporting sensor's normalised innovation against its own prediction (``nis``,
        for the gate too) and, with a monitor, against the fused prediction of the other
        sensors in (``reference_nis``); the monitor's verdict. Returns two (M, U): which of the
        filters ``active[updated]`` are in, and which were taken back at this step (their
        filters, not updated while out, start again from this measurement; None without a
        monitor); and the
        linearisation at the combined predictions (``ekf.Linearisation``)."""
        x, p, c = predicted
        sensors = active[updated]
        up, at = linalg.whole(updated, len(active)), linalg.whole(sensors, self.n_sensors)
        mean, cov = imm.combine(c[:, up], x[:, up], p[:, up])
        own = ekf.linearise(mean, z[:, at], self.positions[at])
        self.nis[:, at] = ekf.linearised_distance(own, cov, self.noise[at])
        if self.health is None:
            return np.ones((x.shape[0], len(updated)), dtype=bool), None, own
        was_in = self.health.healthy[:, sensors].copy()
        posterior = self.combined()  # of the last step: the updates of this one come after
        size = np.zeros(self.nis.shape, dtype=np.int64)
        for a in updated:
            others = self.health.healthy[:, active] & (np.arange(len(active)) != a)[None, :]
            size[:, active[a]] = np.sum(others, axis=1)
            reference = self._predict_fused(active, others, posterior, dt, known)
            self._reference_nis(active[a], z, reference)
        reporting = np.isin(np.arange(self.n_sensors), sensors)
        self.health.observe(t, reporting, self.nis, self.reference_nis, size, self.started)
        now_in = self.health.healthy[:, sensors]
        return now_in, now_in & ~was_in, own

    def _restart_filter(self, i: int, z: Array, runs: NDArray[np.bool_]) -> None:
        """Start filter i again from its measurement in ``runs`` (M,): after it was left out,
        its prediction has drifted for as long; its errors are then independent of the
        others' (P_ij = 0)."""
        state, cov = self._one_point_start(z, int(i))
        self.x[runs, i] = state[runs, None, :]
        self.p[runs, i] = cov[runs, None, :, :]
        self.mu[runs, i] = np.asarray(self.models.initial, dtype=float)[: self.models.r]
        self.cross[runs, i] = 0.0
        self.cross[runs, :, i] = 0.0
        self.factors[runs, i] = np.eye(self.models.dim)

    def _one_point_start(self, z: Array, i: int) -> tuple[Array, Array]:
        """Filter i's start (M, d), (M, d, d) from its measurements z (M, N, 2)."""
        return self.models.embed_start(
            *ekf.one_point_start(
                z[:, i],
                self.positions[i],
                self.sigmas[i, 0],
                self.sigmas[i, 1],
                self.initial_velocity_std,
            )
        )

    def _predict_fused(self, active, chosen, posterior, dt, known):
        """The fusion of the last step's estimates of the filters ``active`` where ``chosen``
        (M, A), predicted over dt through the model set: (state (M, d), covariance (M, d, d)),
        NaN for runs that chose none."""
        state, cov, weights, _ = self._fuse(
            active, posterior[0], posterior[1], chosen, REFERENCE_RULE
        )
        mode = _mode(weights[:, active], self.mu[:, active])
        r = self.models.r
        xs, ps, _, _ = self.models.predict(
            np.repeat(state[:, None], r, axis=1), np.repeat(cov[:, None], r, axis=1), dt, known
        )
        return imm.combine(mode @ self.models.markov(dt), xs, ps)

    def _reference_nis(self, i: int, z: Array, reference: tuple[Array, Array]) -> None:
        """``reference_nis`` of sensor i: its measurement against the reference (M, d), in
        position: the detection converted to x, y with its own covariance (accurate where the
        sensor's noise is small against its range) against the reference's position and
        covariance (chi2, 2 dof). Linearised in range and bearing at the reference instead, the
        test fails a precise sensor near the object whenever the reference is uncertain
        against that range (a radar 14 m from the robot, a reference good to 5 m)."""
        state, cov = reference
        known = np.all(np.isfinite(state[:, [X, Y]]), axis=1)
        position = position_from_range_bearing(z[:, i], self.positions[i])
        own = polar_to_cartesian_covariance(z[:, i], *self.sigmas[i])
        reference_cov = cov[:, [X, Y]][:, :, [X, Y]]
        d = np.where(known[:, None], position - state[:, [X, Y]], 0.0)
        solved = np.linalg.solve(
            np.where(known[:, None, None], own + reference_cov, np.eye(2)), d[..., None]
        )
        # A sensor in is judged only by a reference much more precise than its detection
        # (REFERENCE_PRECISION): the reference's own error varies slowly, so where it is a
        # fair part of the innovation it fills the whole window alike, and the window's mean
        # is no longer chi2(2W)/W.
        with np.errstate(invalid="ignore"):
            coarse = np.trace(reference_cov, axis1=1, axis2=2) > REFERENCE_PRECISION * np.trace(
                own, axis1=1, axis2=2
            )
        healthy = self.health.healthy[:, i] if self.health is not None else True
        judged = known & ~(coarse & healthy)
        self.reference_nis[:, i] = np.where(
            judged, np.einsum("ma,ma->m", d, solved[..., 0]), np.nan
        )

    def _propagate_cross(
        self, active: NDArray[np.int64], f: Array, q: Array, factors: Array
    ) -> None:
        """(34) for every started pair, with each filter's mode-weighted F_i, Q_i and L_i."""
        for a, i in enumerate(active):
            for b in range(a + 1, len(active)):
                j = active[b]
                shared_q = q[:, a] if self.models.r == 1 else 0.5 * (q[:, a] + q[:, b])
                predicted = f[:, a] @ self.cross[:, i, j] @ f[:, b].mT + shared_q
                self.cross[:, i, j] = factors[:, a] @ predicted @ factors[:, b].mT
                self.cross[:, j, i] = self.cross[:, i, j].mT

    def _start_filters(self, z: Array, reported: NDArray[np.bool_]) -> None:
        """Start the filters of sensors reporting for the first time.

        Filters started at the same step share the velocity prior (0 +- v0) (and the turn-rate
        prior), so their velocity errors are the same random variable: P_ij = diag(0, v0^2, 0,
        v0^2). The position errors come from independent sensor noise and are uncorrelated. A
        filter started later than others gets P_ij = 0 with them (an approximation).
        """
        if self.started.all():  # the usual step: every filter runs
            return
        starting = np.flatnonzero(reported & ~self.started)
        if not len(starting):
            return
        r = self.models.r
        for i in starting:
            state, cov = self._one_point_start(z, int(i))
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

    def _centralised_step(
        self, t: float, z: Array, reported: NDArray[np.bool_], known: KnownMotion | None
    ) -> None:
        central = self.centralised
        if central is None:
            return
        if not central.initialised and reported.any():
            central.start(z, reported, self.initial_velocity_std)
        elif central.initialised and self.last_time is not None:
            central.predict(float(t) - self.last_time, known)
            central.update(z, reported, None if self.health is None else self.health.healthy)

    def _fuse(
        self,
        active: NDArray[np.int64],
        states: Array,
        covariances: Array,
        chosen: NDArray[np.bool_],
        rule: str | None = None,
    ):
        """The fusion (``rule``, default the tracker's) of each run's filters ``active`` where
        ``chosen`` (M, A), runs grouped by that pattern: (state (M, d), covariance (M, d, d),
        weights (M, N), failed (M,)); NaN state and covariance for a run that chose none."""
        runs, d = states.shape[0], states.shape[-1]
        on = linalg.whole(active, self.n_sensors)
        patterns = list(linalg.patterns(chosen))
        if len(patterns) == 1 and patterns[0][0].all() and isinstance(on, slice):
            # every run fuses every filter (the usual step): the fusion's arrays as they are
            blocks = _blocks(covariances, self.cross, active, active)
            fused = fuse_batch(states, blocks, rule or self.fusion_rule)
            return fused.state, fused.covariance, fused.weights, fused.failed
        state, cov = np.full((runs, d), np.nan), np.full((runs, d, d), np.nan)
        weights, failed = np.zeros((runs, self.n_sensors)), np.zeros(runs, dtype=bool)
        for pattern, members in patterns:
            picked = np.flatnonzero(pattern)
            if not len(picked):
                continue
            blocks = _blocks(covariances[members][:, on], self.cross[members], picked, active)
            fused = fuse_batch(
                states[members][:, active[picked]], blocks, rule or self.fusion_rule
            )
            state[members], cov[members] = fused.state, fused.covariance
            failed[members] = fused.failed
            rows = weights[members]
            rows[:, active[picked]] = fused.weights
            weights[members] = rows
        return state, cov, weights, failed

    def _estimate(self, t: float, reported: NDArray[np.bool_]) -> TrackStep:
        active = self.started.nonzero()[0]
        on = linalg.whole(active, self.n_sensors)
        states, covariances = self.combined()
        fused_state, fused_cov, weights, failed = self._fuse(
            active, states, covariances, self.in_fusion[:, on]
        )
        self.fusion_failures += failed
        mode = _mode(weights[:, on], self.mu[:, on])
        if self.started.all():  # nothing to mask: copies, the filters' own arrays go on
            states, covariances = states.copy(), covariances.copy()
        else:
            states = np.where(self.started[None, :, None], states, np.nan)
            covariances = np.where(self.started[None, :, None, None], covariances, np.nan)
        central = (
            self.centralised
            if self.centralised is not None and self.centralised.initialised
            else None
        )
        central_state = None if central is None else central.combined()
        return TrackStep(
            t,
            fused_state[:, :STATE_DIM],
            fused_cov[:, :STATE_DIM, :STATE_DIM],
            weights,
            failed,
            states[..., :STATE_DIM],
            covariances[..., :STATE_DIM, :STATE_DIM],
            reported,
            None if central_state is None else central_state[0][:, :STATE_DIM],
            None if central_state is None else central_state[1][:, :STATE_DIM, :STATE_DIM],
            fused_state,
            fused_cov,
            mode,
            self.in_fusion.copy(),
        )

    def keep(self, mask: NDArray[np.bool_]) -> None:
        """Drop the runs where ``mask`` is False."""
        self.x, self.p, self.mu, self.cross = (
            self.x[mask],
            self.p[mask],
            self.mu[mask],
            self.cross[mask],
        )
        self.factors, self.nis = self.factors[mask], self.nis[mask]
        self.reference_nis = self.reference_nis[mask]
        self.local_gated, self.fusion_failures = self.local_gated[mask], self.fusion_failures[mask]
        if self.health is not None:
            self.health.keep(mask)
        if self.centralised is not None:
            self.centralised.keep(mask)


#: The health reference's fusion of the other sensors: covariance intersection, consistent
#: whatever their cross-covariance (the approximate one under IMM mixing is too small, and a
#: reference more confident than its errors leaves healthy sensors out).
REFERENCE_RULE = "intersection"
#: ... and it judges a sensor in only where tr P_ref <= this times tr R (the detection's
#: covariance in x, y).
REFERENCE_PRECISION = 0.1


def _mode(weights: Array, mu: Array) -> Array:
    """The mode probabilities (M, r) of a fusion: the filters' (M, A, r) by their weights."""
    # np.clip(weights, 0, None) and mode.sum(...) as the ufuncs they call
    mode = linalg.einsum("mi,mir->mr", np.maximum(weights, 0.0), mu)
    return mode / np.maximum(np.add.reduce(mode, axis=1, keepdims=True), 1e-300)


def _where(keep: NDArray[np.bool_], new: Array, old: Array) -> Array:
    """``new`` where ``keep`` (its leading axes), else ``old``; ``new`` itself when all kept."""
    if keep.all():
        return new
    return np.where(keep.reshape(keep.shape + (1,) * (new.ndim - keep.ndim)), new, old)


def _blocks(
    covariances: Array, cross: Array, chosen: NDArray[np.int64], index: NDArray[np.int64]
) -> Array:
    """The block matrix (M, S, S, d, d) of the filters ``chosen`` among ``index``: P_ii from
    ``covariances`` (M, len(index), d, d), P_ij from ``cross`` (M, N, N, d, d)."""
    sensors = linalg.whole(index[chosen], cross.shape[1])
    blocks = cross.copy() if isinstance(sensors, slice) else cross[:, sensors][:, :, sensors]
    for a, c in enumerate(chosen):
        blocks[:, a, a] = covariances[:, c]
    return blocks


def measurement_arrays(
    measurements: Mapping[int, ArrayLike], n_sensors: int
) -> tuple[Array, NDArray[np.bool_]]:
    """{sensor index: [range, bearing]} of one run as (z (1, N, 2), reported (N,))."""
    z = np.zeros((1, n_sensors, 2))
    reported = np.zeros(n_sensors, dtype=bool)
    for i, value in measurements.items():
        if not 0 <= int(i) < n_sensors:
            raise ValueError(f"measurement from unknown sensor index {i} (have {n_sensors})")
        z[0, int(i)] = np.asarray(value, dtype=float).reshape(-1)[:2]
        reported[int(i)] = True
    return z, reported
