"""Unit tests for los_interfaces_py.measurement (range-bearing convention)."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from los_interfaces_py.measurement import (
    polar_to_cartesian_covariance,
    position_from_range_bearing,
    range_bearing,
    range_bearing_residual,
    state_range_bearing,
    state_range_bearing_jacobian,
    wrap_angle,
)

PI = math.pi
coord = st.floats(min_value=-1e3, max_value=1e3, allow_nan=False, allow_infinity=False)
velocity = st.floats(min_value=-50.0, max_value=50.0, allow_nan=False, allow_infinity=False)


# --------------------------------------------------------------------------- wrap_angle
@pytest.mark.parametrize(
    "angle, expected",
    [
        (0.0, 0.0),
        (PI, PI),  # the closed end stays
        (-PI, PI),  # the open end maps to the closed one
        (3 * PI, PI),
        (-3 * PI, PI),
        (2 * PI, 0.0),
        (PI / 2 + 2 * PI, PI / 2),
        (-PI / 2 - 4 * PI, -PI / 2),
        (1.5 * PI, -0.5 * PI),
    ],
)
def test_wrap_angle_hand_values(angle, expected):
    """Hand values, including both ends of (-pi, pi]."""
    assert wrap_angle(angle) == pytest.approx(expected, abs=1e-12)


def test_wrap_angle_pi_is_exactly_pi_and_minus_pi_is_not_kept():
    """pi maps to exactly pi, -pi to exactly pi (never to -pi)."""
    assert wrap_angle(PI) == PI
    assert wrap_angle(-PI) == PI


def test_wrap_angle_scalar_returns_float_and_array_returns_array():
    """A scalar gives a Python float; an array gives an element-wise wrapped array."""
    assert isinstance(wrap_angle(1.0), float)
    out = wrap_angle(np.array([-PI, 0.0, 3 * PI, -2.5 * PI]))
    assert isinstance(out, np.ndarray) and out.shape == (4,)
    np.testing.assert_allclose(out, [PI, 0.0, PI, -0.5 * PI], atol=1e-12)


@settings(max_examples=200)
@given(st.floats(min_value=-1e4, max_value=1e4, allow_nan=False))
def test_wrap_angle_in_range_and_differs_by_multiple_of_two_pi(angle):
    """Property: result in (-pi, pi] and result - angle is a whole multiple of 2 pi."""
    wrapped = wrap_angle(angle)
    assert -PI < wrapped <= PI
    turns = (wrapped - angle) / (2 * PI)
    assert turns == pytest.approx(round(turns), abs=1e-9 * max(1.0, abs(angle)))


@settings(max_examples=100)
@given(st.floats(min_value=-PI + 1e-12, max_value=PI))
def test_wrap_angle_identity_inside_interval(angle):
    """Angles already in (-pi, pi] are returned unchanged (up to rounding).

    The lower bound stays 1e-12 clear of -pi: wrap_angle(nextafter(-pi, 0)) rounds to +pi
    (congruent, but not the identity) -- noted in the report, not asserted here.
    """
    assert wrap_angle(angle) == pytest.approx(angle, abs=1e-12)


def test_wrap_angle_just_above_pi_stays_in_half_open_interval():
    """An angle one ulp above pi must wrap into (-pi, pi] (to ~pi), never to -pi."""
    wrapped = wrap_angle(np.nextafter(PI, 4.0))
    assert -PI < wrapped <= PI


# --------------------------------------------------------------------------- range_bearing
def test_range_bearing_from_origin_hand_value():
    """(3, 4) seen from the origin: range 5, bearing atan2(4, 3)."""
    np.testing.assert_allclose(
        range_bearing((3.0, 4.0), (0.0, 0.0)), [5.0, math.atan2(4.0, 3.0)], rtol=1e-15
    )


def test_range_bearing_from_non_origin_sensor_hand_value():
    """(4, 6) seen from (1, 2) is the same 3-4-5 triangle; (-2, -2) from (1, 2) is (5, atan2(-4, -3))."""
    np.testing.assert_allclose(
        range_bearing((4.0, 6.0), (1.0, 2.0)), [5.0, math.atan2(4.0, 3.0)], rtol=1e-15
    )
    np.testing.assert_allclose(
        range_bearing((-2.0, -2.0), (1.0, 2.0)), [5.0, math.atan2(-4.0, -3.0)], rtol=1e-15
    )


@pytest.mark.parametrize(
    "point, bearing",
    [((1.0, 0.0), 0.0), ((0.0, 2.0), PI / 2), ((-3.0, 0.0), PI), ((0.0, -4.0), -PI / 2)],
)
def test_range_bearing_axes_counter_clockwise_from_plus_x(point, bearing):
    """Bearing is counter-clockwise from +x; due west is +pi (inside (-pi, pi])."""
    rng, brg = range_bearing(point, (0.0, 0.0))
    assert rng == pytest.approx(math.hypot(*point))
    assert brg == pytest.approx(bearing, abs=1e-15)


# --------------------------------------------------------------------------- state_range_bearing
def test_state_range_bearing_is_2x1_column_and_ignores_velocity():
    """h(X) for X = [x, vx, y, vy] is a (2, 1) column using x and y only."""
    z = state_range_bearing([3.0, 100.0, 4.0, -7.0], (0.0, 0.0))
    assert z.shape == (2, 1)
    np.testing.assert_allclose(z[:, 0], [5.0, math.atan2(4.0, 3.0)], rtol=1e-15)
    z_col = state_range_bearing(np.array([[4.0], [0.0], [6.0], [0.0]]), (1.0, 2.0))
    assert z_col.shape == (2, 1)
    np.testing.assert_allclose(z_col[:, 0], [5.0, math.atan2(4.0, 3.0)], rtol=1e-15)


# --------------------------------------------------------------------------- Jacobian
def _numerical_jacobian(state, sensor, step):
    jac = np.zeros((2, 4))
    for j in range(4):
        dp = np.array(state, dtype=float)
        dm = np.array(state, dtype=float)
        dp[j] += step
        dm[j] -= step
        diff = state_range_bearing(dp, sensor)[:, 0] - state_range_bearing(dm, sensor)[:, 0]
        diff[1] = wrap_angle(diff[1])
        jac[:, j] = diff / (2 * step)
    return jac


def test_jacobian_hand_value():
    """At (3, 4) from the origin: d r = [3/5, 0, 4/5, 0], d bearing = [-4/25, 0, 3/25, 0]."""
    jac = state_range_bearing_jacobian([3.0, 1.0, 4.0, 2.0], (0.0, 0.0))
    np.testing.assert_allclose(
        jac, [[0.6, 0.0, 0.8, 0.0], [-4 / 25, 0.0, 3 / 25, 0.0]], rtol=1e-14
    )


@settings(max_examples=150)
@given(coord, velocity, coord, velocity, coord, coord)
def test_jacobian_matches_central_difference(x, vx, y, vy, sx, sy):
    """Property: analytic dh/dX equals a central-difference Jacobian away from the sensor."""
    rng = math.hypot(x - sx, y - sy)
    if rng < 1e-1:
        return
    state = [x, vx, y, vy]
    analytic = state_range_bearing_jacobian(state, (sx, sy))
    numeric = _numerical_jacobian(state, (sx, sy), step=1e-5 * rng)
    assert analytic.shape == (2, 4)
    # Range row entries are O(1), bearing row entries O(1/r).
    np.testing.assert_allclose(numeric[0], analytic[0], rtol=1e-6, atol=1e-6)
    np.testing.assert_allclose(numeric[1], analytic[1], rtol=1e-6, atol=1e-6 / rng)
    np.testing.assert_array_equal(analytic[:, [1, 3]], 0.0)


def test_jacobian_at_sensor_is_finite():
    """At the sensor itself the range is clamped, so the Jacobian stays finite."""
    jac = state_range_bearing_jacobian([2.0, 1.0, -3.0, 1.0], (2.0, -3.0))
    assert np.all(np.isfinite(jac))


# --------------------------------------------------------------------------- residual
def test_residual_wraps_bearing_across_pi():
    """Measured 179 deg, predicted -179 deg: residual is -2 deg (measured lies 2 deg clockwise)."""
    res = range_bearing_residual([[10.0], [math.radians(179.0)]], [[9.5], [math.radians(-179.0)]])
    assert res.shape == (2, 1)
    assert res[0, 0] == pytest.approx(0.5)
    assert res[1, 0] == pytest.approx(math.radians(-2.0), abs=1e-12)


def test_residual_stacked_4x1_wraps_odd_indices_only():
    """Stacked [r1, b1, r2, b2]: bearings wrapped, range differences larger than pi left alone."""
    measured = np.array([[20.0], [math.radians(179.0)], [5.0], [math.radians(-179.0)]])
    predicted = np.array([[5.0], [math.radians(-179.0)], [20.0], [math.radians(179.0)]])
    res = range_bearing_residual(measured, predicted)
    assert res.shape == (4, 1)
    np.testing.assert_allclose(
        res[:, 0], [15.0, math.radians(-2.0), -15.0, math.radians(2.0)], atol=1e-12
    )


def test_residual_accepts_flat_vectors_and_does_not_modify_inputs():
    """1-D inputs work too and the inputs are not changed in place."""
    measured = np.array([7.0, 3.0, 7.0, -3.0])
    predicted = np.array([0.0, -3.0, 0.0, 3.0])
    before = measured.copy(), predicted.copy()
    res = range_bearing_residual(measured, predicted)
    np.testing.assert_allclose(res, [7.0, 6.0 - 2 * PI, 7.0, 2 * PI - 6.0], atol=1e-12)
    np.testing.assert_array_equal(measured, before[0])
    np.testing.assert_array_equal(predicted, before[1])


# --------------------------------------------------------------------------- inverse and covariance
@settings(max_examples=150)
@given(coord, coord, coord, coord)
def test_position_from_range_bearing_inverts_range_bearing(x, y, sx, sy):
    """Property: position_from_range_bearing(range_bearing(p, s), s) == p."""
    point = np.array([x, y])
    back = position_from_range_bearing(range_bearing(point, (sx, sy)), (sx, sy))
    np.testing.assert_allclose(
        back, point, rtol=0, atol=1e-9 * max(1.0, abs(x), abs(y), abs(sx), abs(sy))
    )


def test_position_from_range_bearing_hand_value():
    """Range 2 at bearing 90 deg from (1, 1) is (1, 3); accepts a (2, 1) column."""
    np.testing.assert_allclose(
        position_from_range_bearing([[2.0], [PI / 2]], (1.0, 1.0)), [1.0, 3.0], atol=1e-15
    )


def test_polar_covariance_at_bearing_zero():
    """At bearing 0: diag(sigma_r^2, r^2 sigma_b^2)."""
    cov = polar_to_cartesian_covariance([10.0, 0.0], sigma_range=2.0, sigma_bearing=0.01)
    np.testing.assert_allclose(cov, [[4.0, 0.0], [0.0, 100.0 * 1e-4]], atol=1e-15)


def test_polar_covariance_at_bearing_ninety_degrees():
    """At bearing 90 deg the range and cross-range axes swap: diag(r^2 sigma_b^2, sigma_r^2)."""
    cov = polar_to_cartesian_covariance([10.0, PI / 2], sigma_range=2.0, sigma_bearing=0.01)
    np.testing.assert_allclose(cov, [[0.01, 0.0], [0.0, 4.0]], atol=1e-14)


@settings(max_examples=100)
@given(st.floats(0.0, 1e3), st.floats(-PI, PI), st.floats(0.0, 10.0), st.floats(0.0, 0.5))
def test_polar_covariance_symmetric_with_rotation_invariant_trace(rng, bearing, sr, sb):
    """Property: symmetric, PSD, trace = sigma_r^2 + r^2 sigma_b^2 whatever the bearing."""
    cov = polar_to_cartesian_covariance([rng, bearing], sr, sb)
    np.testing.assert_allclose(cov, cov.T, atol=1e-12)
    scale = sr**2 + rng**2 * sb**2
    assert np.trace(cov) == pytest.approx(scale, rel=1e-9, abs=1e-12)
    assert np.min(np.linalg.eigvalsh(cov)) >= -1e-9 * max(1.0, scale)


def test_measurement_problem_names_each_kind_of_bad_detection():
    from los_interfaces_py.measurement import measurement_problem

    assert measurement_problem(10.0, 0.5) is None
    assert measurement_problem(0.0, math.pi) is None
    assert measurement_problem(float("nan"), 0.0) == "not finite"
    assert measurement_problem(1.0, float("inf")) == "not finite"
    assert measurement_problem(-0.1, 0.0) == "negative range"
    assert measurement_problem(1.0, -math.pi) == "bearing outside (-pi, pi]"
    assert measurement_problem(1.0, 3.5) == "bearing outside (-pi, pi]"
    assert measurement_problem(1e160, 0.5) is None  # no bound by default
    assert measurement_problem(1e160, 0.5, max_range=1e6) == "range above max_range"
    assert measurement_problem(1e6, 0.5, max_range=1e6) is None
