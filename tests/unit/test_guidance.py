"""LOS guidance law (6), branches (12) and (26), saturation and the correction gain."""

import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from los_observer.observer.core.guidance import los_heading_batch


def heading_one_run(
    observer, robot_position, target_position, target_velocity, robot_speed, correction_gain=0.0
):
    """One run's command of the core's law ``los_heading_batch``; ValueError on inputs it
    rejects (``valid`` False, or a speed it refuses)."""
    target = [[target_position[0], target_velocity[0], target_position[1], target_velocity[1]]]
    batch = los_heading_batch(
        observer,
        np.asarray(robot_position, dtype=float)[None, :2],
        target,
        robot_speed,
        correction_gain,
    )
    if not batch.valid[0]:
        raise ValueError("the law cannot use these inputs")
    return batch.run(0)


def radial_speed(cmd):
    """v_R cos(theta_R - sigma_R): the robot's speed outward along its LOS."""
    return cmd.robot_speed * math.cos(cmd.heading - cmd.sigma_robot)


def test_hand_value_positive_speed_law_12():
    # sigma = 0, r_R = 10, r_T = 20, v_T = 2 heading +y, v_R = 4: a = (2 * 10) / (4 * 20) = 0.25.
    cmd = heading_one_run((0, 0), (10, 0), (20, 0), (0, 2), 4.0)
    assert cmd.sin_argument == pytest.approx(0.25)
    assert cmd.heading == pytest.approx(math.asin(0.25))
    assert not cmd.saturated


def test_hand_value_negative_speed_law_26_moves_the_same_way():
    cmd = heading_one_run((0, 0), (10, 0), (20, 0), (0, 2), -4.0)
    assert cmd.heading == pytest.approx(
        math.pi - math.asin(-0.25) - 2 * math.pi
    )  # wrapped to (-pi, pi]
    velocity = -4.0 * np.array([math.cos(cmd.heading), math.sin(cmd.heading)])
    expected = 4.0 * np.array([math.cos(math.asin(0.25)), math.sin(math.asin(0.25))])
    np.testing.assert_allclose(velocity, expected, atol=1e-12)


def test_robot_at_the_observer_heads_along_the_target_los():
    """Example 6.2b: r_R = 0, the robot's own LOS angle is undefined."""
    sigma = math.atan2(-189, 310)
    cmd = heading_one_run((0, 0), (0, 0), (310, -189), (0, 6), -9.0)
    assert cmd.sigma_robot == pytest.approx(sigma)
    assert cmd.sin_argument == 0.0
    assert cmd.heading == pytest.approx(sigma + math.pi)  # sigma < 0, so already in (-pi, pi]
    assert radial_speed(cmd) == pytest.approx(9.0)


def test_saturation_flag_when_assumption_3_1_fails():
    # Robot almost at the target's range, target faster than the robot, moving across the LOS.
    cmd = heading_one_run((0, 0), (19.9, 0), (20, 0), (0, 10), 4.0)
    assert cmd.saturated and abs(cmd.sin_argument) > 1
    assert cmd.heading == pytest.approx(math.pi / 2)  # asin(1): clipped, finite


@settings(max_examples=300, deadline=None)
@given(
    sigma=st.floats(-math.pi, math.pi),
    r_target=st.floats(1.0, 2000.0),
    robot_fraction=st.floats(0.0, 0.999),
    v_target=st.floats(0.05, 20.0),
    speed_ratio=st.floats(1.001, 20.0),
    negative=st.booleans(),
    theta_target=st.floats(-math.pi, math.pi),
)
def test_radial_speed_is_positive_and_los_rates_match(
    sigma, r_target, robot_fraction, v_target, speed_ratio, negative, theta_target
):
    """Theorem 3.1's premise: on the LOS, both branches move the robot outward toward the
    target."""
    v_robot = (-1 if negative else 1) * speed_ratio * v_target
    direction = np.array([math.cos(sigma), math.sin(sigma)])
    r_robot = robot_fraction * r_target
    target_velocity = v_target * np.array([math.cos(theta_target), math.sin(theta_target)])
    cmd = heading_one_run(
        (0, 0), r_robot * direction, r_target * direction, target_velocity, v_robot
    )
    assert not cmd.saturated
    assert radial_speed(cmd) > 0
    if r_robot > 1e-3:
        robot_rate = v_robot * math.sin(cmd.heading - cmd.sigma_robot) / r_robot
        target_rate = v_target * math.sin(theta_target - cmd.sigma_target) / r_target
        assert robot_rate == pytest.approx(target_rate, rel=1e-6, abs=1e-9)


@settings(max_examples=200, deadline=None)
@given(offset=st.floats(-0.2, 0.2), gain=st.floats(0.1, 2.0), negative=st.booleans())
def test_correction_gain_turns_the_robot_toward_the_los(offset, gain, negative):
    assume(abs(offset) > 1e-3)
    v_robot = -8.0 if negative else 8.0
    robot = 50.0 * np.array([math.cos(offset), math.sin(offset)])
    plain = heading_one_run((0, 0), robot, (100, 0), (0, 0), v_robot, 0.0)
    corrected = heading_one_run((0, 0), robot, (100, 0), (0, 0), v_robot, gain)
    # Angular rate of the robot about the observer: r sigma_R' = v_R sin(theta_R - sigma_R).
    rate_plain = v_robot * math.sin(plain.heading - plain.sigma_robot)
    rate_corrected = v_robot * math.sin(corrected.heading - corrected.sigma_robot)
    assert rate_plain == pytest.approx(0.0, abs=1e-12)  # the paper's law only matches rates
    assert math.copysign(1, rate_corrected) == math.copysign(1, -offset)  # back toward sigma_T = 0


@pytest.mark.parametrize(
    "bad",
    [
        dict(robot_speed=0.0),
        dict(robot_speed=math.nan),
        dict(target_velocity=(math.inf, 0)),
        dict(target_position=(0, 0)),
    ],
)
def test_invalid_inputs_raise_value_error(bad):
    args = dict(
        observer=(0, 0),
        robot_position=(1, 0),
        target_position=(10, 0),
        target_velocity=(0, 1),
        robot_speed=2.0,
    )
    args.update(bad)
    with pytest.raises(ValueError):
        heading_one_run(**args)
