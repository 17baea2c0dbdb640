"""Message <-> array conversions for every topic of ``topics.py`` (standard common_interfaces
types only). Stamps are integer nanoseconds of ROS time; state vectors are [x, vx, y, vy].

Every ``*_from_*`` function raises :class:`ConversionError` (a ValueError) for a message it
cannot read, never another exception.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Iterable

import numpy as np
from builtin_interfaces.msg import Time
from geometry_msgs.msg import TwistStamped
from nav_msgs.msg import Odometry
from numpy.typing import ArrayLike, NDArray
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import PointCloud2, PointField

from los_interfaces_py.measurement import VX, VY, X, Y, position_from_range_bearing

MAP_FRAME = "map"
TARGET_ID, ROBOT_ID = 0, 1
OBJECT_NAMES = {TARGET_ID: "target", ROBOT_ID: "robot"}
NS_PER_S = 1_000_000_000


class ConversionError(ValueError):
    """A message does not carry what its topic promises."""


# --------------------------------------------------------------------------- time
def ns_to_time(stamp_ns: int) -> Time:
    if stamp_ns < 0:
        raise ConversionError(f"negative stamp {stamp_ns} ns")
    return Time(sec=int(stamp_ns // NS_PER_S), nanosec=int(stamp_ns % NS_PER_S))


def time_to_ns(stamp: Time) -> int:
    return int(stamp.sec) * NS_PER_S + int(stamp.nanosec)


def seconds_to_ns(seconds: float) -> int:
    if not math.isfinite(seconds):
        raise ConversionError(f"non-finite time {seconds!r}")
    return int(round(seconds * NS_PER_S))


def clock_message(stamp_ns: int) -> Clock:
    return Clock(clock=ns_to_time(stamp_ns))


# --------------------------------------------------------------------------- odometry
def odometry(state: ArrayLike, covariance: ArrayLike | None, stamp_ns: int, child_frame_id: str,
             frame_id: str = MAP_FRAME, yaw: float | None = None) -> Odometry:
    """Odometry of a state [x, vx, y, vy] with optional 4x4 covariance.

    Orientation is ``yaw`` (the robot passes its heading theta_R, which points against its
    motion when v_R < 0), by default the direction of the velocity (0 at rest); twist is the
    world-frame velocity.
    Covariance: pose.covariance carries the (x, y) block, twist.covariance the (vx, vy) block;
    the position-velocity cross terms have no place in Odometry and are dropped.
    """
    state = np.asarray(state, dtype=float).reshape(-1)
    if state.shape != (4,) or not np.all(np.isfinite(state)):
        raise ConversionError(f"state must be 4 finite numbers, got {state!r}")
    msg = Odometry()
    msg.header.stamp = ns_to_time(stamp_ns)
    msg.header.frame_id = frame_id
    msg.child_frame_id = child_frame_id
    msg.pose.pose.position.x, msg.pose.pose.position.y = float(state[X]), float(state[Y])
    if yaw is None:
        yaw = math.atan2(state[VY], state[VX]) if (state[VX] or state[VY]) else 0.0
    msg.pose.pose.orientation.z, msg.pose.pose.orientation.w = math.sin(yaw / 2.0), math.cos(yaw / 2.0)
    msg.twist.twist.linear.x, msg.twist.twist.linear.y = float(state[VX]), float(state[VY])
    if covariance is not None:
        cov = np.asarray(covariance, dtype=float)
        if cov.shape != (4, 4) or not np.all(np.isfinite(cov)):
            raise ConversionError("covariance must be a finite 4x4 matrix")
        pose_cov, twist_cov = np.zeros((6, 6)), np.zeros((6, 6))
        pose_cov[:2, :2] = cov[np.ix_([X, Y], [X, Y])]
        twist_cov[:2, :2] = cov[np.ix_([VX, VY], [VX, VY])]
        msg.pose.covariance = pose_cov.reshape(-1).tolist()
        msg.twist.covariance = twist_cov.reshape(-1).tolist()
    return msg


def state_from_odometry(msg: Odometry) -> tuple[int, NDArray[np.float64], NDArray[np.float64]]:
    """(stamp_ns, state [x, vx, y, vy], 4x4 covariance without cross terms) of an Odometry."""
    try:
        p, v = msg.pose.pose.position, msg.twist.twist.linear
        state = np.array([p.x, v.x, p.y, v.y], dtype=float)
        pose_cov = np.asarray(msg.pose.covariance, dtype=float).reshape(6, 6)
        twist_cov = np.asarray(msg.twist.covariance, dtype=float).reshape(6, 6)
        stamp = time_to_ns(msg.header.stamp)
    except (AttributeError, TypeError, ValueError) as error:
        raise ConversionError(f"not a readable Odometry: {error}") from None
    if not np.all(np.isfinite(state)):
        raise ConversionError(f"non-finite state in Odometry: {state!r}")
    cov = np.zeros((4, 4))
    cov[np.ix_([X, Y], [X, Y])] = pose_cov[:2, :2]
    cov[np.ix_([VX, VY], [VX, VY])] = twist_cov[:2, :2]
    return stamp, state, cov


# --------------------------------------------------------------------------- detections
DETECTION_DTYPE = np.dtype({
    "names": ["x", "y", "z", "range", "bearing", "object_id", "sensor_x", "sensor_y"],
    "formats": ["<f4", "<f4", "<f4", "<f8", "<f8", "<u4", "<f8", "<f8"],
    "offsets": [0, 4, 8, 16, 24, 32, 40, 48],
    "itemsize": 56,
})
_POINT_FIELDS = [PointField(name="x", offset=0, datatype=PointField.FLOAT32, count=1),
                 PointField(name="y", offset=4, datatype=PointField.FLOAT32, count=1),
                 PointField(name="z", offset=8, datatype=PointField.FLOAT32, count=1),
                 PointField(name="range", offset=16, datatype=PointField.FLOAT64, count=1),
                 PointField(name="bearing", offset=24, datatype=PointField.FLOAT64, count=1),
                 PointField(name="object_id", offset=32, datatype=PointField.UINT32, count=1),
                 PointField(name="sensor_x", offset=40, datatype=PointField.FLOAT64, count=1),
                 PointField(name="sensor_y", offset=48, datatype=PointField.FLOAT64, count=1)]


@dataclass(frozen=True)
class Detection:
    object_id: int         # TARGET_ID or ROBOT_ID
    range: float           # [m]
    bearing: float         # [rad]


def detections_cloud(stamp_ns: int, sensor_position: ArrayLike, detections: Iterable[Detection],
                     frame_id: str = MAP_FRAME) -> PointCloud2:
    """A PointCloud2 with one point per detection (the layout of ``DETECTION_DTYPE``)."""
    detections = list(detections)
    sensor = np.asarray(sensor_position, dtype=float)[:2]
    points = np.zeros(len(detections), dtype=DETECTION_DTYPE)
    for i, d in enumerate(detections):
        finite = math.isfinite(d.range) and math.isfinite(d.bearing)
        # x, y are for display only; a detection that has no position (a faulty sensor) gets NaN
        x, y = position_from_range_bearing((d.range, d.bearing), sensor) if finite else (math.nan, math.nan)
        points[i] = (x, y, 0.0, d.range, d.bearing, d.object_id, sensor[0], sensor[1])
    msg = PointCloud2()
    msg.header.stamp = ns_to_time(stamp_ns)
    msg.header.frame_id = frame_id
    msg.height, msg.width = 1, len(detections)
    msg.fields = list(_POINT_FIELDS)
    msg.is_bigendian = False
    msg.point_step = DETECTION_DTYPE.itemsize
    msg.row_step = msg.point_step * msg.width
    msg.data = points.tobytes()
    msg.is_dense = all(math.isfinite(d.range) and math.isfinite(d.bearing) for d in detections)
    return msg


def detections_from_cloud(msg: PointCloud2) -> tuple[int, NDArray[np.float64], list[Detection]]:
    """(stamp_ns, sensor position, detections) of a detections cloud."""
    try:
        names = {f.name: (f.offset, f.datatype) for f in msg.fields}
        expected = {f.name: (f.offset, f.datatype) for f in _POINT_FIELDS}
        if names != expected or msg.point_step != DETECTION_DTYPE.itemsize or msg.is_bigendian:
            raise ConversionError(f"detections cloud has an unexpected layout: fields {sorted(names)}")
        count = int(msg.width) * int(msg.height)
        data = bytes(msg.data)
        if len(data) != count * DETECTION_DTYPE.itemsize:
            raise ConversionError(f"detections cloud holds {len(data)} bytes for {count} points")
        points = np.frombuffer(data, dtype=DETECTION_DTYPE)
        stamp = time_to_ns(msg.header.stamp)
    except ConversionError:
        raise
    except (AttributeError, TypeError, ValueError) as error:
        raise ConversionError(f"not a readable detections cloud: {error}") from None
    if count == 0:
        return stamp, np.full(2, np.nan), []
    sensor = np.array([points["sensor_x"][0], points["sensor_y"][0]])
    detections = [Detection(int(p["object_id"]), float(p["range"]), float(p["bearing"])) for p in points]
    return stamp, sensor, detections


# --------------------------------------------------------------------------- commands
def command_twist(stamp_ns: int, heading: float, speed: float, frame_id: str = MAP_FRAME) -> TwistStamped:
    """Steering command: world-frame velocity v_R (cos theta_R, sin theta_R), theta_R in angular.z."""
    if not (math.isfinite(heading) and math.isfinite(speed)):
        raise ConversionError(f"non-finite command heading={heading!r} speed={speed!r}")
    msg = TwistStamped()
    msg.header.stamp = ns_to_time(stamp_ns)
    msg.header.frame_id = frame_id
    msg.twist.linear.x = speed * math.cos(heading)
    msg.twist.linear.y = speed * math.sin(heading)
    msg.twist.angular.z = float(heading)
    return msg


def command_from_twist(msg: TwistStamped) -> tuple[int, float, float]:
    """(stamp_ns, heading theta_R, signed speed v_R) of a steering command."""
    try:
        heading = float(msg.twist.angular.z)
        vx, vy = float(msg.twist.linear.x), float(msg.twist.linear.y)
        stamp = time_to_ns(msg.header.stamp)
    except (AttributeError, TypeError, ValueError) as error:
        raise ConversionError(f"not a readable command: {error}") from None
    if not (math.isfinite(heading) and math.isfinite(vx) and math.isfinite(vy)):
        raise ConversionError("non-finite command")
    speed = vx * math.cos(heading) + vy * math.sin(heading)
    return stamp, heading, speed
