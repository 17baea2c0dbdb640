"""Message <-> array conversions for every topic of ``topics.py`` (standard common_interfaces
types only). Stamps are integer nanoseconds of ROS time; state vectors are [x, vx, y, vy].

Every ``*_from_*`` function raises :class:`ConversionError` (a ValueError) for a message it
cannot read, and every message builder raises it for values no message can carry (a stamp
outside builtin_interfaces/Time, a non-finite state, a frame id that is not a string), never
another exception.
"""

from __future__ import annotations

import functools
import math
import operator
from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np
from builtin_interfaces.msg import Time
from geometry_msgs.msg import TwistStamped
from nav_msgs.msg import Odometry
from numpy.typing import ArrayLike, NDArray
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import PointCloud2, PointField

from los_interfaces_py import timebase
from los_interfaces_py.measurement import VX, VY, X, Y, position_from_range_bearing, wrap_angle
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
        raise ConversionError(
            f"stamp {stamp} ns is beyond builtin_interfaces/Time (int32 seconds)"
        )
    return stamp


def _frame(name: str, frame_id: str) -> str:
    if not isinstance(frame_id, str) or "\x00" in frame_id:
        raise ConversionError(f"{name} must be a string without NUL, got {frame_id!r}")
    try:
        frame_id.encode("utf-8")
    except UnicodeEncodeError:  # a lone surrogate: no ROS string (UTF-8 on the wire) holds it
        raise ConversionError(f"{name} must be valid Unicode text, got {frame_id!r}") from None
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
def odometry(
    state: ArrayLike,
    covariance: ArrayLike | None,
    stamp_ns: int,
    child_frame_id: str,
    frame_id: str = MAP_FRAME,
    yaw: float | None = None,
) -> Odometry:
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
    msg.pose.pose.orientation.z, msg.pose.pose.orientation.w = (
        math.sin(yaw / 2.0),
        math.cos(yaw / 2.0),
    )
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
DETECTION_DTYPE = np.dtype(
    {
        "names": ["x", "y", "z", "range", "bearing", "object_id", "sensor_x", "sensor_y"],
        "formats": ["<f4", "<f4", "<f4", "<f8", "<f8", "<u4", "<f8", "<f8"],
        "offsets": [0, 4, 8, 16, 24, 32, 40, 48],
        "itemsize": 56,
    }
)
_POINT_FIELDS = [
    PointField(name="x", offset=0, datatype=PointField.FLOAT32, count=1),
    PointField(name="y", offset=4, datatype=PointField.FLOAT32, count=1),
    PointField(name="z", offset=8, datatype=PointField.FLOAT32, count=1),
    PointField(name="range", offset=16, datatype=PointField.FLOAT64, count=1),
    PointField(name="bearing", offset=24, datatype=PointField.FLOAT64, count=1),
    PointField(name="object_id", offset=32, datatype=PointField.UINT32, count=1),
    PointField(name="sensor_x", offset=40, datatype=PointField.FLOAT64, count=1),
    PointField(name="sensor_y", offset=48, datatype=PointField.FLOAT64, count=1),
]


@dataclass(frozen=True)
class Detection:
    object_id: int  # TARGET_ID or ROBOT_ID
    range: float  # [m]
    bearing: float  # [rad]


def detections_cloud(
    stamp_ns: int,
    sensor_position: ArrayLike,
    detections: Iterable[Detection],
    frame_id: str = MAP_FRAME,
) -> PointCloud2:
    """A PointCloud2 with one point per detection (the layout of ``DETECTION_DTYPE``).

    Range and bearing are carried as given, NaN included (a faulty sensor); the reader checks
    them. The sensor position (first two numbers of ``sensor_position``) must be finite and
    every object id an integer in [0, 2**32).
    """
    try:
        detections = list(detections)
        values = [
            (
                operator.index(d.object_id),
                _as_float("range", d.range),
                _as_float("bearing", d.bearing),
            )
            for d in detections
        ]
    except (AttributeError, TypeError, ValueError, OverflowError) as error:
        raise ConversionError(
            f"detections must be Detection(int id, float range, float bearing): {error}"
        ) from None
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
            x, y = (
                position_from_range_bearing((rng, bearing), sensor)
                if finite
                else (math.nan, math.nan)
            )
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


#: numpy type of each PointField datatype (sensor_msgs/PointField, Jazzy: 1..8).
_POINT_TYPES = {
    PointField.INT8: "i1",
    PointField.UINT8: "u1",
    PointField.INT16: "i2",
    PointField.UINT16: "u2",
    PointField.INT32: "i4",
    PointField.UINT32: "u4",
    PointField.FLOAT32: "f4",
    PointField.FLOAT64: "f8",
}
_POINT_SIZES = {datatype: np.dtype(code).itemsize for datatype, code in _POINT_TYPES.items()}
_FLOATING = frozenset({PointField.FLOAT32, PointField.FLOAT64})
_INTEGER = frozenset(
    {
        PointField.INT8,
        PointField.UINT8,
        PointField.INT16,
        PointField.UINT16,
        PointField.INT32,
        PointField.UINT32,
    }
)
#: The fields detections_from_cloud reads, with the datatypes it accepts for each (count 1).
READ_FIELDS = {
    "range": _FLOATING,
    "bearing": _FLOATING,
    "object_id": _INTEGER,
    "sensor_x": _FLOATING,
    "sensor_y": _FLOATING,
}


def _cloud_int(name: str, value: int) -> int:
    try:
        number = operator.index(value)
    except TypeError:
        raise ConversionError(f"cloud {name} must be an integer, got {value!r}") from None
    if number < 0:
        raise ConversionError(f"cloud {name} must be >= 0, got {number}")
    return number


def _cloud_fields(fields, point_step: int) -> dict[str, tuple[int, int]]:
    """{read field: (offset, datatype)} of a cloud's fields after checking every field: a
    known datatype, inside point_step; the read fields once each, count 1, an accepted
    datatype and no two of them sharing a byte. Other fields (x, y, z, padding, anything)
    are only checked to fit."""
    read: dict[str, tuple[int, int]] = {}
    for field in fields:
        name = field.name
        offset, datatype = _cloud_int("field offset", field.offset), field.datatype
        count = _cloud_int("field count", field.count)
        if datatype not in _POINT_TYPES:
            raise ConversionError(f"cloud field {name!r} has an unknown datatype {datatype!r}")
        size = _POINT_SIZES[datatype]
        if offset + size * count > point_step:
            raise ConversionError(
                f"cloud field {name!r} (offset {offset}, {count} x {size} "
                f"bytes) overruns point_step {point_step}"
            )
        if name not in READ_FIELDS:
            continue
        if name in read:
            raise ConversionError(f"cloud field {name!r} appears more than once")
        if count != 1:
            raise ConversionError(f"cloud field {name!r} has count {count}, expected 1")
        if datatype not in READ_FIELDS[name]:
            kind = "a floating" if READ_FIELDS[name] is _FLOATING else "an integer"
            raise ConversionError(
                f"cloud field {name!r} has datatype {datatype}, expected {kind} type"
            )
        read[name] = (offset, datatype)
    missing = [name for name in READ_FIELDS if name not in read]
    if missing:
        raise ConversionError(f"detections cloud lacks the field(s) {', '.join(missing)}")
    spans = sorted(
        (offset, offset + _POINT_SIZES[datatype], name)
        for name, (offset, datatype) in read.items()
    )
    for (_, end, first), (start, _, second) in zip(spans, spans[1:]):
        if start < end:
            raise ConversionError(f"cloud fields {first!r} and {second!r} overlap")
    return read


@functools.lru_cache(maxsize=64)
def _point_dtype(
    read: tuple[tuple[str, int, int], ...], point_step: int, big_endian: bool
) -> np.dtype:
    order = ">" if big_endian else "<"
    return np.dtype(
        {
            "names": [name for name, _, _ in read],
            "formats": [order + _POINT_TYPES[datatype] for _, _, datatype in read],
            "offsets": [offset for _, offset, _ in read],
            "itemsize": point_step,
        }
    )


def detections_from_cloud(msg: PointCloud2) -> tuple[int, NDArray[np.float64], list[Detection]]:
    """(stamp_ns, sensor position, detections) of a detections cloud.

    Any valid PointCloud2 layout is read: the fields range, bearing (FLOAT32 or FLOAT64),
    object_id (any integer datatype), sensor_x, sensor_y (FLOAT32 or FLOAT64), each once with
    count 1, at any offsets and in any order, among any other fields; padding in a point and
    at the end of a row (row_step > width * point_step); several rows (height > 1, points
    row by row); either byte order. float32 values are widened to float64 exactly. The sensor
    position is that of the first point (NaN, NaN for an empty cloud). Raises ConversionError
    with the reason for a cloud it cannot read: a read field missing, repeated, of another
    datatype or count, or overlapping another; a field with an unknown datatype or beyond
    point_step; row_step < width * point_step; data not row_step * height bytes; a stamp
    before 0.
    """
    try:
        point_step = _cloud_int("point_step", msg.point_step)
        width, height = _cloud_int("width", msg.width), _cloud_int("height", msg.height)
        row_step = _cloud_int("row_step", msg.row_step)
        read = _cloud_fields(list(msg.fields), point_step)
        big_endian = bool(msg.is_bigendian)
        data = bytes(msg.data)
        stamp = time_to_ns(msg.header.stamp)
    except ConversionError:
        raise
    except (AttributeError, TypeError, ValueError, OverflowError) as error:
        raise ConversionError(f"not a readable detections cloud: {error}") from None
    if row_step < width * point_step:
        raise ConversionError(
            f"cloud row_step {row_step} is less than width {width} x point_step {point_step}"
        )
    if len(data) != row_step * height:
        raise ConversionError(
            f"detections cloud holds {len(data)} bytes, expected row_step "
            f"{row_step} x height {height} = {row_step * height}"
        )
    if width * height == 0:
        return stamp, np.full(2, np.nan), []
    layout = tuple(sorted((name, offset, datatype) for name, (offset, datatype) in read.items()))
    try:
        rows = np.ndarray(
            (height, width),
            dtype=_point_dtype(layout, point_step, big_endian),
            buffer=data,
            strides=(row_step, point_step),
        )
    except (TypeError, ValueError) as error:  # a point_step numpy cannot take as an itemsize
        raise ConversionError(f"not a readable detections cloud: {error}") from None
    points = rows.reshape(-1)
    sensor = np.array([points["sensor_x"][0], points["sensor_y"][0]], dtype=np.float64)
    ids = points["object_id"].tolist()
    ranges = points["range"].astype(np.float64).tolist()
    bearings = points["bearing"].astype(np.float64).tolist()
    return stamp, sensor, list(map(Detection, ids, ranges, bearings))


# --------------------------------------------------------------------------- commands
#: The most a heading may change on its way through a command message [rad] (the replay
#: regression's tolerance), and the speed relative to itself; a builder refuses a command it
#: cannot carry this well (in practice: a speed of subnormal size).
HEADING_TOLERANCE = SPEED_TOLERANCE = 1e-12


def _command_from_velocity(vx: float, vy: float, robot_speed: float) -> tuple[float, float]:
    """(theta_R in (-pi, pi], signed v_R) of the world-frame velocity v_R (cos, sin) theta_R.

    The velocity gives the direction of motion; the heading is that direction for v_R > 0 and
    its opposite for v_R < 0 (law (26): the robot moves against its heading), so the reader
    needs the sign of the robot's speed. Negating a float is exact, so the heading is the
    correctly rounded atan2 of the two products either way."""
    speed = math.hypot(vx, vy)
    if speed == 0.0:
        raise ConversionError("zero command velocity: it carries no heading")
    if not math.isfinite(speed):
        raise ConversionError(f"command speed |({vx!r}, {vy!r})| overflows a float")
    heading = math.atan2(vy, vx) if robot_speed > 0.0 else math.atan2(-vy, -vx)
    return float(wrap_angle(heading)), math.copysign(speed, robot_speed)


def angle_between(a: float, b: float) -> float:
    """|a - b| modulo 2 pi, in [0, pi], from the sines and cosines (so any finite angles,
    reduced as exactly as math.sin/cos reduce them)."""
    sin_a, cos_a, sin_b, cos_b = math.sin(a), math.cos(a), math.sin(b), math.cos(b)
    return abs(math.atan2(sin_a * cos_b - cos_a * sin_b, cos_a * cos_b + sin_a * sin_b))


def _robot_speed(robot_speed: float) -> float:
    speed = _finite_float("robot speed", robot_speed)
    if speed == 0.0:
        raise ConversionError("robot speed must be non-zero: its sign tells heading from velocity")
    return speed


def command_twist(
    stamp_ns: int, heading: float, speed: float, frame_id: str = MAP_FRAME
) -> TwistStamped:
    """Steering command as a world-frame velocity setpoint (geometry_msgs/TwistStamped as
    MAVROS ``setpoint_velocity/cmd_vel`` reads it): twist.linear.x/y = v_R (cos theta_R,
    sin theta_R) [m/s] in ``frame_id``, every other twist field 0 (model (27) takes no rate).

    Raises ConversionError for a non-finite heading or speed, a zero speed (a velocity of 0
    has no direction) or a speed so small or large that ``command_from_twist`` would not give
    the heading back within HEADING_TOLERANCE and the speed as a finite float.
    """
    heading, speed = _finite_float("command heading", heading), _robot_speed(speed)
    msg = TwistStamped()
    msg.header.stamp = ns_to_time(stamp_ns)
    msg.header.frame_id = _frame("frame_id", frame_id)
    msg.twist.linear.x = speed * math.cos(heading)
    msg.twist.linear.y = speed * math.sin(heading)
    back, back_speed = _command_from_velocity(msg.twist.linear.x, msg.twist.linear.y, speed)
    if angle_between(back, heading) > HEADING_TOLERANCE or abs(
        back_speed - speed
    ) > SPEED_TOLERANCE * abs(speed):
        raise ConversionError(
            f"speed {speed!r} m/s is too close to 0 for a float velocity to "
            f"carry the heading {heading!r} rad"
        )
    return msg


def command_from_twist(
    msg: TwistStamped, robot_speed: float, frame_id: str = MAP_FRAME
) -> tuple[int, float, float]:
    """(stamp_ns, heading theta_R in (-pi, pi], signed speed v_R) of a steering command.

    ``robot_speed`` is the robot's own signed v_R (only its sign is used): the heading is the
    direction of the commanded velocity for v_R > 0 and its opposite for v_R < 0; the speed
    returned is |velocity| with the sign of ``robot_speed``. Raises ConversionError for a
    stamp before 0, a frame other than ``frame_id``, a non-finite number, a zero velocity, a
    non-zero linear.z (the robot is planar) or angular field (it takes no turn rate: an
    angular.z there is no heading of this contract).
    """
    robot_speed = _robot_speed(robot_speed)
    try:
        linear, angular = msg.twist.linear, msg.twist.angular
        vx, vy, vz = float(linear.x), float(linear.y), float(linear.z)
        rates = (float(angular.x), float(angular.y), float(angular.z))
        stamp = time_to_ns(msg.header.stamp)
        frame = msg.header.frame_id
    except (AttributeError, TypeError, ValueError, OverflowError) as error:
        raise ConversionError(f"not a readable command: {error}") from None
    if frame != frame_id:
        raise ConversionError(f"command in frame {frame!r}, expected {frame_id!r}")
    if not all(map(math.isfinite, (vx, vy, vz, *rates))):
        raise ConversionError(
            f"non-finite command: linear ({vx!r}, {vy!r}, {vz!r}), angular {rates!r}"
        )
    if vz != 0.0:
        raise ConversionError(f"command linear.z = {vz!r}: the robot moves in the plane (x, y)")
    if any(rates):
        raise ConversionError(
            f"command angular = {rates!r}: the robot takes no turn rate, only a "
            "velocity (angular must be 0)"
        )
    heading, speed = _command_from_velocity(vx, vy, robot_speed)
    return stamp, heading, speed
