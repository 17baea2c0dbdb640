"""Reference: one object's tracker of one run on filterpy EKFs, as it was (TrackStep shared, in
its one-run view)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from los_interfaces_py.measurement import STATE_DIM, VX, VY
from los_observer.observer.core.config import SensorModel
from los_observer.observer.core.ncv import process_noise, transition_matrix
from los_observer.observer.core.track_step import TrackStep
from reference.centralised import CentralisedEKF
from reference.fusion import FusedEstimate, FusionError, fuse, propagate_cross_covariance
from reference.local_ekf import LocalEKF, initial_state_from_detection


class FusionTracker:
    """N local EKFs + cross-covariances + scalar-weighted fusion for one tracked object."""

    def __init__(
        self,
        sensors: Sequence[SensorModel],
        accel_std: float,
        initial_velocity_std: float,
        with_centralised: bool = True,
        innovation_gate: float = 0.0,
    ) -> None:
        if not sensors:
            raise ValueError("a tracker needs at least one sensor")
        self.sensors = list(sensors)
        self.accel_std = float(accel_std)
        self.initial_velocity_std = float(initial_velocity_std)
        self.filters = [
            LocalEKF(s.position, s.sigma_range, s.sigma_bearing, accel_std, innovation_gate)
            for s in sensors
        ]
        n = len(sensors)
        self.cross = np.zeros((n, n, STATE_DIM, STATE_DIM))  # P_ij for i != j
        self.centralised = (
            CentralisedEKF(
                [s.position for s in sensors],
                [s.sigma_range for s in sensors],
                [s.sigma_bearing for s in sensors],
                accel_std,
                innovation_gate,
            )
            if with_centralised
            else None
        )
        self.last_time: float | None = None
        self.fusion_failures = 0

    @property
    def gated(self) -> int:
        """Measurements the local filters rejected at the chi-square gate so far."""
        return sum(f.gated for f in self.filters)

    @property
    def initialised(self) -> bool:
        return any(f.initialised for f in self.filters)

    def step(self, t: float, measurements: Mapping[int, ArrayLike]) -> TrackStep | None:
        """Advance to time t [s] and take the [range, bearing] measurements {sensor index: z}.

        Returns None until a first measurement has started the track.
        """
        measurements = {
            int(i): np.asarray(z, dtype=float).reshape(-1) for i, z in measurements.items()
        }
        unknown = [i for i in measurements if not 0 <= i < len(self.filters)]
        if unknown:
            raise ValueError(
                f"measurement from unknown sensor index {unknown[0]} (have {len(self.filters)})"
            )
        if self.last_time is not None:
            dt = float(t) - self.last_time
            if dt < 0.0:
                raise ValueError(f"tracker time went backwards: {self.last_time} -> {t}")
            self._time_and_measurement_update(dt, measurements)
        self._start_filters(measurements)
        if self.centralised is not None:
            if not self.centralised.initialised and measurements:
                self.centralised.initialise_from_detections(
                    measurements, self.initial_velocity_std
                )
            elif self.centralised.initialised and self.last_time is not None:
                self.centralised.predict(float(t) - self.last_time)
                self.centralised.update(measurements)
        if not self.initialised:
            return None
        self.last_time = float(t)
        reported = np.array([i in measurements for i in range(len(self.filters))])
        return self._estimate(float(t), reported)

    def _time_and_measurement_update(
        self, dt: float, measurements: Mapping[int, NDArray[np.float64]]
    ) -> None:
        transition, noise = transition_matrix(dt), process_noise(dt, self.accel_std)
        active = [i for i, f in enumerate(self.filters) if f.initialised]
        for i in active:
            self.filters[i].predict(dt)
            if i in measurements:
                self.filters[i].update(measurements[i])
        for a, i in enumerate(active):
            for j in active[a + 1 :]:
                self.cross[i, j] = propagate_cross_covariance(
                    self.cross[i, j],
                    transition,
                    noise,
                    self.filters[i].update_factor,
                    self.filters[j].update_factor,
                )
                self.cross[j, i] = self.cross[i, j].T

    def _start_filters(self, measurements: Mapping[int, NDArray[np.float64]]) -> list[int]:
        """Start the filters of sensors reporting for the first time.

        Filters started at the same step share the velocity prior (0 +- v0), so their
        velocity errors are the same random variable: P_ij = diag(0, v0^2, 0, v0^2). The
        position errors come from independent sensor noise and are uncorrelated. A filter
        started later than others gets P_ij = 0 with them (an approximation).
        """
        started = [i for i in sorted(measurements) if not self.filters[i].initialised]
        for i in started:
            sensor = self.sensors[i]
            state, covariance = initial_state_from_detection(
                measurements[i],
                sensor.position,
                sensor.sigma_range,
                sensor.sigma_bearing,
                self.initial_velocity_std,
            )
            self.filters[i].initialise(state, covariance)
        shared_prior = np.zeros((STATE_DIM, STATE_DIM))
        shared_prior[VX, VX] = shared_prior[VY, VY] = self.initial_velocity_std**2
        for i in started:
            for j in range(len(self.filters)):
                if j != i:
                    self.cross[i, j] = self.cross[j, i] = shared_prior if j in started else 0.0
        return started

    def _estimate(self, t: float, reported: NDArray[np.bool_]) -> TrackStep:
        n = len(self.filters)
        states = np.full((n, STATE_DIM), np.nan)
        covariances = np.full((n, STATE_DIM, STATE_DIM), np.nan)
        active = [i for i, f in enumerate(self.filters) if f.initialised]
        for i in active:
            states[i], covariances[i] = self.filters[i].state, self.filters[i].covariance
        blocks = self.cross[np.ix_(active, active)].copy()
        for a, i in enumerate(active):
            blocks[a, a] = covariances[i]
        fallback = False
        try:
            local = fuse(states[active], blocks)
            weights = np.zeros(n)
            weights[active] = local.weights
            fused = FusedEstimate(local.state, local.covariance, weights)
        except FusionError:
            fallback = True
            self.fusion_failures += 1
            best = min(active, key=lambda i: np.trace(covariances[i]))
            weights = np.zeros(n)
            weights[best] = 1.0
            fused = FusedEstimate(states[best], covariances[best], weights)
        central = self.centralised
        central_on = central is not None and central.initialised
        return TrackStep(
            t=t,
            fused_state=fused.state,
            fused_covariance=fused.covariance,
            weights=fused.weights,
            fallback=np.bool_(fallback),
            local_states=states,
            local_covariances=covariances,
            reported=reported,
            centralised_state=central.state if central_on else None,
            centralised_covariance=central.covariance if central_on else None,
            full_state=fused.state,
            full_covariance=fused.covariance,
            mode_probabilities=np.ones(1),
        )
