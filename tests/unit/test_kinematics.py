"""Unit tests for los_robot_sim.core.kinematics (paper equation (27))."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from los_interfaces_py.measurement import wrap_angle
from los_robot_sim.core.kinematics import RobotKinematics, RobotState

PI = math.pi
DEG = PI / 180.0
angles = st.floats(-PI, PI)


# --------------------------------------------------------------------------- before the first command
def test_holds_still_until_first_command():
    """step() without a heading command keeps the start position and speed 0."""
    robot = RobotKinematics((2.0, -3.0), speed=5.0, initial_heading=0.7)
    for _ in range(5):
        state = robot.step(0.1)
    assert (state.x, state.y) == (2.0, -3.0)
    assert state.speed == 0.0
    assert state.heading == 0.7
    np.testing.assert_array_equal(state.as_state_vector(), [2.0, 0.0, -3.0, 0.0])
    assert robot.has_command is False


# --------------------------------------------------------------------------- equation (27)
@pytest.mark.parametrize(
    "speed, heading, expected",
    [
        (2.0, 0.0, (1.2, 0.0)),  # 1 + 2 * 0.1 along +x
        (2.0, PI / 2, (1.0, 0.2)),
        (5.0, math.atan2(4.0, 3.0), (1.3, 0.4)),  # 0.5 m along (0.6, 0.8)
        (-2.0, 0.0, (0.8, 0.0)),  # negative speed moves opposite to the heading
        (-5.0, math.atan2(4.0, 3.0), (0.7, -0.4)),
    ],
)
def test_one_step_moves_by_v_ts_along_heading(speed, heading, expected):
    """After apply_heading(theta), one step moves by v_R T_s (cos theta, sin theta)."""
    robot = RobotKinematics((1.0, 0.0), speed=speed)
    robot.apply_heading(heading, 0.1)
    state = robot.step(0.1)
    assert (state.x, state.y) == pytest.approx(expected, abs=1e-12)
    assert state.speed == speed
    assert state.heading == pytest.approx(heading, abs=1e-15)


@settings(max_examples=100)
@given(
    st.floats(-20.0, 20.0).filter(lambda v: abs(v) > 1e-3),
    angles,
    st.floats(0.01, 1.0),
    st.floats(-100.0, 100.0),
    st.floats(-100.0, 100.0),
)
def test_step_is_equation_27(speed, heading, ts, x0, y0):
    """Property: x(k+1) = x(k) + v cos(theta) T_s, y(k+1) = y(k) + v sin(theta) T_s."""
    robot = RobotKinematics((x0, y0), speed=speed)
    robot.apply_heading(heading, ts)
    s1 = robot.step(ts)
    s2 = robot.step(ts)
    assert s1.x == pytest.approx(x0 + speed * math.cos(heading) * ts, abs=1e-9)
    assert s1.y == pytest.approx(y0 + speed * math.sin(heading) * ts, abs=1e-9)
    assert s2.x == pytest.approx(x0 + 2 * speed * math.cos(heading) * ts, abs=1e-9)
    assert s2.y == pytest.approx(y0 + 2 * speed * math.sin(heading) * ts, abs=1e-9)


def test_step_returns_and_stores_state():
    """step() returns the new state, which is also robot.state; the heading persists between steps."""
    robot = RobotKinematics((0.0, 0.0), speed=1.0)
    robot.apply_heading(PI, 1.0)
    returned = robot.step(1.0)
    assert returned is robot.state
    assert robot.step(1.0).x == pytest.approx(-2.0)


def test_apply_heading_returns_wrapped_heading_and_keeps_position():
    """apply_heading wraps the command to (-pi, pi], returns it, and does not move the robot."""
    robot = RobotKinematics((4.0, 5.0), speed=3.0)
    assert robot.apply_heading(3 * PI / 2, 0.1) == pytest.approx(-PI / 2)
    assert (robot.state.x, robot.state.y) == (4.0, 5.0)
    assert robot.state.speed == 3.0
    assert robot.state.heading == pytest.approx(-PI / 2)


# --------------------------------------------------------------------------- turn-rate limit
def test_first_command_is_taken_without_the_limit():
    """The first command sets the heading directly even with a tight turn-rate limit."""
    robot = RobotKinematics((0.0, 0.0), speed=1.0, initial_heading=0.0, max_turn_rate=0.1)
    assert robot.apply_heading(PI / 2, 0.1) == pytest.approx(PI / 2)


def test_turn_limit_bounds_each_command():
    """With 1 rad/s and T_s = 0.1 s the heading moves at most 0.1 rad per command."""
    robot = RobotKinematics((0.0, 0.0), speed=1.0, max_turn_rate=1.0)
    robot.apply_heading(0.0, 0.1)
    assert robot.apply_heading(1.0, 0.1) == pytest.approx(0.1)
    assert robot.apply_heading(1.0, 0.1) == pytest.approx(0.2)
    assert robot.apply_heading(-1.0, 0.1) == pytest.approx(0.1)
    assert robot.apply_heading(0.15, 0.1) == pytest.approx(
        0.15
    )  # within the limit: reached exactly


def test_turn_limit_wraps_across_pi():
    """From 170 deg, a command of -170 deg turns +20 deg through 180 deg, not -340 deg."""
    robot = RobotKinematics(
        (0.0, 0.0), speed=1.0, max_turn_rate=300 * DEG
    )  # 30 deg per 0.1 s step
    robot.apply_heading(170 * DEG, 0.1)
    assert robot.apply_heading(-170 * DEG, 0.1) == pytest.approx(-170 * DEG, abs=1e-12)


def test_turn_limit_wraps_across_pi_in_small_steps():
    """At 5 deg per step, 170 deg -> -170 deg goes 175, 180, -175, -170 (always counter-clockwise)."""
    robot = RobotKinematics((0.0, 0.0), speed=1.0, max_turn_rate=50 * DEG)  # 5 deg per 0.1 s step
    robot.apply_heading(170 * DEG, 0.1)
    headings = [robot.apply_heading(-170 * DEG, 0.1) for _ in range(5)]
    for got, want in zip(headings, [175, 180, -175, -170, -170]):
        assert abs(wrap_angle(got - want * DEG)) < 1e-12, (got, want)
    assert all(-PI < h <= PI for h in headings)


def test_turn_limit_wraps_across_pi_clockwise():
    """From -170 deg, a command of 170 deg turns -20 deg (clockwise) through -180 deg."""
    robot = RobotKinematics((0.0, 0.0), speed=1.0, max_turn_rate=100 * DEG)  # 10 deg per step
    robot.apply_heading(-170 * DEG, 0.1)
    first = robot.apply_heading(170 * DEG, 0.1)
    assert abs(wrap_angle(first - PI)) < 1e-12
    assert robot.apply_heading(170 * DEG, 0.1) == pytest.approx(170 * DEG, abs=1e-12)


def test_turn_limit_scales_with_sample_time():
    """The allowed turn is max_turn_rate * sample_time."""
    robot = RobotKinematics((0.0, 0.0), speed=1.0, max_turn_rate=0.5)
    robot.apply_heading(0.0, 0.1)
    assert robot.apply_heading(2.0, 0.4) == pytest.approx(0.2)


@settings(max_examples=150)
@given(angles, angles, st.floats(0.01, 5.0), st.floats(0.01, 1.0))
def test_turn_limit_property(start, command, max_rate, ts):
    """Property: the turn is along the shorter way, at most max_turn_rate * T_s, exact if within it."""
    robot = RobotKinematics((0.0, 0.0), speed=1.0, max_turn_rate=max_rate)
    robot.apply_heading(start, ts)
    before = robot.state.heading
    after = robot.apply_heading(command, ts)
    wanted = wrap_angle(command - before)
    turned = wrap_angle(after - before)
    limit = max_rate * ts
    assert -PI < after <= PI
    assert abs(turned) <= limit + 1e-9
    if abs(wanted) <= limit:
        assert abs(wrap_angle(after - command)) < 1e-9
    else:
        assert turned == pytest.approx(math.copysign(limit, wanted), abs=1e-9)


def test_no_limit_turns_instantly():
    """Without max_turn_rate (the paper's robot) every command is taken as is."""
    robot = RobotKinematics((0.0, 0.0), speed=1.0)
    robot.apply_heading(0.0, 0.1)
    assert robot.apply_heading(3.0, 0.1) == pytest.approx(3.0)
    assert robot.apply_heading(-3.0, 0.1) == pytest.approx(-3.0)


# --------------------------------------------------------------------------- validation
@pytest.mark.parametrize("speed", [0.0, -0.0, math.nan, math.inf, -math.inf])
def test_zero_or_non_finite_speed_raises(speed):
    """v_R must be finite and non-zero."""
    with pytest.raises(ValueError):
        RobotKinematics((0.0, 0.0), speed=speed)


@pytest.mark.parametrize("rate", [0.0, -1.0, math.nan])
def test_invalid_max_turn_rate_raises(rate):
    """max_turn_rate must be > 0 or None."""
    with pytest.raises(ValueError):
        RobotKinematics((0.0, 0.0), speed=1.0, max_turn_rate=rate)


@pytest.mark.parametrize("heading", [math.nan, math.inf, -math.inf])
def test_non_finite_heading_command_raises(heading):
    """A non-finite heading command raises ValueError and leaves the robot waiting."""
    robot = RobotKinematics((0.0, 0.0), speed=1.0)
    with pytest.raises(ValueError):
        robot.apply_heading(heading, 0.1)
    assert robot.has_command is False
    assert robot.step(0.1).x == 0.0


# --------------------------------------------------------------------------- state vector
def test_as_state_vector_order_x_vx_y_vy():
    """as_state_vector is [x, vx, y, vy] with velocity = speed (cos, sin)(heading)."""
    state = RobotState(x=1.0, y=2.0, heading=math.atan2(4.0, 3.0), speed=-5.0)
    np.testing.assert_allclose(state.as_state_vector(), [1.0, -3.0, 2.0, -4.0], atol=1e-12)
    np.testing.assert_allclose(state.velocity, [-3.0, -4.0], atol=1e-12)
    np.testing.assert_array_equal(state.position, [1.0, 2.0])


def test_robot_state_vector_after_command():
    """After a command the robot's state vector carries its velocity."""
    robot = RobotKinematics((1.0, 2.0), speed=2.0)
    robot.apply_heading(PI / 2, 0.1)
    np.testing.assert_allclose(robot.step(0.5).as_state_vector(), [1.0, 0.0, 3.0, 2.0], atol=1e-12)
