"""Message <-> array conversions for every topic of ``topics.py`` (standard common_interfaces
types only). Stamps are integer nanoseconds of ROS time; state vectors are [x, vx, y, vy].

Every ``*_from_*`` function raises :class:`ConversionError` (a ValueError) for a message it
cannot read, and every message builder raises it for values no message can carry (a stamp
outside builtin_interfaces/Time, a non-finite state, a frame id that is not a string), never
another exception.
"""
from __future__ import annotations

import math
import operator
from dataclasses import dataclass
from typing import Iterable

import numpy as np
from builtin_interfaces.msg import Time
from geometry_msgs.msg import TwistStamped
from nav_msgs.msg import Odometry
from numpy.typing import ArrayLike, NDArray
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import PointCloud2, PointField

from los_interfaces_py import timebase
from los_interfaces_py.measurement import VX, VY, X, Y, position_from_range_bearing
from los_interfaces_py.timebase import NS_PER_S

MAP_FRAME = "map"
TARGET_ID, ROBOT_ID = 0, 1
OBJECT_NAMES = {TARGET_ID: "target", ROBOT_ID: "robot"}
#: The latest stamp builtin_interfaces/Time holds (int32 sec); a later one would wrap on the wire.
MAX_STAMP_NS = (2**31 - 1) * NS_PER_S + NS_PER_S - 1


class ConversionError(ValueError):
    """A message does not carry what its topic promises."""


# --------------------------------------------------------------------------- time
def _stamp_ns(stamp_ns: int) -> int:
    """A stamp as an int in [0, MAX_STAMP_NS] (an integral float is accepted)."""
    if isinstance(stamp_ns, bool):
        raise ConversionError(f"stamp must be an integer number of ns, got {stamp_ns!r}")
    try:
        stamp = operator.index(stamp_ns)
    except TypeError:
        value = _as_float("stamp", stamp_ns)
        if not (math.isfinite(value) and value.is_integer()):
            raise ConversionError(f"stamp must be an integer number of ns, got {stamp_ns!r}")
        stamp = int(value)
    if stamp < 0:
        raise ConversionError(f"negative stamp {stamp} ns")
    if stamp > MAX_STAMP_NS:
        raise ConversionError(f"stamp {stamp} ns is beyond builtin_interfaces/Time (int32 seconds)")
    return stamp


def _frame(name: str, frame_id: str) -> str:
    if not isinstance(frame_id, str) or "\x00" in frame_id:
        raise ConversionError(f"{name} must be a string without NUL, got {frame_id!r}")
    return frame_id


def ns_to_time(stamp_ns: int) -> Time:
    """builtin_interfaces/Time of a stamp in ns (0 <= stamp_ns <= MAX_STAMP_NS)."""
    stamp_ns = _stamp_ns(stamp_ns)
    return Time(sec=stamp_ns // NS_PER_S, nanosec=stamp_ns % NS_PER_S)


def time_to_ns(stamp: Time) -> int:
    """Stamp in ns of a builtin_interfaces/Time; a time before 0 is not a stamp of this project."""
    try:
        stamp_ns = int(stamp.sec) * NS_PER_S + int(stamp.nanosec)
    except (AttributeError, TypeError, ValueError, OverflowError) as error:
        raise ConversionError(f"not a readable stamp: {error}") from None
    if stamp_ns < 0:
        raise ConversionError(f"negative stamp {stamp_ns} ns")
    return stamp_ns


def seconds_to_ns(seconds: float) -> int:
    """``timebase.seconds_to_ns`` (an int exactly, else round half to even of seconds * 1e9),
    raising ConversionError for what it refuses."""
    try:
        return timebase.seconds_to_ns(seconds)
    except timebase.TimeBaseError as error:
        raise ConversionError(str(error)) from None


def clock_message(stamp_ns: int) -> Clock:
    return Clock(clock=ns_to_time(stamp_ns))


# --------------------------------------------------------------------------- values
def _as_float(name: str, value: float) -> float:
    """float(value) of a number (a string is not one), else ConversionError."""
    if isinstance(value, (str, bytes, bytearray)):
        raise ConversionError(f"{name} must be a number, got {value!r}")
    try:
        return float(value)
    except (TypeError, ValueError, OverflowError):
        raise ConversionError(f"{name} must be a number, got {value!r}") from None


def _finite_float(name: str, value: float) -> float:
    value = _as_float(name, value)
    if not math.isfinite(value):
        raise ConversionError(f"non-finite {name} {value!r}")
    return value


def _finite_array(name: str, values: ArrayLike, shape: tuple[int, ...]) -> NDArray[np.float64]:
    """``values`` as a finite float array of ``shape`` (a state is flattened first)."""
    try:
        array = np.asarray(values, dtype=float)
    except (TypeError, ValueError, OverflowError):
        raise ConversionError(f"{name} must be numbers of shape {shape}, got {values!r}") from None
    if len(shape) == 1:
        array = array.reshape(-1)
    if array.shape != shape:
        raise ConversionError(f"{name} must have shape {shape}, got {array.shape}")
    if not np.all(np.isfinite(array)):
        raise ConversionError(f"{name} must be finite (non-finite numbers in {array!r})")
    return array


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
    state = _finite_array("state", state, (4,))
    msg = Odometry()
    msg.header.stamp = ns_to_time(stamp_ns)
    msg.header.frame_id = _frame("frame_id", frame_id)
    msg.child_frame_id = _frame("child_frame_id", child_frame_id)
    msg.pose.pose.position.x, msg.pose.pose.position.y = float(state[X]), float(state[Y])
    if yaw is None:
        yaw = math.atan2(state[VY], state[VX]) if (state[VX] or state[VY]) else 0.0
    else:
        yaw = _finite_float("yaw", yaw)
    msg.pose.pose.orientation.z, msg.pose.pose.orientation.w = math.sin(yaw / 2.0), math.cos(yaw / 2.0)
    msg.twist.twist.linear.x, msg.twist.twist.linear.y = float(state[VX]), float(state[VY])
    if covariance is not None:
        cov = _finite_array("covariance", covariance, (4, 4))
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
    except (AttributeError, TypeError, ValueError, OverflowError) as error:
        raise ConversionError(f"not a readable Odometry: {error}") from None
    if not np.all(np.isfinite(state)):
        raise ConversionError(f"non-finite state in Odometry: {state!r}")
    if not (np.all(np.isfinite(pose_cov)) and np.all(np.isfinite(twist_cov))):
        raise ConversionError("non-finite covariance in Odometry")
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
    """A PointCloud2 with one point per detection (the layout of ``DETECTION_DTYPE``).

    Range and bearing are carried as given, NaN included (a faulty sensor); the reader checks
    them. The sensor position (first two numbers of ``sensor_position``) must be finite and
    every object id an integer in [0, 2**32).
    """
    try:
        detections = list(detections)
        values = [(operator.index(d.object_id), _as_float("range", d.range), _as_float("bearing", d.bearing))
                  for d in detections]
    except (AttributeError, TypeError, ValueError, OverflowError) as error:
        raise ConversionError(f"detections must be Detection(int id, float range, float bearing): {error}") from None
    try:
        sensor = np.asarray(sensor_position, dtype=float).reshape(-1)[:2]
    except (TypeError, ValueError, OverflowError):
        sensor = np.empty(0)
    if sensor.shape != (2,) or not np.all(np.isfinite(sensor)):
        raise ConversionError(f"sensor position must be 2 finite numbers, got {sensor_position!r}")
    points = np.zeros(len(values), dtype=DETECTION_DTYPE)
    for i, (object_id, rng, bearing) in enumerate(values):
        if not 0 <= object_id < 2**32:
            raise ConversionError(f"object id {object_id} does not fit the cloud's uint32 field")
        # x, y are for display only; a detection that has no position (a faulty sensor) gets NaN,
        # one beyond float32 gets inf
        with np.errstate(over="ignore", invalid="ignore"):
            finite = math.isfinite(rng) and math.isfinite(bearing)
            x, y = position_from_range_bearing((rng, bearing), sensor) if finite else (math.nan, math.nan)
            points[i] = (x, y, 0.0, rng, bearing, object_id, sensor[0], sensor[1])
    msg = PointCloud2()
    msg.header.stamp = ns_to_time(stamp_ns)
    msg.header.frame_id = _frame("frame_id", frame_id)
    msg.height, msg.width = 1, len(detections)
    msg.fields = list(_POINT_FIELDS)
    msg.is_bigendian = False
    msg.point_step = DETECTION_DTYPE.itemsize
    msg.row_step = msg.point_step * msg.width
    msg.data = points.tobytes()
    msg.is_dense = all(math.isfinite(rng) and math.isfinite(bearing) for _, rng, bearing in values)
    return msg


def detections_from_cloud(msg: PointCloud2) -> tuple[int, NDArray[np.float64], list[Detection]]:
    """(stamp_ns, sensor position, detections) of a detections cloud."""
    try:
        names = {f.name: (f.offset, f.datatype, f.count) for f in msg.fields}
        expected = {f.name: (f.offset, f.datatype, f.count) for f in _POINT_FIELDS}
        if (names != expected or len(msg.fields) != len(_POINT_FIELDS)
                or msg.point_step != DETECTION_DTYPE.itemsize or msg.is_bigendian):
            raise ConversionError(f"detections cloud has an unexpected layout: fields {sorted(names)}")
        count = int(msg.width) * int(msg.height)
        data = bytes(msg.data)
        if len(data) != count * DETECTION_DTYPE.itemsize:
            raise ConversionError(f"detections cloud holds {len(data)} bytes for {count} points")
        points = np.frombuffer(data, dtype=DETECTION_DTYPE)
        stamp = time_to_ns(msg.header.stamp)
    except ConversionError:
        raise
    except (AttributeError, TypeError, ValueError, OverflowError) as error:
        raise ConversionError(f"not a readable detections cloud: {error}") from None
    if count == 0:
        return stamp, np.full(2, np.nan), []
    sensor = np.array([points["sensor_x"][0], points["sensor_y"][0]])
    detections = [Detection(int(p["object_id"]), float(p["range"]), float(p["bearing"])) for p in points]
    return stamp, sensor, detections


# --------------------------------------------------------------------------- commands
def command_twist(stamp_ns: int, heading: float, speed: float, frame_id: str = MAP_FRAME) -> TwistStamped:
    """Steering command: world-frame velocity v_R (cos theta_R, sin theta_R), theta_R in angular.z."""
    heading, speed = _finite_float("command heading", heading), _finite_float("command speed", speed)
    msg = TwistStamped()
    msg.header.stamp = ns_to_time(stamp_ns)
    msg.header.frame_id = _frame("frame_id", frame_id)
    msg.twist.linear.x = speed * math.cos(heading)
    msg.twist.linear.y = speed * math.sin(heading)
    msg.twist.angular.z = heading
    return msg


def command_from_twist(msg: TwistStamped) -> tuple[int, float, float]:
    """(stamp_ns, heading theta_R, signed speed v_R) of a steering command."""
    try:
        heading = float(msg.twist.angular.z)
        vx, vy = float(msg.twist.linear.x), float(msg.twist.linear.y)
        stamp = time_to_ns(msg.header.stamp)
    except (AttributeError, TypeError, ValueError, OverflowError) as error:
        raise ConversionError(f"not a readable command: {error}") from None
    if not (math.isfinite(heading) and math.isfinite(vx) and math.isfinite(vy)):
        raise ConversionError("non-finite command")
    speed = vx * math.cos(heading) + vy * math.sin(heading)
    if not math.isfinite(speed):   # a velocity near the float limit overflows the projection
        raise ConversionError(f"non-finite command speed from velocity ({vx!r}, {vy!r})")
    return stamp, heading, speed
