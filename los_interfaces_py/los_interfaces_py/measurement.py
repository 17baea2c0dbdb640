"""Range-bearing measurement convention shared by the sensors and the observer.

State vectors follow the paper's order X = [x, v_x, y, v_y] (metres, metres per second,
REP-103 ``map`` frame: x east, y north, angles counter-clockwise from +x).
A measurement is z = [range, bearing]: range in metres from the sensor to the object,
bearing in radians in (-pi, pi], measured counter-clockwise from +x.
"""

from __future__ import annotations

import math
from typing import overload

import numpy as np
from numpy.typing import ArrayLike, NDArray

MEASUREMENT_DIM = 2
RANGE, BEARING = 0, 1
STATE_DIM = 4
X, VX, Y, VY = 0, 1, 2, 3


@overload
def wrap_angle(angle: float) -> float: ...
@overload
def wrap_angle(angle: ArrayLike) -> NDArray[np.float64] | float: ...
def wrap_angle(angle: ArrayLike) -> NDArray[np.float64] | float:
    """Wrap angles to the half-open interval (-pi, pi]; angles already inside are returned
    unchanged."""
    angle = np.asarray(angle, dtype=float)
    inside = (angle > -math.pi) & (angle <= math.pi)
    if inside.all():  # the usual case (a residual, a heading): the angles as they are
        return float(angle) if angle.ndim == 0 else angle.copy()
    wrapped = math.pi - np.remainder(math.pi - angle, 2.0 * math.pi)
    # np.remainder of a tiny negative number can round to 2 pi itself, giving exactly -pi.
    wrapped = np.where(wrapped <= -math.pi, wrapped + 2.0 * math.pi, wrapped)
    wrapped = np.where(inside, angle, wrapped)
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
    """Noise-free [range, bearing] (..., 2) of points (..., 2) = (x, y) seen from sensor
    positions (..., 2); leading axes broadcast."""
    points = np.asarray(position, dtype=float)[..., :2]
    sensor = np.asarray(sensor_position, dtype=float)[..., :2]
    dx, dy = points[..., 0] - sensor[..., 0], points[..., 1] - sensor[..., 1]
    return np.stack([np.hypot(dx, dy), np.arctan2(dy, dx)], axis=-1)


MIN_RANGE = 1e-6  # [m] below this range the bearing Jacobian is clamped (at the sensor itself)


def range_bearing_h(states: ArrayLike, sensor_positions: ArrayLike) -> NDArray[np.float64]:
    """h(X): [range, bearing] (..., 2) of states (..., 4) = [x, vx, y, vy] seen from sensor
    positions (..., 2); leading axes broadcast (runs, sensors)."""
    _, dx, dy = _offsets(states, sensor_positions)
    return _h(np.hypot(dx, dy), dx, dy)


def range_bearing_jacobian(
    states: ArrayLike, sensor_positions: ArrayLike, min_range: float = MIN_RANGE
) -> NDArray[np.float64]:
    """dh/dX (..., 2, d) of :func:`range_bearing_h` at ``states`` (..., d), d >= 4 (the states
    begin [x, vx, y, vy]; further components, such as a turn rate, do not enter h).

        At the sensor itself (range below ``min_range``) the bearing is undefined; the range
        is clamped there so that the Jacobian stays finite (and it stays finite for ranges far
        beyond any physical scene: the squared range overflows to inf, not to an error).
    """
    d, dx, dy = _offsets(states, sensor_positions)
    return _jacobian(np.hypot(dx, dy), dx, dy, d, min_range)


def range_bearing_h_and_jacobian(
    states: ArrayLike, sensor_positions: ArrayLike, min_range: float = MIN_RANGE
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """:func:`range_bearing_h` and :func:`range_bearing_jacobian` at once (the offsets and
    the range computed once for both)."""
    d, dx, dy = _offsets(states, sensor_positions)
    distance = np.hypot(dx, dy)
    return _h(distance, dx, dy), _jacobian(distance, dx, dy, d, min_range)


def _offsets(
    states: ArrayLike, sensor_positions: ArrayLike
) -> tuple[int, NDArray[np.float64], NDArray[np.float64]]:
    """(d, x - x_s, y - y_s) of states (..., d) and sensor positions (..., 2)."""
    states = np.asarray(states, dtype=float)
    sensor_positions = np.asarray(sensor_positions, dtype=float)
    dx = states[..., X] - sensor_positions[..., 0]
    dy = states[..., Y] - sensor_positions[..., 1]
    return states.shape[-1], dx, dy


def _h(distance: NDArray[np.float64], dx: NDArray[np.float64], dy: NDArray[np.float64]):
    h = np.empty(dx.shape + (MEASUREMENT_DIM,))
    h[..., RANGE] = distance
    np.arctan2(dy, dx, out=h[..., BEARING])
    return h


def _jacobian(
    distance: NDArray[np.float64],
    dx: NDArray[np.float64],
    dy: NDArray[np.float64],
    d: int,
    min_range: float,
) -> NDArray[np.float64]:
    rng = np.maximum(distance, min_range)
    with np.errstate(over="ignore"):
        rng2 = rng**2
    jac = np.zeros(dx.shape + (MEASUREMENT_DIM, d))
    jac[..., RANGE, X] = dx / rng
    jac[..., RANGE, Y] = dy / rng
    jac[..., BEARING, X] = -dy / rng2
    jac[..., BEARING, Y] = dx / rng2
    return jac


def state_range_bearing(state: ArrayLike, sensor_position: ArrayLike) -> NDArray[np.float64]:
    """h(X) of one state as a 2x1 column vector (filterpy's convention)."""
    state = np.asarray(state, dtype=float).reshape(-1)
    return range_bearing_h(state, np.asarray(sensor_position, dtype=float)[:2]).reshape(
        MEASUREMENT_DIM, 1
    )


def state_range_bearing_jacobian(
    state: ArrayLike, sensor_position: ArrayLike, min_range: float = MIN_RANGE
) -> NDArray[np.float64]:
    """dh/dX (2x4) of one state: :func:`range_bearing_jacobian` without leading axes."""
    state = np.asarray(state, dtype=float).reshape(-1)
    return range_bearing_jacobian(state, np.asarray(sensor_position, dtype=float)[:2], min_range)


def range_bearing_residual(measured: ArrayLike, predicted: ArrayLike) -> NDArray[np.float64]:
    """z - h(x) for stacked [range, bearing, range, bearing, ...] vectors: the last axis, or a
    column vector (d, 1) as filterpy passes it.

    Every bearing entry (odd index) is wrapped to (-pi, pi] so that a target seen at
    bearing +179 deg and predicted at -179 deg gives a residual of -2 deg, not +358 deg.
    """
    residual = np.asarray(measured, dtype=float) - np.asarray(predicted, dtype=float)
    column = residual.ndim == 2 and residual.shape[1] == 1
    flat = residual[:, 0] if column else residual
    flat[..., BEARING::MEASUREMENT_DIM] = wrap_angle(flat[..., BEARING::MEASUREMENT_DIM])
    return residual


def _measurements(measurement: ArrayLike) -> NDArray[np.float64]:
    """[range, bearing] along the last axis; a (2, 1) column (filterpy's layout) is one row."""
    z = np.asarray(measurement, dtype=float)
    return z[:, 0] if z.shape == (MEASUREMENT_DIM, 1) else z


def position_from_range_bearing(
    measurement: ArrayLike, sensor_position: ArrayLike
) -> NDArray[np.float64]:
    """Invert [range, bearing] measurements (..., 2) to (x, y) positions (..., 2)."""
    z = _measurements(measurement)
    sensor = np.asarray(sensor_position, dtype=float)[..., :2]
    rng, bearing = z[..., RANGE], z[..., BEARING]
    return np.stack(
        [sensor[..., 0] + rng * np.cos(bearing), sensor[..., 1] + rng * np.sin(bearing)], axis=-1
    )


def polar_to_cartesian_covariance(
    measurement: ArrayLike, sigma_range: ArrayLike, sigma_bearing: ArrayLike
) -> NDArray[np.float64]:
    """Linearised (..., 2, 2) covariance of the (x, y) positions obtained from noisy
    [range, bearing] measurements (..., 2)."""
    z = _measurements(measurement)
    rng, bearing = z[..., RANGE], z[..., BEARING]
    c, s = np.cos(bearing), np.sin(bearing)
    jac = np.stack([np.stack([c, -rng * s], axis=-1), np.stack([s, rng * c], axis=-1)], axis=-2)
    noise = np.zeros(np.shape(rng) + (2, 2))
    noise[..., 0, 0] = np.asarray(sigma_range, dtype=float) ** 2
    noise[..., 1, 1] = np.asarray(sigma_bearing, dtype=float) ** 2
    return jac @ noise @ np.swapaxes(jac, -1, -2)
