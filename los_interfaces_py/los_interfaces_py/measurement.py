"""Range-bearing measurement convention shared by the sensors and the observer.

State vectors follow the paper's order X = [x, v_x, y, v_y] (metres, metres per second,
REP-103 ``map`` frame: x east, y north, angles counter-clockwise from +x).
A measurement is z = [range, bearing]: range in metres from the sensor to the object,
bearing in radians in (-pi, pi], measured counter-clockwise from +x.
"""
from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

MEASUREMENT_DIM = 2
RANGE, BEARING = 0, 1
STATE_DIM = 4
X, VX, Y, VY = 0, 1, 2, 3


def wrap_angle(angle: ArrayLike) -> NDArray[np.float64] | float:
    """Wrap angles to the half-open interval (-pi, pi]; angles already inside are returned unchanged."""
    angle = np.asarray(angle, dtype=float)
    wrapped = math.pi - np.remainder(math.pi - angle, 2.0 * math.pi)
    # np.remainder of a tiny negative number can round to 2 pi itself, giving exactly -pi.
    wrapped = np.where(wrapped <= -math.pi, wrapped + 2.0 * math.pi, wrapped)
    wrapped = np.where((angle > -math.pi) & (angle <= math.pi), angle, wrapped)
    return float(wrapped) if np.ndim(wrapped) == 0 else wrapped


def measurement_problem(rng: float, bearing: float, max_range: float = math.inf) -> str | None:
    """Why a [range, bearing] detection is unusable (non-finite, negative range, a range above
    ``max_range``, bearing outside (-pi, pi]), or None when it is fine."""
    if not (math.isfinite(rng) and math.isfinite(bearing)):
        return "not finite"
    if rng < 0.0:
        return "negative range"
    if rng > max_range:
        return "range above max_range"
    if not -math.pi < bearing <= math.pi:
        return "bearing outside (-pi, pi]"
    return None


def range_bearing(position: ArrayLike, sensor_position: ArrayLike) -> NDArray[np.float64]:
    """Noise-free [range, bearing] of a point ``position`` (x, y) seen from ``sensor_position``."""
    dx, dy = np.asarray(position, dtype=float)[:2] - np.asarray(sensor_position, dtype=float)[:2]
    return np.array([math.hypot(dx, dy), math.atan2(dy, dx)])


def state_range_bearing(state: ArrayLike, sensor_position: ArrayLike) -> NDArray[np.float64]:
    """h(X): [range, bearing] column vector (2x1) of state X = [x, vx, y, vy] from a sensor."""
    state = np.asarray(state, dtype=float).reshape(-1)
    return range_bearing((state[X], state[Y]), sensor_position).reshape(MEASUREMENT_DIM, 1)


def state_range_bearing_jacobian(state: ArrayLike, sensor_position: ArrayLike,
                                 min_range: float = 1e-6) -> NDArray[np.float64]:
    """Jacobian dh/dX (2x4) of :func:`state_range_bearing` at ``state``.

    At the sensor itself (range below ``min_range``) the bearing is undefined; the range
    is clamped there so that the Jacobian stays finite.
    """
    state = np.asarray(state, dtype=float).reshape(-1)
    sx, sy = np.asarray(sensor_position, dtype=float)[:2]
    dx, dy = state[X] - sx, state[Y] - sy
    rng = max(math.hypot(dx, dy), min_range)
    # rng**2 as before (the recorded bags replay bit for bit; rng * rng differs in the last bit for
    # about 1 value in 1000), but a float power raises OverflowError beyond ~1.3e154 m.
    rng2 = rng**2 if rng < 1e150 else math.inf
    jac = np.zeros((MEASUREMENT_DIM, STATE_DIM))
    jac[RANGE, X] = dx / rng
    jac[RANGE, Y] = dy / rng
    jac[BEARING, X] = -dy / rng2
    jac[BEARING, Y] = dx / rng2
    return jac


def range_bearing_residual(measured: ArrayLike, predicted: ArrayLike) -> NDArray[np.float64]:
    """z - h(x) for stacked [range, bearing, range, bearing, ...] column vectors.

    Every bearing entry (odd index) is wrapped to (-pi, pi] so that a target seen at
    bearing +179 deg and predicted at -179 deg gives a residual of -2 deg, not +358 deg.
    """
    residual = np.asarray(measured, dtype=float) - np.asarray(predicted, dtype=float)
    flat = residual.reshape(-1)
    flat[BEARING::MEASUREMENT_DIM] = wrap_angle(flat[BEARING::MEASUREMENT_DIM])
    return flat.reshape(residual.shape)


def position_from_range_bearing(measurement: ArrayLike, sensor_position: ArrayLike) -> NDArray[np.float64]:
    """Invert a [range, bearing] measurement to an (x, y) position."""
    rng, bearing = np.asarray(measurement, dtype=float).reshape(-1)[:2]
    sx, sy = np.asarray(sensor_position, dtype=float)[:2]
    return np.array([sx + rng * math.cos(bearing), sy + rng * math.sin(bearing)])


def polar_to_cartesian_covariance(measurement: ArrayLike, sigma_range: float,
                                  sigma_bearing: float) -> NDArray[np.float64]:
    """Linearised 2x2 covariance of the (x, y) position obtained from a noisy [range, bearing]."""
    rng, bearing = np.asarray(measurement, dtype=float).reshape(-1)[:2]
    c, s = math.cos(bearing), math.sin(bearing)
    jac = np.array([[c, -rng * s], [s, rng * c]])
    return jac @ np.diag([sigma_range**2, sigma_bearing**2]) @ jac.T
