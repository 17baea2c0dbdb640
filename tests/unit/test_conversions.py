"""Message <-> array conversions and the topic table."""

import math
from pathlib import Path

import numpy as np
import pytest
from cloud_layouts import pack_cloud
from hypothesis import given, settings
from hypothesis import strategies as st
from sensor_msgs.msg import PointCloud2, PointField

from los_interfaces_py import topics
from los_interfaces_py.conversions import (
    HEADING_TOLERANCE,
    MAX_STAMP_NS,
    ROBOT_ID,
    TARGET_ID,
    ConversionError,
    Detection,
    angle_between,
    command_from_twist,
    command_twist,
    detections_cloud,
    detections_from_cloud,
    ns_to_time,
    odometry,
    seconds_to_ns,
    state_from_odometry,
    time_to_ns,
)

finite = st.floats(-1e6, 1e6, allow_nan=False)


@settings(max_examples=100, deadline=None)
@given(st.lists(finite, min_size=4, max_size=4), st.integers(0, MAX_STAMP_NS))
def test_odometry_round_trip(state, stamp):
    cov = np.diag([1.0, 2.0, 3.0, 4.0])
    cov[0, 2] = cov[2, 0] = 0.5
    got_stamp, got_state, got_cov = state_from_odometry(odometry(state, cov, stamp, "target"))
    assert got_stamp == stamp
    np.testing.assert_array_equal(got_state, state)
    np.testing.assert_array_equal(got_cov[np.ix_([0, 2], [0, 2])], cov[np.ix_([0, 2], [0, 2])])
    np.testing.assert_array_equal(np.diag(got_cov), np.diag(cov))


def test_odometry_yaw_defaults_to_the_velocity_and_can_be_given():
    msg = odometry([0, 0.0, 0, 1.0], None, 0, "target")
    assert 2 * math.atan2(
        msg.pose.pose.orientation.z, msg.pose.pose.orientation.w
    ) == pytest.approx(math.pi / 2)
    msg = odometry(
        [0, -1.0, 0, 0.0], None, 0, "robot", yaw=0.0
    )  # v_R < 0 moving against its heading
    assert msg.pose.pose.orientation.z == 0.0


@settings(max_examples=100, deadline=None)
@given(
    st.lists(
        st.tuples(
            st.sampled_from([TARGET_ID, ROBOT_ID]), st.floats(0, 1e5), st.floats(-math.pi, math.pi)
        ),
        max_size=5,
    ),
    st.integers(0, MAX_STAMP_NS),
)
def test_detections_round_trip_in_float64(dets, stamp):
    detections = [Detection(*d) for d in dets]
    got_stamp, sensor, got = detections_from_cloud(
        detections_cloud(stamp, (3.0, -4.0), detections)
    )
    assert got_stamp == stamp and got == detections
    if detections:
        np.testing.assert_array_equal(sensor, [3.0, -4.0])


def test_detections_cloud_has_rviz_fields_and_rejects_a_foreign_layout():
    msg = detections_cloud(0, (0.0, 0.0), [Detection(TARGET_ID, 10.0, 0.0)])
    assert [f.name for f in msg.fields][:3] == ["x", "y", "z"]
    assert msg.width == 1 and msg.point_step == 56 and len(msg.data) == 56
    with pytest.raises(ConversionError, match="lacks"):
        detections_from_cloud(PointCloud2())  # no fields
    msg.data = msg.data[:-8]
    with pytest.raises(ConversionError, match="bytes"):
        detections_from_cloud(msg)


def field(name, offset, datatype, count=1):
    return PointField(name=name, offset=offset, datatype=datatype, count=count)


F32, F64, U8, I16, U32 = (
    PointField.FLOAT32,
    PointField.FLOAT64,
    PointField.UINT8,
    PointField.INT16,
    PointField.UINT32,
)
#: A PCL-style layout: float32 values, a uint8 id, "_" padding fields (repeated), intensity,
#: fields listed out of memory order, 4 bytes of padding at the end of every point.
PCL_STYLE = [
    field("bearing", 4, F32),
    field("range", 0, F32),
    field("_", 8, U8, 3),
    field("object_id", 11, U8),
    field("sensor_x", 12, F32),
    field("sensor_y", 16, F32),
    field("intensity", 20, F32),
    field("_", 24, U8, 4),
]
SENSOR = {"sensor_x": 3.0, "sensor_y": -4.0}


@pytest.mark.parametrize("big_endian", [False, True])
def test_detections_from_cloud_reads_another_layout(big_endian):
    points = [
        {"range": 12.5, "bearing": -0.75, "object_id": 1, **SENSOR},
        {"range": 0.5, "bearing": 3.0, "object_id": 0, **SENSOR},
        {"range": 7.25, "bearing": 0.125, "object_id": 255, **SENSOR},
        {"range": 1.0, "bearing": 2.0, "object_id": 9, **SENSOR},
    ]
    msg = pack_cloud(
        PCL_STYLE, 32, points, height=2, row_padding=6, big_endian=big_endian, stamp_ns=7
    )
    stamp, sensor, got = detections_from_cloud(msg)
    # exact: every value is a float32 value; rows read in order, the row padding skipped
    assert stamp == 7 and sensor.tolist() == [3.0, -4.0]
    assert got == [Detection(p["object_id"], p["range"], p["bearing"]) for p in points]
    assert all(type(d.range) is float and type(d.object_id) is int for d in got)


def test_detections_from_cloud_widens_float32_exactly_and_reads_signed_ids():
    fields = [
        field("object_id", 0, I16),
        field("range", 2, F32),
        field("bearing", 6, F64),
        field("sensor_x", 14, F64),
        field("sensor_y", 22, F64),
    ]
    third = float(np.float32(1.0 / 3.0))
    msg = pack_cloud(
        fields,
        30,
        [{"object_id": -2, "range": third, "bearing": math.pi, "sensor_x": 0.1, "sensor_y": 0.2}],
    )
    _, sensor, got = detections_from_cloud(msg)
    assert got == [Detection(-2, third, math.pi)] and sensor.tolist() == [0.1, 0.2]


@pytest.mark.parametrize(
    "fields, point_step, reason",
    [
        ([f for f in PCL_STYLE if f.name != "sensor_y"], 32, "lacks the field\\(s\\) sensor_y"),
        (PCL_STYLE + [field("range", 28, F32)], 32, "more than once"),
        ([field("range", 0, F32, 2)] + PCL_STYLE[:1] + PCL_STYLE[3:], 32, "count 2"),
        ([field("range", 0, U32)] + PCL_STYLE[:1] + PCL_STYLE[3:], 32, "expected a floating"),
        (
            [field("object_id", 8, F32)]
            + [f for f in PCL_STYLE if f.name not in ("object_id", "_")],
            32,
            "expected an integer",
        ),
        ([field("range", 2, F32)] + PCL_STYLE[:1] + PCL_STYLE[3:], 32, "overlap"),
        (PCL_STYLE, 27, "overruns point_step 27"),
        (PCL_STYLE + [field("normal", 0, 9)], 32, "unknown datatype"),
    ],
)
def test_detections_from_cloud_rejects_an_invalid_layout_with_its_reason(
    fields, point_step, reason
):
    point = {"range": 1.0, "bearing": 0.0, "object_id": 0, "sensor_x": 0.0, "sensor_y": 0.0}
    good = pack_cloud(PCL_STYLE, 32, [point])
    good.fields, good.point_step, good.row_step = fields, point_step, point_step
    good.data = bytes(good.data)[:point_step] + bytes(max(0, point_step - 32))
    with pytest.raises(ConversionError, match=reason):
        detections_from_cloud(good)


def test_detections_from_cloud_rejects_inconsistent_sizes():
    point = {"range": 1.0, "bearing": 0.0, "object_id": 0, "sensor_x": 0.0, "sensor_y": 0.0}
    msg = pack_cloud(PCL_STYLE, 32, [point, point], height=1, row_padding=4)
    assert len(detections_from_cloud(msg)[2]) == 2
    short = pack_cloud(PCL_STYLE, 32, [point, point])
    short.data = bytes(short.data)[:-1]
    with pytest.raises(ConversionError, match="holds 63 bytes, expected row_step 64 x height 1"):
        detections_from_cloud(short)
    overlapping_rows = pack_cloud(PCL_STYLE, 32, [point, point], height=2)
    overlapping_rows.row_step, overlapping_rows.width = 31, 1
    with pytest.raises(ConversionError, match="row_step 31 is less than"):
        detections_from_cloud(overlapping_rows)


@pytest.mark.parametrize("speed", [8.0, -9.0])
def test_command_is_a_world_frame_velocity_and_keeps_the_sign_of_v_r(speed):
    msg = command_twist(1_500_000_000, 0.3, speed)
    # what any tool plots: the velocity v_R (cos, sin) theta_R in map, no rate
    assert msg.header.frame_id == "map"
    linear, angular = msg.twist.linear, msg.twist.angular
    assert (linear.x, linear.y) == (speed * math.cos(0.3), speed * math.sin(0.3))
    assert (linear.z, angular.x, angular.y, angular.z) == (0, 0, 0, 0)
    stamp, heading, got_speed = command_from_twist(msg, speed)
    assert stamp == 1_500_000_000 and abs(heading - 0.3) <= 1e-15
    assert got_speed == pytest.approx(speed, rel=1e-15)


def test_command_heading_comes_from_the_velocity_and_the_sign_of_v_r():
    """With v_R < 0 the robot moves against its heading: the same velocity is heading 0 for a
    robot with v_R > 0 and heading pi for one with v_R < 0."""
    msg = command_twist(0, 0.0, 2.0)  # moving along +x
    assert command_from_twist(msg, 2.0)[1:] == (0.0, 2.0)
    assert command_from_twist(msg, -2.0)[1:] == (math.pi, -2.0)
    for heading in (math.pi, -math.pi, math.nextafter(-math.pi, 0.0), 3.0, -3.0, 7.0):
        for speed in (8.0, -9.0):
            got = command_from_twist(command_twist(0, heading, speed), speed)[1]
            assert -math.pi < got <= math.pi and angle_between(got, heading) <= 1e-15


def test_command_reader_rejects_what_is_not_this_contract():
    good = command_twist(0, 0.4, 8.0)
    assert command_from_twist(good, 8.0)[0] == 0

    def changed(**fields):
        msg = command_twist(0, 0.4, 8.0)
        for path, value in fields.items():
            part, name = path.split("_")
            setattr(getattr(msg.twist, part), name, value)
        return msg

    old_contract = changed(angular_z=0.4)  # the heading in the rate field
    for msg, reason in (
        (old_contract, "angular"),
        (changed(angular_x=1e-3), "angular"),
        (changed(linear_z=0.5), "linear.z"),
        (changed(linear_x=0.0, linear_y=0.0), "zero"),
        (changed(linear_x=math.nan), "non-finite"),
        (changed(angular_z=math.inf), "non-finite"),
        (changed(linear_x=1.5e308, linear_y=1.5e308), "overflows"),
    ):
        with pytest.raises(ConversionError, match=reason):
            command_from_twist(msg, 8.0)
    odom_frame = command_twist(0, 0.4, 8.0, frame_id="odom")
    with pytest.raises(ConversionError, match="frame"):
        command_from_twist(odom_frame, 8.0)
    assert command_from_twist(odom_frame, 8.0, frame_id="odom")[1] == pytest.approx(0.4, abs=1e-15)
    for robot_speed in (0.0, math.nan, "8"):
        with pytest.raises(ConversionError, match="speed"):
            command_from_twist(good, robot_speed)


def test_command_builder_refuses_a_speed_that_cannot_carry_the_heading():
    for speed in (0.0, -0.0, 5e-324, math.inf):
        with pytest.raises(ConversionError):
            command_twist(0, 0.3, speed)
    # the smallest normal speed still carries it within the tolerance
    tiny = 2.2250738585072014e-308
    heading = command_from_twist(command_twist(0, 0.3, tiny), tiny)[1]
    assert angle_between(heading, 0.3) <= HEADING_TOLERANCE


def test_bad_values_raise_conversion_error():
    for call in (
        lambda: odometry([0, 0, math.nan, 0], None, 0, "t"),
        lambda: command_twist(0, math.inf, 1.0),
        lambda: ns_to_time(-1),
        lambda: seconds_to_ns(math.nan),
    ):
        with pytest.raises(ConversionError):
            call()
    assert time_to_ns(ns_to_time(12_345_678_901)) == 12_345_678_901


def test_readme_shows_the_current_topic_table():
    readme = (Path(__file__).resolve().parents[2] / "README.md").read_text()
    assert topics.markdown_table() in readme, (
        "regenerate the README's topic table from topics.markdown_table()"
    )
