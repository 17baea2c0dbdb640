"""Reference: the local EKF (30)-(33) on filterpy's ExtendedKalmanFilter, as it was."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from filterpy.kalman import ExtendedKalmanFilter
from numpy.typing import ArrayLike, NDArray

from los_interfaces_py.measurement import (
    MEASUREMENT_DIM,
    STATE_DIM,
    VX,
    VY,
    X,
    Y,
    polar_to_cartesian_covariance,
    position_from_range_bearing,
    range_bearing_residual,
    state_range_bearing,
    state_range_bearing_jacobian,
)
from los_observer.observer.core.ncv import process_noise, transition_matrix

POSITION = [X, Y]
VELOCITY = [VX, VY]


def initial_state_from_detection(
    measurement: ArrayLike,
    sensor_position: ArrayLike,
    sigma_range: float,
    sigma_bearing: float,
    velocity_std: float,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """One-point start of a track: position from the detection, velocity 0 +- velocity_std.

    The position covariance is the linearised polar-to-Cartesian one plus sigma_range^2 I,
    so that a detection at (or near) the sensor itself still gives a full-rank prior.
    """
    state = np.zeros(STATE_DIM)
    state[POSITION] = position_from_range_bearing(measurement, sensor_position)
    covariance = np.zeros((STATE_DIM, STATE_DIM))
    covariance[np.ix_(POSITION, POSITION)] = polar_to_cartesian_covariance(
        measurement, sigma_range, sigma_bearing
    ) + sigma_range**2 * np.eye(2)
    covariance[VX, VX] = covariance[VY, VY] = velocity_std**2
    return state, covariance


class NcvEKF:
    """filterpy EKF on the NCV model (29): the time update and the state accessors that the
    local and the centralised filters share."""

    def __init__(self, accel_std: float) -> None:
        self.accel_std = float(accel_std)
        self.filter = ExtendedKalmanFilter(dim_x=STATE_DIM, dim_z=MEASUREMENT_DIM)
        self.initialised = False

    @property
    def state(self) -> NDArray[np.float64]:
        """X(k|k) as a flat array [x, vx, y, vy]."""
        return self.filter.x.reshape(-1).copy()

    @property
    def covariance(self) -> NDArray[np.float64]:
        return self.filter.P.copy()

    def initialise(self, state: ArrayLike, covariance: ArrayLike) -> None:
        self.filter.x = np.asarray(state, dtype=float).reshape(STATE_DIM, 1).copy()
        self.filter.P = np.asarray(covariance, dtype=float).copy()
        self.initialised = True

    def predict(self, dt: float) -> None:
        """Time update (30)-(31) over dt seconds."""
        self.filter.F = transition_matrix(dt)
        self.filter.Q = process_noise(dt, self.accel_std)
        self.filter.predict()


class LocalEKF(NcvEKF):
    """EKF of one range-bearing sensor at a fixed position, tracking one object.

    After each step ``update_factor`` holds I - K H of that step (the identity when the
    sensor had no measurement), which the cross-covariance recursion (34) needs.
    """

    def __init__(
        self,
        sensor_position: Sequence[float],
        sigma_range: float,
        sigma_bearing: float,
        accel_std: float,
        innovation_gate: float = 0.0,
    ) -> None:
        super().__init__(accel_std)
        self.innovation_gate = float(innovation_gate)
        self.gated = 0
        self.sensor_position = np.array([float(sensor_position[0]), float(sensor_position[1])])
        self.sigma_range, self.sigma_bearing = float(sigma_range), float(sigma_bearing)
        self.filter.R = np.diag([self.sigma_range**2, self.sigma_bearing**2])
        self.update_factor = np.eye(STATE_DIM)

    @property
    def innovation_covariance(self) -> NDArray[np.float64]:
        return self.filter.S.copy()

    def initialise(self, state: ArrayLike, covariance: ArrayLike) -> None:
        super().initialise(state, covariance)
        self.update_factor = np.eye(STATE_DIM)

    def predict(self, dt: float) -> None:
        super().predict(dt)
        self.update_factor = np.eye(STATE_DIM)

    def update(self, measurement: ArrayLike) -> bool:
        """Measurement update (32)-(33) with z = [range, bearing]. Returns False (and leaves the
        filter as predicted) when the innovation fails the chi-square gate."""
        z = np.asarray(measurement, dtype=float).reshape(
            MEASUREMENT_DIM, 1
        )  # filterpy wants a column
        jacobian = state_range_bearing_jacobian(self.filter.x, self.sensor_position)
        if (
            self.innovation_gate > 0.0
            and innovation_distance(
                z, self.filter.x, self.filter.P, jacobian, self.filter.R, self.sensor_position
            )
            > self.innovation_gate
        ):
            self.gated += 1
            return False
        self.filter.update(
            z,
            state_range_bearing_jacobian,
            state_range_bearing,
            args=(self.sensor_position,),
            hx_args=(self.sensor_position,),
            residual=range_bearing_residual,
        )
        self.update_factor = np.eye(STATE_DIM) - self.filter.K @ jacobian
        return True


def innovation_distance(
    z: ArrayLike,
    x: ArrayLike,
    covariance: ArrayLike,
    jacobian: ArrayLike,
    noise: ArrayLike,
    sensor_position: ArrayLike,
) -> float:
    """y^T S^-1 y of a [range, bearing] measurement against the prediction (chi-square, 2 dof)."""
    innovation = range_bearing_residual(
        np.asarray(z, dtype=float).reshape(MEASUREMENT_DIM, 1),
        state_range_bearing(x, sensor_position),
    )
    jacobian = np.asarray(jacobian, dtype=float)
    s = jacobian @ np.asarray(covariance, dtype=float) @ jacobian.T + np.asarray(
        noise, dtype=float
    )
    return float((innovation.T @ np.linalg.solve(s, innovation)).item())
