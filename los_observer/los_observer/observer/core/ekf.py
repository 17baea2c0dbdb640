"""The extended Kalman filter of the range-bearing tracks, paper equations (30)-(33), as
functions over leading axes (runs, sensors): one implementation for the ROS node (one run),
the offline simulator and the batched Monte Carlo (M runs).

States are [x, vx, y, vy] (..., 4), covariances (..., 4, 4). A stacked update takes s
sensors at once: z (..., 2 s) = [range_1, bearing_1, range_2, ...], sensor positions
(..., s, 2) and R (..., 2 s, 2 s). The covariance update is Joseph's form,
(I - K H) P (I - K H)^T + K R K^T, which equals (33) for the optimal gain and stays
symmetric positive definite in floating point; every bearing residual is wrapped to
(-pi, pi]. filterpy's ExtendedKalmanFilter computes the same and is the independent
reference this module is tested against (tests/reference).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from los_interfaces_py.measurement import (
    STATE_DIM,
    VX,
    VY,
    X,
    Y,
    polar_to_cartesian_covariance,
    position_from_range_bearing,
    range_bearing_h_and_jacobian,
    range_bearing_residual,
)
from los_observer.observer.core import converted as conversion
from los_observer.observer.core import linalg
from los_observer.observer.core.ncv import process_noise, transition_matrix

Array = NDArray[np.float64]
POSITION = [X, Y]
VELOCITY = [VX, VY]


def predict(x: Array, p: Array, transition: Array, process_noise: Array) -> tuple[Array, Array]:
    """Time update (30)-(31): x F^T and F P F^T + Q over any leading axes."""
    return x @ transition.T, transition @ p @ transition.T + process_noise


def stacked_h_and_jacobian(x: Array, sensor_positions: Array) -> tuple[Array, Array]:
    """h (..., 2 s) and H (..., 2 s, d) of states (..., d) seen from (..., s, 2) sensors."""
    hx, jac = range_bearing_h_and_jacobian(x[..., None, :], sensor_positions)
    return hx.reshape(x.shape[:-1] + (-1,)), jac.reshape(x.shape[:-1] + (-1, x.shape[-1]))


@dataclass(frozen=True)
class Linearisation:
    """h(x), H = dh/dx, the residual z - h(x) (bearings wrapped) and the residual's noise
    covariance R at states x: (..., m), (..., m, d), (..., m), (..., m, m) for m measurement
    components (2 per sensor). Where a detection is taken converted (``converted``), its two
    components are the position, H selects x and y and R is the conversion's."""

    h: Array
    jac: Array
    residual: Array
    noise: Array

    def with_models_axis(self) -> Linearisation:
        """The same with an axis of one before the measurement's: of an IMM's one model."""
        return Linearisation(
            self.h[..., None, :],
            self.jac[..., None, :, :],
            self.residual[..., None, :],
            self.noise[..., None, :, :],
        )


def linearise(
    x: Array,
    z: Array,
    sensor_position: Array,
    noise: Array,
    converted: NDArray[np.bool_] | None = None,
) -> Linearisation:
    """h, H, z - h and R of one sensor's [range, bearing] (..., 2) at states (..., d) seen from
    (..., 2) with noise R (..., 2, 2); the detection converted to a position where
    ``converted`` (...,) (``converted.near``)."""
    return stacked_linearise(
        x,
        z,
        sensor_position[..., None, :],
        noise,
        None if converted is None else converted[..., None],
    )


def stacked_linearise(
    x: Array,
    z: Array,
    sensor_positions: Array,
    noise: Array,
    converted: NDArray[np.bool_] | None = None,
) -> Linearisation:
    """``linearise`` of s sensors stacked: z (..., 2 s), sensor positions (..., s, 2), R
    (..., 2 s, 2 s) block-diagonal, ``converted`` (..., s) or None (none converted)."""
    hx, jac = stacked_h_and_jacobian(x, sensor_positions)
    residual = range_bearing_residual(z, hx)
    if converted is None or not np.any(converted):
        return Linearisation(hx, jac, residual, noise)
    s, d = sensor_positions.shape[-2], x.shape[-1]
    blocks = [noise[..., 2 * a : 2 * a + 2, 2 * a : 2 * a + 2] for a in range(s)]
    sigmas = np.sqrt(np.stack([np.diagonal(b, axis1=-2, axis2=-1) for b in blocks], axis=-2))
    zs = z.reshape(z.shape[:-1] + (s, 2))
    at = x[..., None, [X, Y]]
    shape = np.broadcast_shapes(zs.shape, at.shape, np.shape(converted) + (2,))
    on = np.broadcast_to(np.asarray(converted)[..., None], shape)
    h = np.where(on, at, hx.reshape(hx.shape[:-1] + (s, 2)))
    measured = conversion.position(zs, sensor_positions, sigmas[..., 1])
    residual = np.where(on, measured - at, residual.reshape(residual.shape[:-1] + (s, 2)))
    jac = np.where(on[..., None], conversion.selection(d), jac.reshape(jac.shape[:-2] + (s, 2, d)))
    r = np.where(
        on[..., None],
        conversion.covariance(zs, sigmas[..., 0], sigmas[..., 1]),
        np.stack(blocks, axis=-3),
    )
    stacked = np.zeros(r.shape[:-3] + (2 * s, 2 * s))
    for a in range(s):
        stacked[..., 2 * a : 2 * a + 2, 2 * a : 2 * a + 2] = r[..., a, :, :]
    flat = shape[:-2] + (2 * s,)
    return Linearisation(
        h.reshape(flat), jac.reshape(flat + (d,)), residual.reshape(flat), stacked
    )


@dataclass(frozen=True)
class Update:
    """One measurement update: the posterior, I - K H (what the cross-covariance recursion
    (34) needs), and the innovation y with its covariance S (for gates, likelihoods and the
    sensors' health)."""

    x: Array
    p: Array
    factor: Array
    residual: Array
    s: Array


def update_full(
    x: Array,
    p: Array,
    z: Array,
    sensor_positions: Array,
    noise: Array,
    linearised: Linearisation | None = None,
    converted: NDArray[np.bool_] | None = None,
) -> Update:
    """Measurement update (32)-(33) with stacked measurements, Joseph form. ``linearised``:
    h, H, the residual and R at x, when the caller has them (they are computed otherwise,
    the detections converted where ``converted`` (..., s))."""
    if linearised is None:
        linearised = stacked_linearise(x, z, sensor_positions, noise, converted)
    jac, residual, noise = linearised.jac, linearised.residual, linearised.noise
    pht = p @ jac.mT
    s = jac @ pht + noise
    gain = pht @ linalg.inv(s)
    x_new = x + (gain @ residual[..., None])[..., 0]
    i_kh = linalg.identity(x.shape[-1]) - gain @ jac
    p_new = i_kh @ p @ i_kh.mT + gain @ noise @ gain.mT
    return Update(x_new, p_new, i_kh, residual, s)


def update(
    x: Array, p: Array, z: Array, sensor_positions: Array, noise: Array
) -> tuple[Array, Array, Array]:
    """Measurement update (32)-(33) with stacked measurements; returns (x, P, I - K H)."""
    out = update_full(x, p, z, sensor_positions, noise)
    return out.x, out.p, out.factor


def normalised_innovation(residual: Array, s: Array) -> Array:
    """y^T S^-1 y (...,): chi-square with dim(y) degrees of freedom for a consistent filter."""
    return linalg.einsum("...i,...i->...", residual, linalg.solve(s, residual[..., None])[..., 0])


def innovation_distance(
    x: Array,
    p: Array,
    z: Array,
    sensor_position: Array,
    noise: Array,
    converted: NDArray[np.bool_] | None = None,
) -> Array:
    """y^T S^-1 y (...,) of one sensor's [range, bearing] (..., 2) against the prediction
    (converted to a position where ``converted``): chi-square with 2 degrees of freedom for a
    consistent filter."""
    return linearised_distance(linearise(x, z, sensor_position, noise, converted), p)


def innovation_covariance(linearised: Linearisation, p: Array) -> Array:
    """S = H P H^T + R at the linearisation of a prediction with covariance P."""
    jac = linearised.jac
    return jac @ p @ jac.mT + linearised.noise


def linearised_distance(linearised: Linearisation, p: Array) -> Array:
    """``innovation_distance`` from the linearisation at the prediction."""
    return normalised_innovation(linearised.residual, innovation_covariance(linearised, p))


def one_point_start(
    z: Array, sensor_position: Array, sigma_range: float, sigma_bearing: float, velocity_std: float
) -> tuple[Array, Array]:
    """One-point start of tracks from detections z (..., 2): position from the detection,
    velocity 0 +- velocity_std.

    The position covariance is the linearised polar-to-Cartesian one plus sigma_range^2 I,
    so that a detection at (or near) the sensor itself still gives a full-rank prior.
    """
    z = np.asarray(z, dtype=float)
    lead = z.shape[:-1]
    state = np.zeros(lead + (STATE_DIM,))
    state[..., POSITION] = position_from_range_bearing(z, sensor_position)
    cov = np.zeros(lead + (STATE_DIM, STATE_DIM))
    position_cov = polar_to_cartesian_covariance(z, sigma_range, sigma_bearing)
    cov[..., [[X], [Y]], POSITION] = position_cov + sigma_range**2 * np.eye(2)
    cov[..., VX, VX] = cov[..., VY, VY] = velocity_std**2
    return state, cov


def information_weighted_start(
    starts: list[tuple[Array, Array]], velocity_std: float
) -> tuple[Array, Array]:
    """Combine several sensors' one-point starts (state, covariance) by the information of
    their position blocks: the centralised filter's start."""
    information = sum(np.linalg.inv(cov[..., [[X], [Y]], POSITION]) for _, cov in starts)
    lead = starts[0][0].shape[:-1]
    # summed from a float zero array (an array to the type checker; 0.0 + x is 0 + x, bit for bit)
    weighted = sum(
        (
            (np.linalg.inv(cov[..., [[X], [Y]], POSITION]) @ state[..., POSITION][..., None])[
                ..., 0
            ]
            for state, cov in starts
        ),
        np.zeros(lead + (2,)),
    )
    state = np.zeros(lead + (STATE_DIM,))
    cov = np.zeros(lead + (STATE_DIM, STATE_DIM))
    position_cov = np.linalg.inv(information)
    cov[..., [[X], [Y]], POSITION] = position_cov
    state[..., POSITION] = (position_cov @ weighted[..., None])[..., 0]
    cov[..., VX, VX] = cov[..., VY, VY] = velocity_std**2
    return state, cov


class LocalEKF:
    """One sensor's EKF for one object and one run, on the functions above: the API for a
    single filter (``FusionTracker`` runs N of them over M runs on the same functions).

    After each step ``update_factor`` holds I - K H of that step (the identity when the
    sensor had no measurement or the measurement failed the gate).
    """

    def __init__(
        self,
        sensor_position: tuple[float, float],
        sigma_range: float,
        sigma_bearing: float,
        accel_std: float,
        innovation_gate: float = 0.0,
    ) -> None:
        self.sensor_position = np.array([float(sensor_position[0]), float(sensor_position[1])])
        self.noise = np.diag([float(sigma_range) ** 2, float(sigma_bearing) ** 2])
        self.accel_std, self.innovation_gate = float(accel_std), float(innovation_gate)
        self.state = np.full(STATE_DIM, np.nan)
        self.covariance = np.full((STATE_DIM, STATE_DIM), np.nan)
        self.update_factor = np.eye(STATE_DIM)
        self.gated = 0
        self.initialised = False

    def initialise(self, state: Array, covariance: Array) -> None:
        self.state = np.asarray(state, dtype=float).reshape(STATE_DIM).copy()
        self.covariance = np.asarray(covariance, dtype=float).copy()
        self.update_factor = np.eye(STATE_DIM)
        self.initialised = True

    def predict(self, dt: float) -> None:
        """Time update (30)-(31) over dt seconds on the NCV model."""
        self.state, self.covariance = predict(
            self.state, self.covariance, transition_matrix(dt), process_noise(dt, self.accel_std)
        )
        self.update_factor = np.eye(STATE_DIM)

    def update(self, measurement: Array) -> bool:
        """Measurement update (32)-(33) with z = [range, bearing] (flat or a column). Returns
        False (and leaves the filter as predicted) when the innovation fails the gate."""
        z = np.asarray(measurement, dtype=float).reshape(-1)[:2]
        if (
            self.innovation_gate > 0.0
            and innovation_distance(
                self.state, self.covariance, z, self.sensor_position, self.noise
            )
            > self.innovation_gate
        ):
            self.gated += 1
            return False
        self.state, self.covariance, self.update_factor = update(
            self.state, self.covariance, z, self.sensor_position[None, :], self.noise
        )
        return True
