"""Unit tests for los_target_sim.core.motion (target motion models)."""

import inspect
import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from los_interfaces_py import scenario as sc
from los_interfaces_py.measurement import wrap_angle
from los_interfaces_py.scenario import MOTION_SETTINGS, MotionSpec
from los_target_sim.core.motion import (
    MOTION_MODELS,
    CircleMotion,
    MotionState,
    StraightMotion,
    TimeVaryingHeadingMotion,
    WaypointMotion,
    make_motion,
)

PI = math.pi
TRACK = Path(__file__).resolve().parents[1] / "data" / "recorded_track.csv"


def assert_same_angle(a, b, tol=1e-9):
    assert abs(wrap_angle(a - b)) < tol, (a, b)


# --------------------------------------------------------------------------- MotionState
def test_motion_state_vectors_in_paper_order():
    """as_state_vector is [x, vx, y, vy]; position, velocity and speed are consistent."""
    s = MotionState(t=1.0, x=1.0, y=2.0, vx=3.0, vy=4.0, heading=0.3)
    np.testing.assert_array_equal(s.as_state_vector(), [1.0, 3.0, 2.0, 4.0])
    np.testing.assert_array_equal(s.position, [1.0, 2.0])
    np.testing.assert_array_equal(s.velocity, [3.0, 4.0])
    assert s.speed == 5.0


# --------------------------------------------------------------------------- circle
def _circle(clockwise):
    return CircleMotion(
        centre=(40.0, 50.0), radius=10.0, initial_phase=0.0, clockwise=clockwise, speed=2.0
    )


def test_circle_quarter_period_counter_clockwise():
    """ccw from (50, 50) about (40, 50): after a quarter period (pi r / 2v) it is at (40, 60),
    heading -x."""
    quarter = 2 * PI * 10.0 / 2.0 / 4.0
    s = _circle(False).state(quarter)
    assert (s.x, s.y) == pytest.approx((40.0, 60.0), abs=1e-9)
    assert (s.vx, s.vy) == pytest.approx((-2.0, 0.0), abs=1e-9)
    assert_same_angle(s.heading, PI)


def test_circle_quarter_period_clockwise():
    """cw from (50, 50) about (40, 50): after a quarter period it is at (40, 40), heading -x."""
    quarter = 2 * PI * 10.0 / 2.0 / 4.0
    s = _circle(True).state(quarter)
    assert (s.x, s.y) == pytest.approx((40.0, 40.0), abs=1e-9)
    assert (s.vx, s.vy) == pytest.approx((-2.0, 0.0), abs=1e-9)
    assert_same_angle(s.heading, PI)


def test_circle_start_and_initial_headings():
    """Both directions start at centre + r (phase 0); ccw heads +y, cw heads -y."""
    ccw, cw = _circle(False).state(0.0), _circle(True).state(0.0)
    assert (ccw.x, ccw.y) == (50.0, 50.0) and (cw.x, cw.y) == (50.0, 50.0)
    assert (ccw.vx, ccw.vy) == pytest.approx((0.0, 2.0), abs=1e-12)
    assert (cw.vx, cw.vy) == pytest.approx((0.0, -2.0), abs=1e-12)


def test_circle_initial_phase_sets_start():
    """initial_phase = pi/2 starts at the top of the circle."""
    s = CircleMotion((1.0, 2.0), 3.0, PI / 2, False, 1.0).state(0.0)
    assert (s.x, s.y) == pytest.approx((1.0, 5.0), abs=1e-12)


@settings(max_examples=100)
@given(st.floats(0.0, 500.0), st.booleans())
def test_circle_on_circle_constant_speed_heading_perpendicular(t, clockwise):
    """Property: on the circle, speed constant, velocity perpendicular to the radius, sense of
    turn."""
    motion = _circle(clockwise)
    s = motion.state(t)
    rx, ry = s.x - 40.0, s.y - 50.0
    assert math.hypot(rx, ry) == pytest.approx(10.0, rel=1e-12)
    assert s.speed == pytest.approx(2.0, rel=1e-12)
    assert rx * s.vx + ry * s.vy == pytest.approx(0.0, abs=1e-9)
    assert (s.vx, s.vy) == pytest.approx(
        (2.0 * math.cos(s.heading), 2.0 * math.sin(s.heading)), abs=1e-12
    )
    # z-component of r x v: positive for counter-clockwise, negative for clockwise (angular
    # rate sign)
    cross = rx * s.vy - ry * s.vx
    assert cross == pytest.approx(-20.0 if clockwise else 20.0, rel=1e-9)


def test_circle_clockwise_has_negative_angular_rate():
    """The polar angle about the centre decreases over time when clockwise, increases otherwise."""
    for clockwise, sign in ((True, -1.0), (False, 1.0)):
        motion = _circle(clockwise)
        a0 = math.atan2(motion.state(1.0).y - 50.0, motion.state(1.0).x - 40.0)
        a1 = math.atan2(motion.state(1.1).y - 50.0, motion.state(1.1).x - 40.0)
        assert wrap_angle(a1 - a0) == pytest.approx(sign * 2.0 * 0.1 / 10.0, rel=1e-9)


@pytest.mark.parametrize("radius, speed", [(0.0, 1.0), (-1.0, 1.0), (1.0, 0.0), (1.0, -1.0)])
def test_circle_rejects_non_positive_radius_or_speed(radius, speed):
    """radius and speed must be > 0."""
    with pytest.raises(ValueError):
        CircleMotion((0.0, 0.0), radius, 0.0, False, speed)


# --------------------------------------------------------------------------- straight
def test_straight_hand_values():
    """From (1, 2) heading 90 deg at 3 m/s: (1, 14) after 4 s; heading 180 deg: (-11, 2)."""
    s = StraightMotion((1.0, 2.0), PI / 2, 3.0).state(4.0)
    assert (s.x, s.y) == pytest.approx((1.0, 14.0), abs=1e-12)
    assert (s.vx, s.vy) == pytest.approx((0.0, 3.0), abs=1e-12)
    assert s.heading == PI / 2 and s.t == 4.0
    s = StraightMotion((1.0, 2.0), PI, 3.0).state(4.0)
    assert (s.x, s.y) == pytest.approx((-11.0, 2.0), abs=1e-12)


def test_straight_diagonal_hand_value():
    """Heading atan2(4, 3) at 5 m/s moves (3, 4) per second."""
    s = StraightMotion((0.0, 0.0), math.atan2(4.0, 3.0), 5.0).state(2.0)
    assert (s.x, s.y, s.vx, s.vy) == pytest.approx((6.0, 8.0, 3.0, 4.0), abs=1e-12)


# --------------------------------------------------------------------------- time-varying heading
TVH = dict(
    start=(160.0, 160.0),
    speed=4.0,
    heading0=1.2,
    amplitude=0.8,
    angular_frequency=0.1,
    heading_rate=0.01,
)


@pytest.mark.parametrize("t", [0.0, 0.5, 3.0, 17.25, 123.4])
def test_time_varying_heading_formula(t):
    """theta(t) = heading0 + amplitude sin(w t) + heading_rate t, and the state's heading is
    theta(t)."""
    motion = TimeVaryingHeadingMotion(**TVH)
    expected = 1.2 + 0.8 * math.sin(0.1 * t) + 0.01 * t
    assert motion.heading(t) == pytest.approx(expected, abs=1e-12)
    s = motion.state(t)
    assert_same_angle(s.heading, expected)
    assert (s.vx, s.vy) == pytest.approx(
        (4.0 * math.cos(expected), 4.0 * math.sin(expected)), abs=1e-12
    )


def test_time_varying_heading_starts_at_start():
    """At t = 0 the target is at its start."""
    s = TimeVaryingHeadingMotion(**TVH).state(0.0)
    assert (s.x, s.y) == (160.0, 160.0)


@pytest.mark.parametrize("t", [0.3, 1.0, 2.7, 9.99, 41.5, 88.0])
def test_time_varying_heading_velocity_is_derivative_of_position(t):
    """Central difference of position equals the reported velocity (incl. across knots)."""
    motion = TimeVaryingHeadingMotion(**TVH)
    h = 1e-3
    a, b = motion.state(t - h), motion.state(t + h)
    numeric = ((b.x - a.x) / (2 * h), (b.y - a.y) / (2 * h))
    s = motion.state(t)
    assert numeric == pytest.approx((s.vx, s.vy), abs=1e-5)


def test_time_varying_heading_position_matches_closed_form_for_constant_turn_rate():
    """amplitude 0, heading_rate w: an arc of radius v/w, x = x0 + v/w (sin(h0 + w t) - sin h0)."""
    v, h0, w = 3.0, 0.4, 0.05
    motion = TimeVaryingHeadingMotion((10.0, -5.0), v, h0, amplitude=0.0, heading_rate=w)
    for t in (0.5, 7.0, 33.3):
        s = motion.state(t)
        x = 10.0 + v / w * (math.sin(h0 + w * t) - math.sin(h0))
        y = -5.0 - v / w * (math.cos(h0 + w * t) - math.cos(h0))
        assert (s.x, s.y) == pytest.approx((x, y), abs=1e-8)


@settings(max_examples=50)
@given(st.floats(0.0, 60.0), st.floats(-PI, PI), st.floats(0.1, 10.0))
def test_time_varying_heading_without_variation_equals_straight(t, heading, speed):
    """Property: amplitude 0 and heading_rate 0 is straight-line motion."""
    tvh = TimeVaryingHeadingMotion(
        (3.0, -4.0), speed, heading, amplitude=0.0, angular_frequency=0.7, heading_rate=0.0
    ).state(t)
    straight = StraightMotion((3.0, -4.0), heading, speed).state(t)
    assert (tvh.x, tvh.y, tvh.vx, tvh.vy) == pytest.approx(
        (straight.x, straight.y, straight.vx, straight.vy), abs=1e-9
    )
    assert_same_angle(tvh.heading, straight.heading)


def test_time_varying_heading_independent_of_query_order():
    """Querying t = 50 then t = 3 gives the same t = 3 state as a fresh instance (to 1e-9)."""
    first = TimeVaryingHeadingMotion(**TVH)
    first.state(50.0)
    late = first.state(3.0)
    fresh = TimeVaryingHeadingMotion(**TVH).state(3.0)
    assert (late.x, late.y) == pytest.approx((fresh.x, fresh.y), abs=1e-9)
    again = first.state(50.0)
    fresh50 = TimeVaryingHeadingMotion(**TVH).state(50.0)
    assert (again.x, again.y) == pytest.approx((fresh50.x, fresh50.y), abs=1e-9)


@settings(max_examples=30)
@given(st.lists(st.floats(0.0, 40.0), min_size=2, max_size=5))
def test_time_varying_heading_any_query_order_property(times):
    """Property: every answer matches a fresh instance, whatever the earlier queries were."""
    shared = TimeVaryingHeadingMotion(**TVH)
    for t in times:
        s = shared.state(t)
        f = TimeVaryingHeadingMotion(**TVH).state(t)
        assert (s.x, s.y) == pytest.approx((f.x, f.y), abs=1e-9)


def test_time_varying_heading_constant_speed():
    """The speed is constant whatever the heading does."""
    motion = TimeVaryingHeadingMotion(**TVH)
    for t in (0.0, 5.5, 77.0):
        assert motion.state(t).speed == pytest.approx(4.0, rel=1e-12)


# --------------------------------------------------------------------------- waypoints
POINTS = [
    (0.0, 0.0),
    (3.0, 4.0),
    (3.0, 10.0),
    (-5.0, 10.0),
]  # legs 5, 6, 8 -> cumulative 5, 11, 19


@pytest.mark.parametrize("index, length", [(0, 0.0), (1, 5.0), (2, 11.0), (3, 19.0)])
def test_waypoints_passes_each_point_at_cumulative_length_over_speed(index, length):
    """At t = cumulative length / speed the target is exactly at waypoint ``index``."""
    s = WaypointMotion(POINTS, speed=2.0).state(length / 2.0)
    assert (s.x, s.y) == pytest.approx(POINTS[index], abs=1e-12)


def test_waypoints_between_points_and_headings():
    """Halfway along the second leg: (3, 7), heading +y; along the third: heading pi."""
    motion = WaypointMotion(POINTS, speed=2.0)
    s = motion.state((5.0 + 3.0) / 2.0)
    assert (s.x, s.y) == pytest.approx((3.0, 7.0), abs=1e-12)
    assert (s.vx, s.vy) == pytest.approx((0.0, 2.0), abs=1e-12)
    s = motion.state(1.0)
    assert (s.vx, s.vy) == pytest.approx((2.0 * 0.6, 2.0 * 0.8), abs=1e-12)
    assert_same_angle(motion.state(7.0).heading, PI)


def test_waypoints_keeps_last_heading_after_last_point():
    """Past the last point it goes straight on with the last leg's heading (-x here)."""
    motion = WaypointMotion(POINTS, speed=2.0)
    s = motion.state(19.0 / 2.0 + 3.0)
    assert (s.x, s.y) == pytest.approx((-11.0, 10.0), abs=1e-12)
    assert (s.vx, s.vy) == pytest.approx((-2.0, 0.0), abs=1e-12)
    assert_same_angle(s.heading, PI)


@pytest.mark.parametrize(
    "points",
    [
        [(0.0, 0.0)],
        [(0.0, 0.0), (0.0, 0.0)],
        [(0.0, 0.0, 1.0), (1.0, 1.0, 1.0)],
        [(1.0, 1.0), (2.0, 2.0), (2.0, 2.0)],
    ],
)
def test_waypoints_rejects_bad_points(points):
    """Fewer than two points, repeated consecutive points or non-2D points raise ValueError."""
    with pytest.raises(ValueError):
        WaypointMotion(points, speed=1.0)


# -------------------------------------------------------------------------- make_motion and fields
SPECS = {
    "circle": MotionSpec(
        "circle",
        {
            "centre": (1.0, 2.0),
            "radius": 3.0,
            "initial_phase": 0.5,
            "clockwise": True,
            "speed": 1.5,
        },
    ),
    "time_varying_heading": MotionSpec(
        "time_varying_heading",
        {
            "start": (5.0, 6.0),
            "speed": 2.0,
            "heading0": 0.3,
            "amplitude": 0.2,
            "angular_frequency": 0.1,
            "heading_rate": 0.0,
        },
    ),
    "straight": MotionSpec("straight", {"start": (-1.0, 4.0), "heading": 2.0, "speed": 3.0}),
    "waypoints": MotionSpec(
        "waypoints", {"points": ((0.0, 0.0), (10.0, 0.0), (10.0, 10.0)), "speed": 2.0}
    ),
    "trajectory": MotionSpec("trajectory", {"file": str(TRACK), "interpolation": "cubic"}),
}


@pytest.mark.parametrize("kind", sorted(MOTION_SETTINGS))
def test_make_motion_builds_each_type(kind):
    """make_motion builds the registered class, starting at the spec's start_position with its
    speed (a recorded trajectory: at most its top speed, the spec's)."""
    spec = SPECS[kind]
    motion = make_motion(spec)
    assert type(motion) is MOTION_MODELS[kind]
    s = motion.state(0.0)
    assert (s.x, s.y) == pytest.approx(tuple(spec.start_position), abs=1e-12)
    if kind == "trajectory":
        assert 0.0 < s.speed <= spec.speed
    else:
        assert s.speed == pytest.approx(spec.speed)
    assert motion.speed == spec.speed


def test_make_motion_uses_the_parameters():
    """The straight spec's heading and speed are used: (-1, 4) + 3 * 2 s * (cos 2, sin 2)."""
    s = make_motion(SPECS["straight"]).state(2.0)
    assert (s.x, s.y) == pytest.approx(
        (-1.0 + 6.0 * math.cos(2.0), 4.0 + 6.0 * math.sin(2.0)), abs=1e-12
    )


@pytest.mark.parametrize("name", sc.list_bundled())
def test_make_motion_from_bundled_scenarios(name):
    """Each bundled scenario's target motion builds and starts at its start_position."""
    spec = sc.load(name).target.motion
    s = make_motion(spec).state(0.0)
    assert (s.x, s.y) == pytest.approx(tuple(spec.start_position), abs=1e-9)


def test_motion_models_registry_matches_scenario_fields():
    """Every motion type the scenario schema knows has a model, and vice versa."""
    assert set(MOTION_MODELS) == set(MOTION_SETTINGS)


@pytest.mark.parametrize("kind", sorted(MOTION_SETTINGS))
def test_model_keyword_parameters_equal_motion_fields(kind):
    """The model's __init__ parameters are exactly the rows of MOTION_SETTINGS[kind]."""
    params = dict(inspect.signature(MOTION_MODELS[kind]).parameters)
    assert set(params) == {row.name for row in MOTION_SETTINGS[kind]}
    for row in MOTION_SETTINGS[kind]:
        if row.required:
            assert params[row.name].default is inspect.Parameter.empty, row.name
        else:
            assert params[row.name].default == row.default, row.name


# --------------------------------------------------------------------------- time checks
@pytest.mark.parametrize("kind", sorted(MOTION_SETTINGS))
@pytest.mark.parametrize("t", [-1e-9, -1.0, math.nan, math.inf])
def test_negative_or_non_finite_time_raises(kind, t):
    """state(t) with t < 0 or non-finite raises ValueError."""
    with pytest.raises(ValueError):
        make_motion(SPECS[kind]).state(t)
