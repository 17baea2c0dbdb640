"""Converted measurements close to a sensor: a range-bearing detection as a position (x, y)
with its covariance, for a linear update where the EKF's linearisation of (32) fails.

Near a sensor the range-bearing h is strongly curved across the prediction's uncertainty and
the measurement's own noise (a bearing from 1.5 m away with 0.5 m of position uncertainty
spans 0.3 rad): the EKF linearised at the prediction is then far over-confident, and the gate
starves the track (tests/unit/test_near_sensor.py). The detection converted to a position is
linear in the state (H selects x and y) and, with a precise bearing, close to Gaussian even
where the range noise is comparable to the range (a reflected draw, range |r| and bearing
+ pi, is the same point). The conversion is the unbiased one of Mo, Song, Zhou, Sun and
Bar-Shalom (1998), "Unbiased converted measurements for tracking" (IEEE TAES 34(3)): the
bearing's multiplicative bias lambda = exp(-sigma_b^2 / 2) removed from the position, and
the error's covariance averaged given the measured values (evaluating the true-value
covariance at the measured values instead under-states it for a poor bearing).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from los_interfaces_py.measurement import BEARING, RANGE, X, Y, position_from_range_bearing

Array = NDArray[np.float64]


def near(z: Array, sigma_range: Array, prediction_cov: Array, within: float) -> NDArray[np.bool_]:
    """Where the update should take the converted detection (...,): its reported range
    z[..., 0] is below ``within`` times sqrt(sigma_range^2 + tr P_pos) of the prediction
    covariance (..., d, d) (the spread across which h would be linearised); never for
    ``within`` 0."""
    if within <= 0.0:
        return np.zeros(np.shape(z)[:-1], dtype=bool)
    spread = prediction_cov[..., X, X] + prediction_cov[..., Y, Y]
    with np.errstate(invalid="ignore"):
        return np.asarray(z[..., RANGE] ** 2 < within**2 * (sigma_range**2 + spread))


def position(z: Array, sensor_position: Array, sigma_bearing: Array) -> Array:
    """The unbiased position (..., 2) of detections z (..., 2) from sensors at (..., 2): the
    range scaled by 1 / lambda, then ``measurement.position_from_range_bearing``."""
    scaled = np.stack(
        [z[..., RANGE] * np.exp(0.5 * np.asarray(sigma_bearing) ** 2), z[..., BEARING]], axis=-1
    )
    return position_from_range_bearing(scaled, sensor_position)


def covariance(z: Array, sigma_range: Array, sigma_bearing: Array) -> Array:
    """The covariance (..., 2, 2) of ``position``'s error given the measured values (Mo et
    al.'s average true covariance): the covariance at the true values,
    R = e^v (r^2 + sigma_r^2) / 2 [1 + e^-2v cos 2t, e^-2v sin 2t; ., 1 - e^-2v cos 2t]
    - r^2 [c^2, c s; c s, s^2] (v = sigma_b^2), averaged over the true values given the
    measured ones (E[r^2] = r_m^2 + sigma_r^2, E[cos 2t] = e^-2v cos 2t_m). For a small
    sigma_b it is the linearised sigma_r^2 u u^T + r^2 sigma_b^2 w w^T (u along the bearing,
    w across it)."""
    rng, bearing = z[..., RANGE], z[..., BEARING]
    v = np.asarray(sigma_bearing, dtype=float) ** 2
    var_r = np.asarray(sigma_range, dtype=float) ** 2
    outer = 0.5 * np.exp(v) * (rng**2 + 2.0 * var_r)  # E[e^v (r^2 + sigma_r^2) / 2]
    inner = 0.5 * (rng**2 + var_r)  # E[r^2 / 2]
    cos2, sin2 = np.cos(2.0 * bearing), np.sin(2.0 * bearing)
    far, near = np.exp(-4.0 * v), np.exp(-2.0 * v)
    out = np.empty(np.shape(rng) + (2, 2))
    out[..., 0, 0] = outer * (1.0 + far * cos2) - inner * (1.0 + near * cos2)
    out[..., 1, 1] = outer * (1.0 - far * cos2) - inner * (1.0 - near * cos2)
    out[..., 0, 1] = out[..., 1, 0] = (outer * far - inner * near) * sin2
    return out


def selection(d: int) -> Array:
    """H (2, d) of a converted detection: the state's x and y."""
    h = np.zeros((2, d))
    h[0, X], h[1, Y] = 1.0, 1.0
    return h
