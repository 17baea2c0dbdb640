"""Fuzzing (hypothesis) with arbitrary values: only the project's own error types come out.

- message <-> array conversions (``conversions.py``): every builder and every reader, given
  arbitrary numbers (NaN, inf, huge, negative, subnormal), stamps (negative, > 2**63), wrong
  shapes and wrong types, returns a message that survives the wire unchanged (or arrays that
  are finite and in range), or raises ConversionError; finite in-range values round-trip
  bit-exactly (a command's heading, carried as the direction of a velocity, to a few ulps);
- the detections reader given clouds in any valid layout (field order, offsets, padding, extra
  fields, point_step and row_step, rows, byte order, float32/float64 and any integer id type)
  reads them exactly, and a layout with one defect is refused naming it;
- the detection handling (detections cloud -> measurement_problem -> SampleAssembler): never
  anything but ConversionError, never a NaN/inf/invalid measurement in a released sample, and
  every rejection is counted;
- the scenario loader: arbitrary nested mappings and mutated paper scenarios give a Scenario or
  ScenarioError (test_scenario.py fuzzes single values at existing keys only).

Deterministic: every test is derandomized and keeps no example database.
"""

import copy
import math

import numpy as np
import pytest
import yaml
from builtin_interfaces.msg import Time
from cloud_layouts import (
    FLOATING,
    INTEGER,
    READ,
    SIZES,
    cloud_is_readable,
    integer_range,
    pack_cloud,
    read_points,
)
from geometry_msgs.msg import TwistStamped
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp
from nav_msgs.msg import Odometry
from rclpy.serialization import deserialize_message, serialize_message
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import PointCloud2, PointField

from los_interfaces_py import conversions as cv
from los_interfaces_py import scenario as sc
from los_interfaces_py.conversions import MAX_STAMP_NS, NS_PER_S, ConversionError, Detection
from los_interfaces_py.measurement import measurement_problem
from los_observer.observer.core.config import ObserverConfig
from los_observer.observer.core.observer import Observer
from los_observer.observer.core.sample_assembly import (
    REPEATED_OBJECT,
    UNKNOWN_OBJECT,
    SampleAssembler,
    select_measurements,
    usable_measurement,
)


def fuzz(examples: int) -> settings:
    return settings(
        max_examples=examples,
        deadline=None,
        derandomize=True,
        database=None,
        suppress_health_check=[
            HealthCheck.too_slow,
            HealthCheck.data_too_large,
            HealthCheck.filter_too_much,
        ],
    )


# --------------------------------------------------------------------------- strategies
DBL_MAX = 1.7976931348623157e308
FINITE_EXTREMES = [
    0.0,
    -0.0,
    5e-324,
    -5e-324,
    2.2250738585072014e-308,
    DBL_MAX,
    -DBL_MAX,
    1e154,
    -1e300,
    math.pi,
    -math.pi,
    math.nextafter(math.pi, 4.0),
    math.nextafter(-math.pi, 0.0),
]
finite_floats = st.one_of(
    st.floats(allow_nan=False, allow_infinity=False), st.sampled_from(FINITE_EXTREMES)
)
any_floats = st.one_of(
    st.floats(), st.sampled_from(FINITE_EXTREMES + [math.nan, -math.nan, math.inf, -math.inf])
)
any_ints = st.one_of(
    st.integers(),
    st.sampled_from(
        [
            -1,
            MAX_STAMP_NS,
            MAX_STAMP_NS + 1,
            2**31 * NS_PER_S,
            2**63 - 1,
            2**63,
            2**64,
            -(2**63),
            10**30,
            10**400,
        ]
    ),
)
junk = st.one_of(
    st.none(),
    st.booleans(),
    st.text(max_size=4),
    any_ints,
    any_floats,
    st.binary(max_size=4),
    st.lists(any_floats, max_size=3),
    st.dictionaries(st.text(max_size=2), any_floats, max_size=2),
    st.builds(object),
)
any_arrays = hnp.arrays(
    np.float64,
    hnp.array_shapes(min_dims=0, max_dims=3, min_side=0, max_side=5),
    elements=any_floats,
)
ragged = st.lists(st.one_of(any_floats, st.lists(any_floats, max_size=3)), min_size=1, max_size=5)
good_stamps = st.one_of(st.integers(0, MAX_STAMP_NS), st.sampled_from([0, 1, MAX_STAMP_NS]))
any_stamps = st.one_of(good_stamps, any_ints, any_floats, junk)
#: what a ROS string carries over the wire: no NUL, no lone surrogate (not UTF-8)
ros_characters = st.characters(blacklist_characters="\x00", blacklist_categories=("Cs",))
good_frames = st.text(ros_characters, max_size=12)
any_frames = st.one_of(
    good_frames,
    st.text(max_size=4).map(lambda s: s + "\x00"),  # NUL
    st.text(max_size=2).map(lambda s: s + "\ud800"),
    junk,
)  # a lone surrogate
int32, uint32 = st.integers(-(2**31), 2**31 - 1), st.integers(0, 2**32 - 1)


def maybe(good: st.SearchStrategy, bad: st.SearchStrategy) -> st.SearchStrategy:
    """(value, True) from ``good`` or (value, False) from ``bad`` (which may hit a good value)."""
    return st.one_of(good.map(lambda v: (v, True)), bad.map(lambda v: (v, False)))


def attempt(function, *args, **kwargs):
    """function(...), or None when it raised ConversionError; any other exception fails the test."""
    try:
        return function(*args, **kwargs)
    except ConversionError as error:
        assert str(error), "a ConversionError must say what is wrong"
        return None


def wire(msg):
    """The message after a trip over the wire (CDR, as rclpy publishes and takes it)."""
    return deserialize_message(serialize_message(msg), type(msg))


def build(builder, arguments, *args, **kwargs):
    """``builder(*args, **kwargs)`` and its copy after the wire, or None when it raised
    ConversionError; ``arguments`` are the drawn (value, valid) pairs: a builder must accept
    values that are all valid."""
    msg = attempt(builder, *args, **kwargs)
    if all(valid for _, valid in arguments):
        assert msg is not None
    return None if msg is None else (msg, wire(msg))


def bits(values) -> bytes:
    """The float64 bit patterns (so -0.0 != 0.0 and NaN payloads count)."""
    return np.asarray(values, dtype=np.float64).tobytes()


def valid_stamp(value) -> bool:
    if isinstance(value, bool):
        return False
    if isinstance(value, int):
        return 0 <= value <= MAX_STAMP_NS
    if isinstance(value, float):
        return math.isfinite(value) and value.is_integer() and 0 <= value <= MAX_STAMP_NS
    return False


# --------------------------------------------------------------------------- 1. builders: time
@fuzz(300)
@example(
    stamp=2**31 * NS_PER_S
)  # one second past int32 seconds: used to wrap to a negative time on the wire
@example(stamp=2**63)
@example(stamp=-1)
@example(stamp=1.5)
@example(stamp=math.nan)
@example(stamp="5")
@given(stamp=any_stamps)
def test_ns_to_time_and_clock_take_any_stamp(stamp):
    """Property: a stamp in [0, MAX_STAMP_NS] gives a Time/Clock that keeps it over the wire;
    anything else raises ConversionError."""
    time, clock = attempt(cv.ns_to_time, stamp), attempt(cv.clock_message, stamp)
    assert (time is not None) == valid_stamp(stamp) == (clock is not None)
    if time is not None:
        assert wire(time) == time and wire(clock) == clock
        assert cv.time_to_ns(wire(time)) == int(stamp) == cv.time_to_ns(wire(clock).clock)
        assert 0 <= time.nanosec < NS_PER_S


@fuzz(200)
@given(sec=int32, nanosec=uint32)
def test_time_to_ns_of_any_time(sec, nanosec):
    """Property: any Time gives its stamp when it is not before 0, else ConversionError."""
    stamp = attempt(cv.time_to_ns, Time(sec=sec, nanosec=nanosec))
    expected = sec * NS_PER_S + nanosec
    assert stamp == (expected if expected >= 0 else None)


@fuzz(200)
@given(seconds=st.one_of(any_floats, any_ints, junk))
def test_seconds_to_ns_of_any_number(seconds):
    """Property: a finite number of seconds whose ns fit a float gives int ns (exactly for an
    int); anything else raises ConversionError."""
    got = attempt(cv.seconds_to_ns, seconds)
    if isinstance(seconds, int) and not isinstance(seconds, bool):
        assert got == (seconds * NS_PER_S if abs(seconds) * NS_PER_S <= DBL_MAX else None)
        return
    try:
        value = None if isinstance(seconds, (str, bytes)) else float(seconds)
    except (TypeError, ValueError, OverflowError):
        value = None
    if value is None or not math.isfinite(value) or not math.isfinite(value * NS_PER_S):
        assert got is None
    else:
        assert got == int(round(value * NS_PER_S))


# --------------------------------------------------------------------------- 1. builders: odometry
state_arguments = maybe(
    st.one_of(
        st.lists(finite_floats, min_size=4, max_size=4),
        hnp.arrays(np.float64, st.sampled_from([(4,), (4, 1), (1, 4)]), elements=finite_floats),
    ),
    st.one_of(st.lists(any_floats, min_size=4, max_size=4), any_arrays, ragged, junk),
)
covariance_arguments = maybe(
    st.one_of(st.none(), hnp.arrays(np.float64, (4, 4), elements=finite_floats)),
    st.one_of(hnp.arrays(np.float64, (4, 4), elements=any_floats), any_arrays, ragged, junk),
)


@fuzz(300)
@example(
    arguments=(
        ([0.0, 1.0, 0.0, 1.0], True),
        (None, True),
        (0, True),
        ("t", True),
        ("map", True),
        (math.inf, False),
    )
)  # a non-finite yaw used to raise ValueError from math.sin
@example(
    arguments=(
        ([[1.0, 2.0], [3.0]], False),
        (None, True),
        (0, True),
        ("t", True),
        ("map", True),
        (None, True),
    )
)  # a ragged state used to raise numpy's ValueError
@given(
    arguments=st.tuples(
        state_arguments,
        covariance_arguments,
        maybe(good_stamps, any_stamps),
        maybe(good_frames, any_frames),
        maybe(good_frames, any_frames),
        maybe(st.one_of(st.none(), finite_floats), st.one_of(any_floats, junk)),
    )
)
def test_odometry_of_any_arguments(arguments):
    """Property: odometry() gives a message that the wire keeps and state_from_odometry reads back
    bit-exactly, or raises ConversionError; it always succeeds when every argument is valid."""
    (state, _), (cov, _), (stamp, _), (child, _), (frame, _), (yaw, _) = arguments
    built = build(cv.odometry, arguments, state, cov, stamp, child, frame_id=frame, yaw=yaw)
    if built is None:
        return
    msg, received = built
    assert received == msg
    got_stamp, got_state, got_cov = cv.state_from_odometry(received)
    assert got_stamp == int(stamp)
    assert bits(got_state) == bits(np.asarray(state, dtype=float).reshape(-1))
    assert np.all(np.isfinite(got_cov))
    q = received.pose.pose.orientation
    assert math.isclose(q.z**2 + q.w**2, 1.0, rel_tol=1e-12)
    assert (received.child_frame_id, received.header.frame_id) == (child, frame)


@fuzz(200)
@given(
    state=st.lists(finite_floats, min_size=4, max_size=4),
    cov=hnp.arrays(np.float64, (4, 4), elements=finite_floats),
    stamp=good_stamps,
    yaw=st.one_of(st.none(), finite_floats),
)
def test_odometry_round_trip_is_bit_exact(state, cov, stamp, yaw):
    """Property: finite state and covariance blocks come back bit for bit, through the wire."""
    got_stamp, got_state, got_cov = cv.state_from_odometry(
        wire(cv.odometry(state, cov, stamp, "target", yaw=yaw))
    )
    assert got_stamp == stamp
    assert bits(got_state) == bits(state)
    for block in ([0, 2], [1, 3]):
        assert bits(got_cov[np.ix_(block, block)]) == bits(cov[np.ix_(block, block)])


# --------------------------------------------------------------------------- 1. builders: detections
good_detections = st.builds(
    Detection, st.sampled_from([cv.TARGET_ID, cv.ROBOT_ID]) | uint32, any_floats, any_floats
)
bad_detections = st.one_of(
    st.builds(Detection, any_ints, any_floats, any_floats),
    st.builds(Detection, junk, junk, junk),
    junk,
)
sensor_arguments = maybe(
    st.one_of(
        st.tuples(finite_floats, finite_floats),
        hnp.arrays(np.float64, st.sampled_from([(2,), (3,), (2, 1)]), elements=finite_floats),
    ),
    st.one_of(st.tuples(any_floats, any_floats), any_arrays, ragged, junk),
)


@fuzz(300)
@example(
    arguments=((0, True), ((0.0, 0.0), True), ([Detection(-1, 1.0, 0.0)], False), ("map", True))
)
@example(
    arguments=((0, True), ((0.0, 0.0), True), ([Detection(0, 1e308, 0.7)], True), ("map", True))
)
@example(arguments=((0, True), (3.0, False), ([Detection(0, 1.0, 0.0)], True), ("map", True)))
@given(
    arguments=st.tuples(
        maybe(good_stamps, any_stamps),
        sensor_arguments,
        maybe(
            st.lists(good_detections, max_size=4),
            st.lists(st.one_of(good_detections, bad_detections), min_size=1, max_size=4),
        ),
        maybe(good_frames, any_frames),
    )
)
def test_detections_cloud_of_any_arguments(arguments):
    """Property: detections_cloud() gives a cloud that the wire keeps and detections_from_cloud
    reads back bit-exactly (NaN range/bearing included), or raises ConversionError; it always
    succeeds for valid arguments."""
    (stamp, _), (sensor, _), (detections, _), (frame, _) = arguments
    built = build(cv.detections_cloud, arguments, stamp, sensor, detections, frame_id=frame)
    if built is None:
        return
    msg, received = built
    assert bytes(received.data) == bytes(msg.data) and received.fields == msg.fields
    got_stamp, got_sensor, got = cv.detections_from_cloud(received)
    assert got_stamp == int(stamp) and received.header.frame_id == frame
    assert [d.object_id for d in got] == [d.object_id for d in detections]
    assert bits([(d.range, d.bearing) for d in got]) == bits(
        [(float(d.range), float(d.bearing)) for d in detections]
    )
    if detections:
        assert bits(got_sensor) == bits(np.asarray(sensor, dtype=float).reshape(-1)[:2])
    assert received.is_dense == all(
        math.isfinite(d.range) and math.isfinite(d.bearing) for d in got
    )


# --------------------------------------------------------------------------- 1. builders: commands
#: How near the heading and the speed of a command come back (a few ulps of pi; the contract
#: is HEADING_TOLERANCE = 1e-12).
HEADING_ULPS, SPEED_REL = 2e-15, 1e-15
SMALLEST_NORMAL = 2.2250738585072014e-308
carried_speeds = st.one_of(
    st.floats(SMALLEST_NORMAL, 1e308),
    st.floats(-1e308, -SMALLEST_NORMAL),
    st.sampled_from([SMALLEST_NORMAL, -SMALLEST_NORMAL, 1e308, -1e308, 8.0, -9.0]),
)


def expected_heading(vx: float, vy: float, robot_speed: float) -> float:
    """The contract: the velocity's direction, turned by pi for v_R < 0."""
    return math.atan2(vy, vx) if robot_speed > 0 else math.atan2(-vy, -vx)


@fuzz(300)
# |v| overflows; used to raise OverflowError; no direction; too small to carry the heading
@example(arguments=((0, True), (math.pi / 4, True), (DBL_MAX, False), ("map", True)))
@example(arguments=((0, True), (10**400, False), (1.0, True), ("map", True)))
@example(arguments=((0, True), (0.3, True), (0.0, False), ("map", True)))
@example(arguments=((0, True), (0.3, True), (5e-324, False), ("map", True)))
@given(
    arguments=st.tuples(
        maybe(good_stamps, any_stamps),
        maybe(finite_floats, st.one_of(any_floats, junk)),
        maybe(carried_speeds, st.one_of(any_floats, junk)),
        maybe(good_frames, any_frames),
    )
)
def test_command_twist_of_any_arguments(arguments):
    """Property: command_twist() gives a message the wire keeps, which command_from_twist reads
    back (heading within a few ulps, speed to 1e-15), or raises ConversionError; it always
    succeeds for a finite heading and a speed of normal magnitude up to 1e308."""
    (stamp, _), (heading, _), (speed, _), (frame, _) = arguments
    built = build(cv.command_twist, arguments, stamp, heading, speed, frame_id=frame)
    if built is None:
        return
    msg, received = built
    assert received == msg
    got_stamp, got_heading, got_speed = cv.command_from_twist(received, speed, frame_id=frame)
    assert got_stamp == int(stamp) and -math.pi < got_heading <= math.pi
    assert cv.angle_between(got_heading, float(heading)) <= HEADING_ULPS
    assert math.isclose(got_speed, float(speed), rel_tol=SPEED_REL)


@fuzz(300)
@example(stamp=0, heading=math.pi, speed=-9.0)
@example(stamp=0, heading=-math.pi, speed=8.0)
@example(stamp=0, heading=1e300, speed=8.0)
@given(stamp=good_stamps, heading=finite_floats, speed=carried_speeds)
def test_command_round_trip(stamp, heading, speed):
    """Property: the message is the world-frame velocity v_R (cos, sin) theta_R with every other
    twist field 0, bit for bit over the wire; the reader, told the robot's v_R, gives the stamp
    exactly, the heading (mod 2 pi, in (-pi, pi]) within a few ulps, the signed speed to
    1e-15."""
    msg = cv.command_twist(stamp, heading, speed)
    received = wire(msg)
    twist = received.twist
    velocity = [speed * math.cos(heading), speed * math.sin(heading)]
    assert bits([twist.linear.x, twist.linear.y]) == bits(velocity)
    others = [twist.linear.z, twist.angular.x, twist.angular.y, twist.angular.z]
    assert bits(others) == bits([0.0] * 4)
    assert received.header.frame_id == "map"
    got_stamp, got_heading, got_speed = cv.command_from_twist(received, speed)
    assert got_stamp == stamp and -math.pi < got_heading <= math.pi
    assert cv.angle_between(got_heading, heading) <= HEADING_ULPS
    assert math.isclose(got_speed, speed, rel_tol=SPEED_REL)


# --------------------------------------------------------------------------- 2. readers
covariance_fields = st.one_of(
    hnp.arrays(np.float64, 36, elements=finite_floats),
    hnp.arrays(np.float64, 36, elements=any_floats),
)


@fuzz(300)
@given(
    sec=int32,
    nanosec=uint32,
    values=st.one_of(
        st.lists(finite_floats, min_size=4, max_size=4),
        st.lists(any_floats, min_size=4, max_size=4),
    ),
    pose_cov=covariance_fields,
    twist_cov=covariance_fields,
    frames=st.tuples(st.text(max_size=5), st.text(max_size=5)),
)
def test_state_from_odometry_of_any_message(sec, nanosec, values, pose_cov, twist_cov, frames):
    """Property: any Odometry gives (stamp >= 0, finite state, finite covariance) equal to its
    fields, or ConversionError exactly when a stamp is before 0 or a number is not finite
    (any frame is read: the frame check is the caller's)."""
    msg = Odometry()
    msg.header.stamp = Time(sec=sec, nanosec=nanosec)
    msg.header.frame_id, msg.child_frame_id = frames
    (
        msg.pose.pose.position.x,
        msg.twist.twist.linear.x,
        msg.pose.pose.position.y,
        msg.twist.twist.linear.y,
    ) = values
    msg.pose.covariance, msg.twist.covariance = pose_cov.tolist(), twist_cov.tolist()
    got = attempt(cv.state_from_odometry, wire(msg))
    valid = (
        sec * NS_PER_S + nanosec >= 0
        and all(map(math.isfinite, values))
        and np.all(np.isfinite(pose_cov))
        and np.all(np.isfinite(twist_cov))
    )
    assert (got is not None) == valid
    if got is not None:
        stamp, state, cov = got
        assert stamp == sec * NS_PER_S + nanosec and bits(state) == bits(values)
        assert bits(cov[np.ix_([0, 2], [0, 2])]) == bits(pose_cov.reshape(6, 6)[:2, :2])


twist_values = st.one_of(st.just(0.0), st.just(-0.0), any_floats)


@fuzz(400)
@example(
    sec=0, nanosec=0, frame="map", linear=(1.0, 0.0, 0.0), angular=(0.0, 0.0, 0.4), robot_speed=8.0
)  # the heading in angular.z
@example(sec=0, nanosec=0, frame="map", linear=(0.0,) * 3, angular=(0.0,) * 3, robot_speed=8.0)
@example(
    sec=0,
    nanosec=0,
    frame="map",
    linear=(DBL_MAX, DBL_MAX, 0.0),
    angular=(0.0,) * 3,
    robot_speed=-1.0,
)  # |v| overflows
@example(
    sec=0,
    nanosec=0,
    frame="map",
    linear=(-5e-324, 0.0, 0.0),
    angular=(-0.0,) * 3,
    robot_speed=-1.0,
)
@given(
    sec=int32,
    nanosec=uint32,
    frame=st.sampled_from(["map", "map", "odom", "", "/map"]),
    linear=st.tuples(twist_values, twist_values, twist_values),
    angular=st.tuples(twist_values, twist_values, twist_values),
    robot_speed=st.sampled_from([8.0, -9.0, 5e-324, -DBL_MAX]),
)
def test_command_from_twist_of_any_message(sec, nanosec, frame, linear, angular, robot_speed):
    """Property: any TwistStamped gives (stamp, heading in (-pi, pi], speed with the sign of
    v_R), or ConversionError exactly when the stamp is before 0, the frame is not map, a
    number is not finite, linear.z or an angular field is not 0, the velocity is 0 or its
    length overflows."""
    msg = TwistStamped()
    msg.header.stamp = Time(sec=sec, nanosec=nanosec)
    msg.header.frame_id = frame
    (msg.twist.linear.x, msg.twist.linear.y, msg.twist.linear.z) = linear
    (msg.twist.angular.x, msg.twist.angular.y, msg.twist.angular.z) = angular
    got = attempt(cv.command_from_twist, wire(msg), robot_speed)
    vx, vy, vz = linear
    valid = (
        sec * NS_PER_S + nanosec >= 0
        and frame == "map"
        and all(map(math.isfinite, linear + angular))
        and vz == 0.0
        and not any(angular)
        and (vx, vy) != (0.0, 0.0)
        and math.isfinite(math.hypot(vx, vy))
    )
    assert (got is not None) == valid
    if got is not None:
        stamp, heading, speed = got
        assert stamp == sec * NS_PER_S + nanosec and -math.pi < heading <= math.pi
        direction = expected_heading(vx, vy, robot_speed)
        assert heading == (math.pi if direction == -math.pi else direction)
        assert speed == math.copysign(math.hypot(vx, vy), robot_speed)


point_fields = st.builds(
    PointField,
    name=st.sampled_from([f.name for f in cv._POINT_FIELDS]) | st.text(max_size=4),
    offset=st.sampled_from([0, 4, 8, 16, 24, 32, 40, 48]) | uint32,
    datatype=st.integers(0, 9),
    count=st.sampled_from([1, 1, 0, 2]),
)
measured = st.one_of(st.floats(0.0, 1e4), st.floats(-math.pi, math.pi), any_floats)
cloud_detections = st.lists(
    st.builds(
        Detection, st.sampled_from([cv.TARGET_ID, cv.ROBOT_ID]) | uint32, measured, measured
    ),
    max_size=4,
)


@st.composite
def clouds(draw, stamps=good_stamps, mutate=True):
    """A valid detections cloud of arbitrary detections, then (maybe) any of its fields broken."""
    msg = cv.detections_cloud(
        draw(stamps),
        draw(st.tuples(finite_floats, finite_floats)),
        draw(cloud_detections),
        frame_id=draw(good_frames),
    )
    if not mutate:
        return msg
    fields = list(msg.fields)
    change = draw(st.sampled_from(["none", "drop", "replace", "duplicate", "shuffle", "foreign"]))
    if change == "drop" and fields:
        fields.pop(draw(st.integers(0, len(fields) - 1)))
    elif change == "replace":
        fields[draw(st.integers(0, len(fields) - 1))] = draw(point_fields)
    elif change == "duplicate":
        fields.append(fields[draw(st.integers(0, len(fields) - 1))])
    elif change == "shuffle":
        fields = draw(st.permutations(fields))
    elif change == "foreign":
        fields = draw(st.lists(point_fields, max_size=9))
    msg.fields = list(fields)
    if draw(st.booleans()):
        msg.point_step = draw(st.sampled_from([56, 0, 55, 57, 112]) | uint32)
    if draw(st.booleans()):
        msg.width, msg.height = (
            draw(st.integers(0, 6) | uint32),
            draw(st.sampled_from([1, 1, 0, 2]) | uint32),
        )
    if draw(st.booleans()):  # a row_step that fits the (changed) width and point_step, or any
        fitting = min(msg.width * msg.point_step + draw(st.sampled_from([0, 0, 1, 8])), 2**32 - 1)
        msg.row_step = draw(st.just(fitting) | uint32)
    data = bytes(msg.data)
    edit = draw(
        st.sampled_from(["none", "truncate", "extend", "random", "random_same_length", "fit"])
    )
    if edit == "truncate":
        data = data[: draw(st.integers(0, max(len(data) - 1, 0)))]
    elif edit == "extend":
        data += draw(st.binary(min_size=1, max_size=60))
    elif edit == "random":
        data = draw(st.binary(max_size=120))
    elif edit == "random_same_length":
        data = draw(
            st.binary(min_size=len(data), max_size=len(data))
        )  # NaN payloads, wild ids, anything
    elif edit == "fit" and msg.row_step * msg.height <= 1000:  # as long as the layout says
        size = msg.row_step * msg.height
        data = (data + draw(st.binary(min_size=size, max_size=size)))[:size]
    msg.data = data
    msg.is_bigendian = draw(st.sampled_from([False, False, True]))
    if draw(st.booleans()):
        msg.header.stamp = Time(sec=draw(int32), nanosec=draw(uint32))
    return msg


def check_read(msg: PointCloud2, got) -> None:
    """``got`` (a reader result) holds exactly what struct reads from the cloud's bytes."""
    stamp, sensor, detections = got
    assert stamp == msg.header.stamp.sec * NS_PER_S + msg.header.stamp.nanosec
    points = read_points(msg)
    assert len(detections) == len(points) == msg.width * msg.height
    assert [d.object_id for d in detections] == [p["object_id"] for p in points]
    assert all(
        type(d.object_id) is int and type(d.range) is float and type(d.bearing) is float
        for d in detections
    )
    assert bits([(d.range, d.bearing) for d in detections]) == bits(
        [(p["range"], p["bearing"]) for p in points]
    )
    expected_sensor = [points[0]["sensor_x"], points[0]["sensor_y"]] if points else [math.nan] * 2
    assert sensor.shape == (2,) and sensor.dtype == np.float64
    assert bits(sensor) == bits(expected_sensor) or not points and np.all(np.isnan(sensor))


@fuzz(400)
@given(msg=clouds())
def test_detections_from_cloud_of_any_cloud(msg):
    """Property: any PointCloud2 (wrong fields, point_step, row_step, sizes, truncated or random
    data, big endian, negative stamp, any frame) gives the points its bytes hold, or
    ConversionError exactly when it breaks the reader's contract
    (cloud_layouts.cloud_is_readable)."""
    got = attempt(cv.detections_from_cloud, wire(msg))
    assert (got is not None) == cloud_is_readable(msg)
    if got is not None:
        check_read(msg, got)


# ------------------------------------------------------------------------ 2. readers: any layout
float_fields = st.sampled_from([PointField.FLOAT32, PointField.FLOAT64])
integer_fields = st.sampled_from(list(INTEGER))
#: names of fields the reader does not read: RViz's, PCL's "_" padding (repeated), anything
extra_names = st.one_of(
    st.sampled_from(["x", "y", "z", "_", "_", "intensity", "rgb", "ring", "t", "Range"]),
    st.text(ros_characters, max_size=6).filter(lambda name: name not in READ),
)


def exact_values(datatype: int):
    """Values a field of ``datatype`` holds exactly (float32: float32 values, NaN and inf too)."""
    if datatype == PointField.FLOAT64:
        return any_floats
    if datatype == PointField.FLOAT32:
        return st.floats(width=32)
    low, high = integer_range(datatype)
    return st.integers(low, high)


@st.composite
def laid_out_clouds(draw):
    """(cloud, its points) in a random valid layout: the read fields with random accepted
    datatypes, extra fields (any datatype, count 0..3, repeated names), all in random order in
    the field list and in memory, with random gaps, trailing padding, row padding, 0..3 rows,
    either byte order; padding bytes random."""
    specs = [
        (name, draw(integer_fields if name == "object_id" else float_fields), 1) for name in READ
    ]
    extras = st.tuples(extra_names, st.sampled_from(sorted(SIZES)), st.integers(0, 3))
    specs += draw(st.lists(extras, max_size=4))
    placement = draw(st.permutations(range(len(specs))))
    offsets, end = {}, 0
    for index in placement:
        end += draw(st.sampled_from([0, 0, 1, 3, 4, 7]))  # a gap (unaligned offsets too)
        offsets[index] = end
        end += SIZES[specs[index][1]] * specs[index][2]
    point_step = end + draw(st.sampled_from([0, 0, 1, 5, 16]))
    order = draw(st.permutations(range(len(specs))))
    fields = [
        PointField(name=specs[i][0], offset=offsets[i], datatype=specs[i][1], count=specs[i][2])
        for i in order
    ]
    height = draw(st.integers(0, 3))
    width = draw(st.integers(0, 4)) if height else 0
    # the read fields hold drawn values; the extra fields and the padding hold the random filler
    points = [
        {name: draw(exact_values(datatype)) for name, datatype, _ in specs[: len(READ)]}
        for _ in range(width * height)
    ]
    cloud = pack_cloud(
        fields,
        point_step,
        points,
        height=height,
        row_padding=draw(st.sampled_from([0, 0, 1, 8, 13])),
        big_endian=draw(st.booleans()),
        filler=draw(st.binary(min_size=1, max_size=3)),
        stamp_ns=draw(good_stamps),
        frame_id="map",
    )
    return cloud, points


@fuzz(400)
@given(cloud_and_points=laid_out_clouds())
def test_detections_from_cloud_reads_any_valid_layout_exactly(cloud_and_points):
    """Property: a cloud in any valid layout (any field order and offsets, extra and repeated
    foreign fields, padding, point_step and row_step larger than needed, several rows, either
    byte order, float32 or float64 values, any integer id type) is read exactly: the ids, and
    range and bearing bit for bit (float32 widened), row by row."""
    msg, points = cloud_and_points
    assert cloud_is_readable(msg)
    got = cv.detections_from_cloud(wire(msg))
    check_read(msg, got)
    _, sensor, detections = got
    assert [d.object_id for d in detections] == [p["object_id"] for p in points]
    assert bits([d.range for d in detections]) == bits([float(p["range"]) for p in points])
    if points:
        assert bits(sensor) == bits([float(points[0]["sensor_x"]), float(points[0]["sensor_y"])])


@fuzz(300)
@given(cloud_and_points=laid_out_clouds(), data=st.data())
def test_detections_from_cloud_rejects_each_broken_layout_with_one_reason(cloud_and_points, data):
    """Property: one defect in an otherwise valid layout gives a ConversionError naming it: a
    read field missing, repeated, of count != 1, of a wrong datatype, overlapping another
    read field or beyond point_step; a foreign field of unknown datatype; row_step too small;
    data too short or too long."""
    msg, _ = cloud_and_points
    fields = list(msg.fields)
    read = [i for i, f in enumerate(fields) if f.name in READ]
    target = data.draw(st.sampled_from(read))
    f = fields[target]
    defect = data.draw(
        st.sampled_from(
            [
                "missing",
                "repeated",
                "count",
                "datatype",
                "overlap",
                "overrun",
                "unknown",
                "row_step",
                "short",
                "long",
            ]
        )
    )
    if defect == "missing":
        fields.pop(target)
        reason = "lacks"
    elif defect == "repeated":
        fields.append(PointField(name=f.name, offset=f.offset, datatype=f.datatype, count=1))
        reason = "more than once"
    elif defect == "count":
        count = data.draw(st.sampled_from([0, 2]))
        fields[target] = PointField(name=f.name, offset=f.offset, datatype=f.datatype, count=count)
        reason = "overruns" if f.offset + count * SIZES[f.datatype] > msg.point_step else "count"
    elif defect == "datatype":
        wrong = data.draw(st.sampled_from(INTEGER if f.name != "object_id" else FLOATING))
        fields[target] = PointField(name=f.name, offset=f.offset, datatype=wrong, count=1)
        reason = "overruns" if f.offset + SIZES[wrong] > msg.point_step else "datatype"
    elif defect == "overlap":
        other = fields[data.draw(st.sampled_from([i for i in read if i != target]))]
        fields[target] = PointField(name=f.name, offset=other.offset, datatype=f.datatype, count=1)
        reason = "overruns" if other.offset + SIZES[f.datatype] > msg.point_step else "overlap"
    elif defect == "overrun":
        fields[target] = PointField(
            name=f.name,
            offset=msg.point_step - SIZES[f.datatype] + 1,
            datatype=f.datatype,
            count=1,
        )
        reason = "overruns"
    elif defect == "unknown":
        unknown = data.draw(st.sampled_from([0, 9, 200]))
        fields.append(PointField(name="extra", offset=0, datatype=unknown, count=1))
        reason = "unknown datatype"
    elif defect == "row_step":
        if msg.width == 0:
            return
        msg.row_step = msg.width * msg.point_step - 1
        reason = "row_step"
    elif defect == "short":
        if not msg.data:
            return
        msg.data = bytes(msg.data)[:-1]
        reason = "bytes"
    else:
        msg.data = bytes(msg.data) + b"\0"
        reason = "bytes"
    msg.fields = fields
    assert not cloud_is_readable(msg)
    with pytest.raises(ConversionError, match=reason):
        cv.detections_from_cloud(wire(msg))


FOREIGN = [
    None,
    0,
    "odometry",
    b"\x00",
    [1.0, 2.0],
    Time(),
    Clock(),
    Odometry(),
    TwistStamped(),
    PointCloud2(),
]


def read_command(msg):
    return cv.command_from_twist(msg, 8.0)


READERS = [cv.time_to_ns, cv.state_from_odometry, cv.detections_from_cloud, read_command]


@fuzz(200)
@given(
    reader=st.sampled_from(READERS),
    thing=st.one_of(st.sampled_from(FOREIGN), junk),
    field_value=st.one_of(junk, st.just(10**400)),
)
def test_readers_of_foreign_objects_and_untyped_fields(reader, thing, field_value):
    """Property: a reader given another message type, a non-message, or a message whose field an
    in-process publisher set to a wrong Python type (rclpy does not check fields by default)
    raises only ConversionError."""
    attempt(reader, thing)
    untyped = {
        cv.time_to_ns: Time(),
        cv.state_from_odometry: Odometry(),
        read_command: cv.command_twist(0, 0.1, 8.0),
        cv.detections_from_cloud: cv.detections_cloud(0, (0.0, 0.0), [Detection(0, 1.0, 0.0)]),
    }[reader]
    if reader is cv.time_to_ns:
        untyped.sec = field_value
    elif reader is cv.state_from_odometry:
        untyped.pose.pose.position.x = field_value
    elif reader is read_command:
        untyped.twist.linear.x = field_value
    else:
        untyped.width = field_value
    attempt(reader, untyped)


# --------------------------------------------------------------------------- 3. detection handling
def measurement_is_valid(z) -> bool:
    """A [range, bearing] a filter may take, stated independently of measurement_problem."""
    try:
        z = np.asarray(z, dtype=float).reshape(-1)
    except (TypeError, ValueError, OverflowError):
        return False
    return (
        z.shape == (2,)
        and bool(np.all(np.isfinite(z)))
        and z[0] >= 0.0
        and -math.pi < z[1] <= math.pi
    )


@fuzz(400)
@example(rng=math.nan, bearing=0.0)
@example(rng=-0.0, bearing=math.pi)
@example(rng=-5e-324, bearing=0.0)
@example(rng=1.0, bearing=-math.pi)
@given(rng=any_floats, bearing=any_floats)
def test_measurement_problem_of_any_floats(rng, bearing):
    """Property: measurement_problem never raises and says None exactly for a valid measurement."""
    problem = measurement_problem(rng, bearing)
    assert (problem is None) == measurement_is_valid([rng, bearing])
    assert problem is None or isinstance(problem, str) and problem


@fuzz(300)
@given(z=st.one_of(st.tuples(any_floats, any_floats), any_arrays, ragged, junk))
def test_usable_measurement_of_anything(z):
    """Property: usable_measurement gives a valid float pair or a reason, never raises."""
    usable, problem = usable_measurement(z)
    assert (usable is None) != (problem is None)
    assert (usable is not None) == measurement_is_valid(z)
    if usable is not None:
        assert (
            usable.shape == (2,)
            and usable.dtype == np.float64
            and measurement_problem(*usable) is None
        )


TS = 100_000_000
measurements = st.one_of(
    st.tuples(st.floats(0.0, 1e4), st.floats(-math.pi, math.pi)),
    st.tuples(any_floats, any_floats),
    any_arrays,
    ragged,
    junk,
)
assembler_stamps = st.one_of(
    st.integers(0, 20).map(lambda k: k * TS),
    st.integers(-5, 20).map(lambda k: k * TS),
    any_ints.filter(lambda v: abs(v) < 10**600),
)
reports = st.tuples(
    st.integers(0, 1),
    assembler_stamps,
    st.dictionaries(
        st.sampled_from([cv.TARGET_ID, cv.ROBOT_ID]) | any_ints, measurements, max_size=3
    ),
    st.integers(0, 3 * TS),
)


def check_released(samples) -> None:
    for sample in samples:
        for objects in sample.reports.values():
            for z in objects.values():
                assert isinstance(z, np.ndarray) and z.dtype == np.float64 and z.shape == (2,)
                assert (
                    measurement_is_valid(z)
                    and measurement_problem(float(z[0]), float(z[1])) is None
                )


@fuzz(200)
@example(
    origin=0,
    batch=[(0, 0, {0: (math.nan, 0.0), 1: (5.0, 0.1)}, 0), (1, 0, {0: (math.inf, 0.0)}, 1)],
)
@example(
    origin=None, batch=[(0, 10**400, {0: (1.0, 0.0)}, 0), (0, -(10**400), {0: (1.0, 0.0)}, 1)]
)
@given(origin=st.sampled_from([0, None, 7 * TS]), batch=st.lists(reports, max_size=12))
def test_sample_assembler_releases_only_valid_measurements_and_counts_the_rest(origin, batch):
    """Property: whatever the detections and stamps, released samples hold only valid float
    [range, bearing] pairs; every invalid one in an accepted report is counted, by reason."""
    assembler = SampleAssembler([1, 2], TS, origin, timeout_ns=TS)
    released, now = [], 0
    for sensor, stamp, objects, delay in batch:
        now += delay
        before = (
            assembler.rejected_late,
            assembler.rejected_off_grid,
            assembler.duplicates,
            assembler.rejected_measurements,
        )
        released += assembler.add(sensor, stamp, objects, now)
        accepted = before[:3] == (
            assembler.rejected_late,
            assembler.rejected_off_grid,
            assembler.duplicates,
        )
        invalid = sum(not measurement_is_valid(z) for z in objects.values())
        assert assembler.rejected_measurements - before[3] == (invalid if accepted else 0)
        released += assembler.release(now)
    released += assembler.release(now + 10 * TS)
    check_released(released)
    assert sum(assembler.rejection_reasons.values()) == assembler.rejected_measurements
    assert [s.stamp_ns for s in released] == sorted({s.stamp_ns for s in released})


TRACKED = (cv.TARGET_ID, cv.ROBOT_ID)


def handle_cloud(
    assembler: SampleAssembler, counts: dict, sensor: int, msg: PointCloud2, now: int
) -> tuple[list, dict | None]:
    """observer_node.on_detections without the ROS node (read, select, assemble):
    (released samples, the objects handed to the assembler or None)."""
    try:
        stamp, _, detections = cv.detections_from_cloud(msg)
    except ConversionError:
        counts["unreadable"] += 1
        return [], None
    objects, left_out = select_measurements(detections, TRACKED)
    counts["invalid"] += sum(r.reason not in (UNKNOWN_OBJECT, REPEATED_OBJECT) for r in left_out)
    return assembler.add(sensor, stamp, objects, now), objects


extreme_measurements = st.tuples(
    st.sampled_from([1e100, 1e160, 1e224, 1e300, DBL_MAX, 5e-324, 0.0, 1e-300]),
    st.floats(-math.pi, math.pi, exclude_min=True),
)
grid_stamps = st.integers(0, 8).map(lambda k: k * TS)
stream = st.lists(
    st.tuples(
        st.integers(0, 1), st.one_of(clouds(grid_stamps, mutate=False), clouds(grid_stamps))
    ),
    max_size=10,
)


@fuzz(150)
@given(batch=stream)
def test_detection_handling_of_any_clouds(batch):
    """Property: clouds of two sensors (any detections, broken layouts, random bytes), handled as
    the observer node does, raise nothing but ConversionError, count every unreadable cloud and
    every invalid detection, and release only valid measurements, each one bit-exactly the
    detection it came from. The same clouds without the node's own filter (the assembler's
    guard alone) give the same samples."""
    guarded, bare = SampleAssembler([1, 1], TS, 0, TS), SampleAssembler([1, 1], TS, 0, TS)
    counts = {"unreadable": 0, "invalid": 0}
    released, released_bare, handed, now = [], [], {}, 0
    expected = {"unreadable": 0, "invalid": 0}
    for sensor, msg in batch:
        now += TS // 3
        expected["unreadable"] += not cloud_is_readable(msg)
        duplicates = guarded.duplicates + guarded.rejected_late + guarded.rejected_off_grid
        samples, objects = handle_cloud(guarded, counts, sensor, msg, now)
        released += samples
        if objects is None:
            continue
        stamp, _, detections = cv.detections_from_cloud(msg)
        detections = [d for d in detections if d.object_id in TRACKED]
        expected["invalid"] += sum(
            not measurement_is_valid([d.range, d.bearing]) for d in detections
        )
        if duplicates == guarded.duplicates + guarded.rejected_late + guarded.rejected_off_grid:
            handed[stamp, sensor] = objects  # the report the assembler took
        # without the node's filter the assembler drops and counts the invalid ones itself (with
        # a repeated object id the node keeps the last valid one, a bare dict the last one)
        unique = len({d.object_id for d in detections}) == len(detections)
        bare_objects = (
            {d.object_id: (d.range, d.bearing) for d in detections} if unique else objects
        )
        released_bare += bare.add(sensor, stamp, bare_objects, now)
    released += guarded.release(now + 10 * TS)
    released_bare += bare.release(now + 10 * TS)
    assert counts == expected
    assert guarded.rejected_measurements == 0  # the node's filter left nothing for the guard
    check_released(released)
    for sample in released:
        for sensor, objects in sample.reports.items():
            source = handed[sample.stamp_ns, sensor]
            assert objects.keys() == source.keys()
            assert all(bits(objects[i]) == bits(source[i]) for i in objects)
    check_released(released_bare)
    assert [s.stamp_ns for s in released] == [s.stamp_ns for s in released_bare]
    for a, b in zip(released, released_bare):
        assert a.reports.keys() == b.reports.keys()
        for sensor in a.reports:
            assert a.reports[sensor].keys() == b.reports[sensor].keys()
            for object_id in a.reports[sensor]:
                assert bits(a.reports[sensor][object_id]) == bits(b.reports[sensor][object_id])


@fuzz(60)
@given(
    batch=st.lists(
        st.tuples(
            st.integers(0, 1),
            st.dictionaries(
                st.sampled_from([cv.TARGET_ID, cv.ROBOT_ID]),
                st.one_of(measurements, extreme_measurements),
                max_size=2,
            ),
        ),
        min_size=1,
        max_size=16,
    )
)
def test_released_samples_never_raise_more_than_value_error_in_the_observer(batch):
    """Property: samples of arbitrary detections fed to the observer's filters raise at most a
    ValueError (what observer_node.fuse catches and counts), never another exception; a
    numerical result the filters give is finite or it is refused."""
    observer = Observer(ObserverConfig.from_scenario(SCENARIO_6_2A), with_centralised=False)
    assembler = SampleAssembler([1, 1], TS, 0, timeout_ns=TS)
    samples = []
    for k, (sensor, objects) in enumerate(batch):
        samples += assembler.add(sensor, (k // 2) * TS, objects, (k // 2) * TS)
    samples += assembler.release(len(batch) * TS)
    for sample in samples:
        try:
            with np.errstate(all="ignore"):
                step = observer.step_one(
                    sample.stamp_ns / NS_PER_S,
                    sample.measurements(cv.TARGET_ID),
                    sample.measurements(cv.ROBOT_ID),
                )
        except ValueError:
            continue
        for estimate in (step.target, step.robot):
            if estimate is not None:
                assert np.all(np.isfinite(estimate.fused.state)), (
                    "a non-finite estimate was not refused"
                )


SCENARIO_6_2A = sc.load("6.2a")


# --------------------------------------------------------------------------- 4. scenario loader
RAWS = {name: yaml.safe_load(sc.bundled_path(name).read_text()) for name in sc.list_bundled()}


def _paths(node, prefix=()):
    """Every path into a raw scenario: mapping keys and list indices, leaves and containers."""
    items = (
        node.items()
        if isinstance(node, dict)
        else enumerate(node)
        if isinstance(node, list)
        else ()
    )
    for key, value in items:
        yield prefix + (key,)
        yield from _paths(value, prefix + (key,))


PATHS = {name: sorted(_paths(raw), key=repr) for name, raw in RAWS.items()}
KEY_NAMES = sorted(
    {p[-1] for paths in PATHS.values() for p in paths if isinstance(p[-1], str)}
    | {"type", "rate", "max_turn_rate", "initial_heading"}
)
extreme_numbers = st.sampled_from(
    [
        DBL_MAX,
        1e308,
        5e-324,
        2.2250738585072014e-308,
        -DBL_MAX,
        1e-300,
        10**400,
        2**63,
        -1,
        0,
        math.nan,
        math.inf,
    ]
)
mapping_keys = st.sampled_from(KEY_NAMES) | st.one_of(
    st.none(), st.booleans(), st.text(max_size=4), any_ints, any_floats
)
scenario_values = st.recursive(
    st.one_of(junk, extreme_numbers),
    lambda inner: st.one_of(
        st.lists(inner, max_size=3), st.dictionaries(mapping_keys, inner, max_size=4)
    ),
    max_leaves=12,
)
mutated_scenarios = st.sampled_from(sorted(RAWS)).flatmap(
    lambda name: st.tuples(
        st.just(name),
        st.lists(
            st.tuples(
                st.sampled_from(["delete", "set", "set", "add"]),
                st.sampled_from(PATHS[name]),
                st.sampled_from(KEY_NAMES) | st.text(max_size=4),
                st.one_of(scenario_values, extreme_numbers),
            ),
            min_size=1,
            max_size=4,
        ),
    )
)


def _has(node, part) -> bool:
    return (
        isinstance(node, dict)
        and part in node
        or isinstance(node, list)
        and isinstance(part, int)
        and part < len(node)
    )


def _mutate(raw, operation, path, key, value) -> None:
    """Apply one change at ``path`` (skipped when an earlier change removed the path)."""
    node = raw
    for part in path[:-1]:
        if not _has(node, part):
            return
        node = node[part]
    last = path[-1]
    if _has(node, last):
        if operation == "delete":
            del node[last]
        elif operation == "set":
            node[last] = value
        elif isinstance(node[last], dict):
            node[last][key] = value


def _check_loads_or_scenario_error(raw) -> None:
    try:
        scenario = sc.from_mapping(raw)
    except sc.ScenarioError as error:
        assert str(error).startswith("scenario <mapping>: ")
        return
    assert isinstance(scenario, sc.Scenario)
    assert scenario.steps >= 0 and all(
        scenario.sensor_period_steps(s) >= 1 for s in scenario.sensors
    )
    assert isinstance(scenario.robot_initial_heading, float)


@fuzz(300)
@example(raw=[])
@example(raw={"name": "x", "sample_time": 5e-324, "duration": DBL_MAX})
@given(
    raw=st.one_of(
        scenario_values, st.dictionaries(st.sampled_from(KEY_NAMES), scenario_values, max_size=8)
    )
)
def test_from_mapping_of_any_nested_mapping(raw):
    """Property: any nested mapping (or non-mapping) loads or raises ScenarioError, nothing else."""
    _check_loads_or_scenario_error(raw)


@fuzz(400)
@example(case=("6.2a", [("set", ("duration",), "", 1e308)]))  # OverflowError in Scenario.steps
@example(case=("6.2a", [("set", ("sample_time",), "", 5e-324)]))  # (duration / sample_time = inf)
@example(
    case=("6.4", [("set", ("duration",), "", DBL_MAX), ("delete", ("sensors", 0, "rate"), "", 0)])
)
@given(case=mutated_scenarios)
def test_from_mapping_of_mutated_paper_scenarios(case):
    """Property: a paper scenario with keys deleted, values replaced by junk or extreme numbers
    and unknown keys added (several at once) loads or raises ScenarioError, nothing else; a
    loaded one has a countable number of steps and sensor periods."""
    name, changes = case
    raw = copy.deepcopy(RAWS[name])
    for operation, path, key, value in changes:
        _mutate(raw, operation, path, key, value)
    _check_loads_or_scenario_error(raw)


@fuzz(300)
@example(detections=[(0, 1e160, 0.5)], max_range=1e6)
@example(detections=[(0, 5.0, 0.1), (0, math.nan, 0.0), (0, 6.0, 0.2)], max_range=math.inf)
@given(
    detections=st.lists(
        st.tuples(st.sampled_from(TRACKED) | st.integers(0, 2**32 - 1), any_floats, any_floats),
        max_size=6,
    ),
    max_range=st.sampled_from([math.inf, 1e6, 100.0]),
)
def test_select_measurements_keeps_valid_tracked_detections_and_names_every_other(
    detections, max_range
):
    """Property: every detection is either kept (tracked, valid, within max_range: the last one
    of an object wins) or left out with a reason; nothing kept is unusable for a filter."""
    objects, left_out = select_measurements(
        [cv.Detection(*d) for d in detections], TRACKED, max_range
    )
    kept = {}
    for object_id, rng, bearing in detections:
        if object_id in TRACKED and measurement_problem(rng, bearing, max_range) is None:
            kept[object_id] = (rng, bearing)
    assert {k: tuple(v) for k, v in objects.items()} == kept
    assert all(0.0 <= v[0] <= max_range and measurement_is_valid(v) for v in objects.values())
    repeated = sum(
        n - 1
        for n in (
            sum(
                1
                for d in detections
                if d[0] == k and measurement_problem(d[1], d[2], max_range) is None
            )
            for k in kept
        )
    )
    assert len(left_out) == len(detections) - len(kept)  # every other one named, with its reason
    assert sum(r.reason == REPEATED_OBJECT for r in left_out) == repeated
