"""rclpy helpers shared by every node: parameters declared with descriptors and validated,
and the Jazzy ``main()`` pattern. (rclpy is imported here, never in a package's core.)

Parameters. Each node lists its parameters as ``Param`` rows and declares them with
``declare_parameters``, which reads and validates every one; an invalid value raises
``ParameterError`` naming the parameter by its full name (``sensor_1.rate``), and
``run_node`` turns that into one line on stderr and exit status 2.

The read-only rule: a parameter is read-only (``ParameterDescriptor.read_only``: a
``ros2 param set`` or any set_parameters call is refused with rclpy's reason "Trying to set a
read-only parameter: <name>.") unless the node applies a new value when it is set, in an
on-set-parameters callback, and says so with ``Param(read_only=False)``. Every node of this
workspace reads its parameters once, at start, so every one of them is read-only; to change
one, start the node again with the new value. (rclpy's own ``use_sim_time`` takes effect
when set.)

Per-sensor parameters are nested per sensor, as robot_localization's ``odom0``,
``odom0_config`` and Nav2's ``observation_sources``: the sensor ``sensor_1`` is the subtree
``sensor_1.position``, ``sensor_1.sigma_range``, ``sensor_1.sigma_bearing``,
``sensor_1.rate`` and ``sensor_1.seed`` (``SENSOR_PARAMETERS``), declared, validated and
turned into a pure ``scenario.SensorSpec`` by ``declare_sensor``. The observer lists its
sensors in ``sensors`` and reads one subtree per name (``declare_sensors``); a range_sensor
node reads the subtree named by its node name. ``params.sensor_subtree`` writes the same
subtree from a scenario.
"""

from __future__ import annotations

import importlib
import math
import re
import signal
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from typing import Any

import rclpy
from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor, ParameterType
from rclpy.clock import Clock, ClockType, JumpHandle, JumpThreshold
from rclpy.duration import Duration
from rclpy.exceptions import (
    InvalidHandle,
    InvalidParameterTypeException,
    InvalidParameterValueException,
    ParameterUninitializedException,
)
from rclpy.executors import ExternalShutdownException
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions
from rclpy.type_support import check_is_valid_msg_type

from los_interfaces_py import dds_profile, params, timebase
from los_interfaces_py.publisher_gid import GidExecutor
from los_interfaces_py.scenario import SensorSpec
from los_interfaces_py.settings import Setting, rows
from los_interfaces_py.topics import QosSpec

EXIT_INVALID_PARAMETER = 2


class ParameterError(ValueError):
    """A node parameter is invalid; the message starts with the parameter's name."""


class NodeExit(Exception):
    """Raised from a node's callback to end the process with ``status`` and one line on stderr
    (``<prog>: <message>``), e.g. the lockstep clock when a participant left for good."""

    def __init__(self, status: int, message: str) -> None:
        super().__init__(message)
        self.status = int(status)


@dataclass(frozen=True)
class Param:
    """One node parameter: its default fixes its type; optional range, choices or check."""

    name: str
    default: Any
    description: str
    min: float | None = None
    max: float | None = None
    choices: tuple[str, ...] | None = None
    check: Callable[[Any], str | None] | None = None  # returns a problem, or None when fine
    array_of: type | None = None  # the element type of an empty default list (float; else strings)
    read_only: bool = True  # False only if the node applies a new value when it is set

    @property
    def ros_type(self) -> int:
        value = self.default
        if isinstance(value, (list, tuple)) and not value and self.array_of is float:
            return ParameterType.PARAMETER_DOUBLE_ARRAY
        if isinstance(value, bool):
            return ParameterType.PARAMETER_BOOL
        if isinstance(value, int):
            return ParameterType.PARAMETER_INTEGER
        if isinstance(value, float):
            return ParameterType.PARAMETER_DOUBLE
        if isinstance(value, str):
            return ParameterType.PARAMETER_STRING
        if isinstance(value, (list, tuple)) and all(isinstance(v, str) for v in value):
            return ParameterType.PARAMETER_STRING_ARRAY  # an empty default is a string array
        if isinstance(value, (list, tuple)) and value and all(isinstance(v, float) for v in value):
            return ParameterType.PARAMETER_DOUBLE_ARRAY
        raise TypeError(f"parameter {self.name}: unsupported default {value!r}")

    def descriptor(self) -> ParameterDescriptor:
        text = self.description
        if self.choices:
            text += f" (one of: {', '.join(self.choices)})"
        descriptor = ParameterDescriptor(
            name=self.name, type=self.ros_type, description=text, read_only=self.read_only
        )
        if self.min is not None or self.max is not None:
            low = -math.inf if self.min is None else self.min
            high = math.inf if self.max is None else self.max
            if self.ros_type == ParameterType.PARAMETER_INTEGER:
                descriptor.integer_range = [
                    IntegerRange(
                        from_value=int(max(low, -(2**62))), to_value=int(min(high, 2**62)), step=1
                    )
                ]
            elif self.ros_type == ParameterType.PARAMETER_DOUBLE:
                descriptor.floating_point_range = [
                    FloatingPointRange(from_value=float(low), to_value=float(high), step=0.0)
                ]
        return descriptor

    def problem(self, value: Any) -> str | None:
        """Why ``value`` is invalid, or None."""
        if isinstance(value, float) and not math.isfinite(value):
            return f"must be finite, got {value!r}"
        if self.min is not None and isinstance(value, (int, float)) and value < self.min:
            return f"must be >= {self.min}, got {value!r}"
        if self.max is not None and isinstance(value, (int, float)) and value > self.max:
            return f"must be <= {self.max}, got {value!r}"
        if self.choices is not None and value not in self.choices:
            return f"must be one of {', '.join(self.choices)}, got {value!r}"
        return self.check(value) if self.check else None


def positive_problem(value: float) -> str | None:
    """A ``Param`` check: the value must be > 0."""
    return None if value > 0.0 else f"must be > 0, got {value!r}"


def point_problem(value: list[float]) -> str | None:
    """Param check for an [x, y] position: two finite numbers."""
    if len(value) != 2 or not all(math.isfinite(v) for v in value):
        return f"must be [x, y], two finite numbers, got {value!r}"
    return None


def declare_parameters(node: Node, params: Sequence[Param]) -> dict[str, Any]:
    """Declare every parameter with its descriptor, read and validate it.

    Raises ParameterError naming the first invalid parameter.
    """
    values: dict[str, Any] = {}
    for param in params:
        empty_array = isinstance(param.default, (list, tuple)) and not param.default
        try:
            # rclpy would take an empty list for a byte array: declare the type instead.
            empty_type = (
                Parameter.Type.DOUBLE_ARRAY
                if param.array_of is float
                else Parameter.Type.STRING_ARRAY
            )
            node.declare_parameter(
                param.name, empty_type if empty_array else param.default, param.descriptor()
            )
            try:
                value = node.get_parameter(param.name).value
            except ParameterUninitializedException:
                if not empty_array:
                    raise
                value = []
        except (
            InvalidParameterTypeException,
            InvalidParameterValueException,
            ParameterUninitializedException,
        ) as error:
            raise ParameterError(f"{param.name}: {error}") from None
        if isinstance(value, (list, tuple)) or type(value).__name__ == "array":
            value = list(value)
        problem = param.problem(value)
        if problem:
            raise ParameterError(f"{param.name}: {problem}")
        values[param.name] = value
    return values


def param_of(setting: Setting, name: str | None = None) -> Param:
    """The node parameter of a schema row (``settings.Setting``): its default (``ros_default``),
    range, choices, description and rule, under ``name`` (default: the row's)."""
    numeric = setting.kind in ("float", "int")
    return Param(
        name or setting.name,
        setting.ros_default(),
        setting.text,
        min=setting.low if numeric else None,
        max=setting.high if numeric else None,
        choices=setting.choices,
        check=lambda value: setting.problem(setting.from_ros(value)),
        array_of=float if setting.kind == "floats" else None,
    )


def scenario_parameters(mapping: Sequence[tuple[str, str]]) -> tuple[Param, ...]:
    """The parameters a node takes from a scenario, ``(parameter, scenario key)`` pairs
    (``params.OBSERVER_FROM_SCENARIO``), each from its scenario row."""
    return tuple(param_of(params.scenario_row(path), name) for name, path in mapping)


#: The sample grid of every node that stamps or reads samples (``timebase``).
SAMPLE_TIME = param_of(params.scenario_row("sample_time"))
TIME_ORIGIN = Param(
    "time_origin",
    -1.0,
    "ROS time [s] of scenario time 0; negative: the node's "
    "own first sample (runs by hand, e.g. on wall time)",
    check=timebase.seconds_problem,
)
GRID_PARAMETERS = (SAMPLE_TIME, TIME_ORIGIN)


# --------------------------------------------------------------------------- sensors
#: The parameters of one sensor, each under ``<sensor>.`` (its scenario rows but the name); the
#: observer and the range_sensor node read them alike. ``seed`` only matters to the
#: range_sensor, which draws the noise.
SENSOR_PARAMETERS = tuple(param_of(r) for r in rows(SensorSpec) if r.name != "name")
#: A sensor name: a node name without namespace (it names the node, its topic and its subtree).
SENSOR_NAME = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")


def sensor_names_problem(names: list[str]) -> str | None:
    """Param check of ``sensors``: at least one, each a node name, no repeats."""
    if not names:
        return "must name at least one sensor"
    bad = [name for name in names if not SENSOR_NAME.match(name)]
    if bad:
        return (
            f"each name must be a node name (letters, digits and _, not starting with a "
            f"digit), got {bad[0]!r}"
        )
    if len(set(names)) != len(names):
        return f"names must be unique, got {names}"
    return None


SENSORS = Param(
    "sensors",
    ["sensor_1", "sensor_2"],
    "the sensors, by node name: each one's "
    "detections on <name>/detections, its parameters under <name>. (position, "
    "sigma_range, sigma_bearing, rate, seed)",
    check=sensor_names_problem,
)


def declare_sensor(node: Node, name: str, sample_time: float) -> SensorSpec:
    """Declare and validate the sensor subtree ``<name>.*`` (``SENSOR_PARAMETERS``) and
    return the sensor as a pure SensorSpec (a rate of 0 is one report per sample). Raises
    ParameterError naming the full parameter (``sensor_1.rate``)."""
    if node.has_parameter(name):  # <name> and <name>.* cannot both be in a parameters file
        raise ParameterError(
            f"{name}: a sensor cannot be named after a parameter of {node.get_name()}"
        )
    values = declare_parameters(
        node, [replace(p, name=f"{name}.{p.name}") for p in SENSOR_PARAMETERS]
    )
    value = {r.name: r.from_ros(values[f"{name}.{r.name}"]) for r in rows(SensorSpec)[1:]}
    rate = value["rate"] or 1.0 / sample_time
    try:
        timebase.period_steps(rate, sample_time)
    except timebase.TimeBaseError as error:
        raise ParameterError(f"{name}.rate: {error}") from None
    return SensorSpec(**{**value, "name": name, "rate": float(rate)})


def declare_sensors(
    node: Node, names: Sequence[str], sample_time: float
) -> tuple[SensorSpec, ...]:
    """The subtree of each sensor of ``names`` (the value of ``SENSORS``, declared first), by
    ``declare_sensor``."""
    return tuple(declare_sensor(node, name, sample_time) for name in names)


def undeclared_overrides(node: Node) -> list[str]:
    """The parameters given to ``node`` (-p, --params-file) that it does not declare: ROS
    ignores them, so a misspelt or an old flat name would go unnoticed."""
    given = getattr(node, "_parameter_overrides", {}) or {}
    return sorted(
        name
        for name in given
        if not name.startswith("qos_overrides.") and not node.has_parameter(name)
    )


_MESSAGE_TYPE_NAME = re.compile(r"^([A-Za-z][A-Za-z0-9_]*)/msg/([A-Za-z][A-Za-z0-9_]*)$")


def import_message_type(type_name: str) -> Any:
    """``"pkg/msg/Type"`` -> the message class ``pkg.msg.Type``; ValueError if it is not one."""
    match = _MESSAGE_TYPE_NAME.match(type_name)
    if not match:
        raise ValueError(f"must look like pkg/msg/Type, got {type_name!r}")
    package, name = match.groups()
    try:
        cls = getattr(importlib.import_module(f"{package}.msg"), name)
        check_is_valid_msg_type(cls())
    except Exception as error:  # noqa: BLE001  (ImportError, AttributeError, the type support's RuntimeError)
        raise ValueError(
            f"cannot use message type {type_name!r}: {type(error).__name__}: {error}"
        ) from None
    return cls


def qos_profile(spec: QosSpec) -> QoSProfile:
    """The rclpy profile of a ``topics.QosSpec``."""
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=spec.depth,
        reliability=ReliabilityPolicy.BEST_EFFORT
        if spec.reliability == "best_effort"
        else ReliabilityPolicy.RELIABLE,
        durability=(
            DurabilityPolicy.TRANSIENT_LOCAL
            if spec.durability == "transient_local"
            else DurabilityPolicy.VOLATILE
        ),
    )


def diagnostics_message(
    name: str,
    level: bytes,
    message: str,
    values: dict[str, object],
    stamp_ns: int,
    hardware_id: str = "",
) -> DiagnosticArray:
    """A DiagnosticArray with one status of key/value strings (floats to 6 significant digits)."""
    status = DiagnosticStatus(
        level=level,
        name=name,
        message=message,
        hardware_id=hardware_id,
        values=[
            KeyValue(key=str(k), value=f"{v:.6g}" if isinstance(v, float) else str(v))
            for k, v in values.items()
        ],
    )
    array = DiagnosticArray(status=[status])
    array.header.stamp = Time(
        sec=max(stamp_ns, 0) // 1_000_000_000, nanosec=max(stamp_ns, 0) % 1_000_000_000
    )
    return array


def on_backward_time_jump(node: Node, callback: Callable[[int], None]) -> JumpHandle:
    """Call ``callback(delta_ns)`` (delta < 0) after every backward jump of the node clock's
    time (a sim clock restarted, a bag looping). Keep the returned handle referenced: the jump
    callback is dropped when it is garbage collected. Switching to sim time is not a jump."""
    threshold = JumpThreshold(
        min_forward=None, min_backward=Duration(nanoseconds=-1), on_clock_change=False
    )

    def post_jump(jump) -> None:
        if jump.delta.nanoseconds < 0:
            callback(jump.delta.nanoseconds)

    return node.get_clock().create_jump_callback(threshold, post_callback=post_jump)


#: Topics a match report leaves out: the clock (sim_clock waits for its own subscribers) and
#: the infrastructure every node has.
UNREPORTED_TOPICS = ("/clock", "/diagnostics", "/parameter_events", "/rosout")
MATCH_REPORT_SUFFIX = ": matching"  # a match report's status name: "<node>: matching"
MATCH_REPORT_PERIOD = (
    0.5  # [s, steady clock]; each report wakes the executor of every node in the process
)


def match_report_values(node: Node) -> dict[str, str]:
    """For every data publisher and subscription of ``node``: how many readers (writers) of
    its topic it has matched itself, as ``pub <topic>`` / ``sub <topic>`` -> count. The graph
    shows an endpoint as soon as discovery announced it; delivery needs the match on both
    sides, which only the endpoints themselves know."""
    values = {}
    for pub in node.publishers:
        if pub.topic_name not in UNREPORTED_TOPICS:
            values[f"pub {pub.topic_name}"] = str(pub.get_subscription_count())
    for sub in node.subscriptions:
        if sub.topic_name not in UNREPORTED_TOPICS:
            values[f"sub {sub.topic_name}"] = str(sub.get_publisher_count())
    return values


def report_matching_while_held(node: Node, diagnostics_pub) -> None:
    """While the node's ROS time is 0 (use_sim_time, before sim_clock advances), publish a
    match report (``match_report_values``, status name "<node>: matching", so that readers of
    the node's own status never see it) on ``diagnostics_pub`` every 0.2 s of steady time,
    so that a launcher can start the clock only when every data path is matched at both ends
    (a sample published before that is lost). Stops for good at the first non-zero time."""
    steady = Clock(clock_type=ClockType.STEADY_TIME)

    def report() -> None:
        if node.get_clock().now().nanoseconds != 0:
            timer.cancel()
            node.destroy_timer(timer)
            return
        diagnostics_pub.publish(
            diagnostics_message(
                node.get_name() + MATCH_REPORT_SUFFIX,
                DiagnosticStatus.OK,
                "waiting for the clock; endpoints matched",
                match_report_values(node),
                0,
                node.get_fully_qualified_name(),
            )
        )

    timer = node.create_timer(MATCH_REPORT_PERIOD, report, clock=steady)


def init_rclpy(args: list[str] | None, prog: str, install_signal_handlers: bool = True) -> bool:
    """``rclpy.init(args=args)``; False, after one line on stderr naming the problem, when rcl
    rejects the command line (a malformed ``--params-file`` or ``--ros-args``). rcl itself has
    then already logged ``[ERROR] [...] [rcl]: Failed to parse global arguments``. The
    project's Fast DDS profile applies unless the user has one (``dds_profile``)."""
    dds_profile.use_project_profile()
    try:
        rclpy.init(
            args=args,
            signal_handler_options=None if install_signal_handlers else SignalHandlerOptions.NO,
        )
    except _rclpy.RCLError as error:
        text = re.sub(
            r"\s*,?\s+at /\S+:\d+", "", " ".join(str(error).split())
        )  # no rcl C source locations
        print(f"{prog}: invalid arguments: {text}", file=sys.stderr)
        return False
    return True


#: How often a spinning node checks whether it was asked to stop [s] (see ``run_node``).
SHUTDOWN_POLL_SECONDS = 0.1
#: How long a stopping node waits, in all, for its reliable readers to acknowledge what it
#: published [s] (see ``run_node``).
FLUSH_SECONDS = 2.0


class _StopRequest:
    """SIGINT or SIGTERM in a node process: a flag the spin checks (see ``run_node``); SIGUSR1
    (``run_nodes`` with ``detachable``): stop only those nodes."""

    requested = False
    detach = False

    def __call__(self, signum: int, frame: object) -> None:
        if signum == signal.SIGUSR1:
            self.detach = True
        else:
            self.requested = True


def _spin(
    nodes: list[Node], stop: _StopRequest, detachable: Callable[[Node], bool] | None = None
) -> None:
    """``rclpy.spin`` of the nodes on one executor until ``stop`` is requested or the context
    is shut down; the executor gives allow-listed subscriptions their publisher's GID
    (``publisher_gid``). On ``stop.detach`` the ``detachable`` nodes are flushed, destroyed
    and taken out of ``nodes``; the others spin on."""
    executor = GidExecutor()
    for node in nodes:
        executor.add_node(node)
    try:
        while executor.context.ok() and not stop.requested:
            executor.spin_once(timeout_sec=SHUTDOWN_POLL_SECONDS)
            if stop.detach and detachable is not None:
                stop.detach = False
                for node in [n for n in nodes if detachable(n)]:
                    executor.remove_node(node)
                    _flush([node])
                    nodes.remove(node)
                    node.destroy_node()
    finally:
        for node in nodes:
            executor.remove_node(node)
        executor.shutdown(timeout_sec=0.0)


def _flush(nodes: Sequence[Node]) -> None:
    """Wait, at most FLUSH_SECONDS in all, until every reliable reader has acknowledged what
    the nodes published: a message sent just before the exit still reaches a reader that
    lags."""
    deadline = time.monotonic() + FLUSH_SECONDS
    for publisher in [p for node in nodes for p in node.publishers]:
        left = deadline - time.monotonic()
        if left <= 0.0:
            return
        try:
            publisher.wait_for_all_acked(Duration(nanoseconds=int(left * 1e9)))
        except (_rclpy.RCLError, InvalidHandle):
            return


def _build(node_factory: Callable[[], Node]) -> Node:
    """One node, with a warning for the overrides given to it that it does not declare."""
    node = node_factory()
    ignored = ", ".join(undeclared_overrides(node))
    if ignored:
        node.get_logger().warning(f"ignored, not parameters of this node: {ignored}")
    return node


def run_node(node_factory: Callable[[], Node], args: list[str] | None = None) -> int:
    """The Jazzy main(): init, build the node, spin until Ctrl-C or shutdown, clean up.

    An invalid parameter, or a command line rcl rejects, ends the process with one line on
    stderr and exit status 2.
    """
    return run_nodes([node_factory], args)


def run_nodes(
    node_factories: Sequence[Callable[[], Node]],
    args: list[str] | None = None,
    detachable: Callable[[Node], bool] | None = None,
) -> int:
    """``run_node`` for several nodes in one process (one DDS participant), built in order
    and spun on one executor: still separate nodes, each with its name, parameters and
    endpoints. An invalid parameter of any of them ends the process (exit status 2). With
    ``detachable``, SIGUSR1 stops the nodes it picks (flushed, destroyed) and the others run
    on."""
    prog = sys.argv[0].rsplit('/', 1)[-1]
    # SIGINT and SIGTERM set a flag that the spin checks every SHUTDOWN_POLL_SECONDS (rclpy's
    # own handlers are not installed). rclpy's would shut the context down at once, so that
    # the node could no longer wait for its readers, and Python's default raises
    # KeyboardInterrupt in the middle of any statement (inside rclpy's Task.__init__ it left a
    # half-built Task whose __del__ printed a traceback at exit).
    stop = _StopRequest()
    signal.signal(signal.SIGINT, stop)
    signal.signal(signal.SIGTERM, stop)
    if detachable is not None:
        signal.signal(signal.SIGUSR1, stop)
    if not init_rclpy(args, prog, install_signal_handlers=False):
        return EXIT_INVALID_PARAMETER
    nodes: list[Node] = []
    status = 0
    try:
        for factory in node_factories:
            nodes.append(_build(factory))
        _spin(nodes, stop, detachable)
        if rclpy.ok():
            _flush(nodes)
    except ParameterError as error:
        print(f"{prog}: invalid parameter {error}", file=sys.stderr)
        status = EXIT_INVALID_PARAMETER
    except NodeExit as error:
        print(f"{prog}: {error}", file=sys.stderr, flush=True)
        status = error.status
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except _rclpy.RCLError:
        # Other code shut the context down while the executor was making its wait set ("failed
        # to initialize wait set: the given context is not valid", rclpy #1166).
        if rclpy.ok():
            raise
    finally:
        for node in nodes:
            node.destroy_node()
        rclpy.try_shutdown()
    return status
