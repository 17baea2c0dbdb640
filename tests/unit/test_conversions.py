"""Message <-> array conversions and the topic table."""
import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from sensor_msgs.msg import PointCloud2

from los_interfaces_py import topics
from los_interfaces_py.conversions import (MAX_STAMP_NS, ROBOT_ID, TARGET_ID, ConversionError, Detection,
                                           command_from_twist, command_twist, detections_cloud, detections_from_cloud,
                                           ns_to_time, odometry, seconds_to_ns, state_from_odometry, time_to_ns)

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
    assert 2 * math.atan2(msg.pose.pose.orientation.z, msg.pose.pose.orientation.w) == pytest.approx(math.pi / 2)
    msg = odometry([0, -1.0, 0, 0.0], None, 0, "robot", yaw=0.0)  # v_R < 0 moving against its heading
    assert msg.pose.pose.orientation.z == 0.0


@settings(max_examples=100, deadline=None)
@given(st.lists(st.tuples(st.sampled_from([TARGET_ID, ROBOT_ID]), st.floats(0, 1e5), st.floats(-math.pi, math.pi)),
                max_size=5), st.integers(0, MAX_STAMP_NS))
def test_detections_round_trip_in_float64(dets, stamp):
    detections = [Detection(*d) for d in dets]
    got_stamp, sensor, got = detections_from_cloud(detections_cloud(stamp, (3.0, -4.0), detections))
    assert got_stamp == stamp and got == detections
    if detections:
        np.testing.assert_array_equal(sensor, [3.0, -4.0])


def test_detections_cloud_has_rviz_fields_and_rejects_a_foreign_layout():
    msg = detections_cloud(0, (0.0, 0.0), [Detection(TARGET_ID, 10.0, 0.0)])
    assert [f.name for f in msg.fields][:3] == ["x", "y", "z"]
    assert msg.width == 1 and msg.point_step == 56 and len(msg.data) == 56
    with pytest.raises(ConversionError):
        detections_from_cloud(PointCloud2())  # no fields
    msg.data = msg.data[:-8]
    with pytest.raises(ConversionError):
        detections_from_cloud(msg)


@pytest.mark.parametrize("speed", [8.0, -9.0])
def test_command_round_trip_keeps_the_sign_of_v_r(speed):
    stamp, heading, got_speed = command_from_twist(command_twist(1_500_000_000, 0.3, speed))
    assert (stamp, heading) == (1_500_000_000, 0.3)
    assert got_speed == pytest.approx(speed)


def test_bad_values_raise_conversion_error():
    for call in (lambda: odometry([0, 0, math.nan, 0], None, 0, "t"), lambda: command_twist(0, math.inf, 1.0),
                 lambda: ns_to_time(-1), lambda: seconds_to_ns(math.nan)):
        with pytest.raises(ConversionError):
            call()
    assert time_to_ns(ns_to_time(12_345_678_901)) == 12_345_678_901


def test_readme_shows_the_current_topic_table():
    readme = (Path(__file__).resolve().parents[2] / "README.md").read_text()
    assert topics.markdown_table() in readme, "regenerate the README's topic table from topics.markdown_table()"
