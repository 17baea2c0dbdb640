"""Reference: the centralised EKF of one run on filterpy, as it was."""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.linalg import block_diag

from los_interfaces_py.measurement import (
    STATE_DIM,
    VX,
    VY,
    range_bearing_residual,
    state_range_bearing,
    state_range_bearing_jacobian,
)
from reference.local_ekf import POSITION, NcvEKF, initial_state_from_detection, innovation_distance


class CentralisedEKF(NcvEKF):
    """EKF over the stacked measurements of sensors with known positions and noise."""

    def __init__(
        self,
        sensor_positions: Sequence[Sequence[float]],
        sigmas_range: Sequence[float],
        sigmas_bearing: Sequence[float],
        accel_std: float,
        innovation_gate: float = 0.0,
    ) -> None:
        super().__init__(accel_std)
        self.innovation_gate = float(innovation_gate)
        self.gated = 0
        self.sensor_positions = [np.asarray(p, dtype=float)[:2] for p in sensor_positions]
        self.noise = [np.diag([r**2, b**2]) for r, b in zip(sigmas_range, sigmas_bearing)]

    def initialise_from_detections(
        self, measurements: Mapping[int, ArrayLike], velocity_std: float
    ) -> None:
        """Start from the information-weighted mean of each sensor's one-point start
        (``initial_state_from_detection``); with one sensor, the same start as its local EKF."""
        information = np.zeros((2, 2))
        weighted = np.zeros(2)
        for i, z in measurements.items():
            sigma_r, sigma_b = np.sqrt(np.diag(self.noise[i]))
            state_i, covariance_i = initial_state_from_detection(
                z, self.sensor_positions[i], sigma_r, sigma_b, velocity_std
            )
            cov_inv = np.linalg.inv(covariance_i[np.ix_(POSITION, POSITION)])
            information += cov_inv
            weighted += cov_inv @ state_i[POSITION]
        state = np.zeros(STATE_DIM)
        covariance = np.zeros((STATE_DIM, STATE_DIM))
        covariance[np.ix_(POSITION, POSITION)] = np.linalg.inv(information)
        state[POSITION] = covariance[np.ix_(POSITION, POSITION)] @ weighted
        covariance[VX, VX] = covariance[VY, VY] = velocity_std**2
        self.initialise(state, covariance)

    def update(self, measurements: Mapping[int, ArrayLike]) -> list[int]:
        """One update with the stacked z = [z_i; z_j; ...] of the sensors that reported and
        passed the chi-square gate (each against the prediction); returns the gated ones."""
        gated = []
        if self.innovation_gate > 0.0:
            for i in sorted(measurements):
                p = self.sensor_positions[i]
                if (
                    innovation_distance(
                        measurements[i],
                        self.filter.x,
                        self.filter.P,
                        state_range_bearing_jacobian(self.filter.x, p),
                        self.noise[i],
                        p,
                    )
                    > self.innovation_gate
                ):
                    gated.append(i)
            self.gated += len(gated)
        order = sorted(i for i in measurements if i not in gated)
        if not order:
            return gated
        z = np.concatenate([np.asarray(measurements[i], dtype=float).reshape(-1) for i in order])
        positions = [self.sensor_positions[i] for i in order]

        def stacked_h(x: NDArray[np.float64]) -> NDArray[np.float64]:
            return np.vstack([state_range_bearing(x, p) for p in positions])

        def stacked_jacobian(x: NDArray[np.float64]) -> NDArray[np.float64]:
            return np.vstack([state_range_bearing_jacobian(x, p) for p in positions])

        self.filter.update(
            z.reshape(-1, 1),
            stacked_jacobian,
            stacked_h,
            R=block_diag(*[self.noise[i] for i in order]),
            residual=range_bearing_residual,
        )
        return gated
