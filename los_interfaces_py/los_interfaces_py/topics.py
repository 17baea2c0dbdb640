"""The one table of the graph's topics: name, type, QoS, who publishes, who subscribes, and
what every field means. The README's topic table is generated from it (``markdown_table``).

Names are relative, so a whole group can run in a namespace; ``/clock`` and ``/diagnostics``
are global, as ROS tools expect.
"""

from __future__ import annotations

import re
from dataclasses import dataclass


@dataclass(frozen=True)
class QosSpec:
    reliability: str = "reliable"  # reliable | best_effort
    durability: str = "volatile"  # volatile | transient_local
    depth: int = 50  # KEEP_LAST depth

    def describe(self) -> str:
        return f"{self.reliability}, {self.durability}, keep last {self.depth}"


# What every data publisher offers, and what a reader asks for that must see everything its
# publishers sent since they started (the launcher's monitor, command_link): transient_local
# sends a reader, once it has matched, what the publisher sent before (up to depth). Matching
# is not symmetric: a new publisher (a restarted observer) may have matched its reader, and
# sent, before the reader had matched it, and a volatile reader drops that message (seen: the
# lockstep clock held for ever by the monitor awaiting a restarted observer's first outputs).
DATA_QOS = QosSpec(durability="transient_local")
# What a node that starts afresh reads with (observer, range_sensor, robot_sim): a restarted
# node takes nothing that was sent to its predecessor.
# Deep: a reader's KEEP_LAST history is shared by every writer of a (keyless) topic, so a
# flood from a foreign publisher, or a backlog before the node spins, would push out samples
# before the allow-list sees them (seen: 25 of an intruder's 200 never reached the observer).
FRESH_READER_QOS = QosSpec(depth=1000)
CLOCK_QOS = QosSpec(depth=10)
DIAGNOSTICS_QOS = QosSpec(depth=20)
LOCKSTEP_QOS = QosSpec(depth=100)


@dataclass(frozen=True)
class TopicSpec:
    name: str
    type_name: str  # e.g. "nav_msgs/msg/Odometry"
    qos: QosSpec
    publisher: str
    subscribers: str
    fields: str  # field meanings, SI units, REP-103 frames
    # The node its subscribers take it from (allowed_publishers' default; "<sensor>": the
    # sensor's name); "" where no allow-list applies.
    publisher_node: str = ""
    taken_from: str = ""  # who its subscribers take it from, when not one node ("": anyone)


TARGET_TRUTH = TopicSpec(
    "target/truth",
    "nav_msgs/msg/Odometry",
    DATA_QOS,
    "target_sim",
    "range_sensor (each), launcher",
    "header.stamp = sample time t_k; header.frame_id = map; child_frame_id = target; "
    "pose.pose.position.x/y [m]; orientation = yaw theta_T; twist.twist.linear.x/y = world-frame "
    "velocity [m/s] (not body frame)",
    publisher_node="target_sim",
)
ROBOT_TRUTH = TopicSpec(
    "robot/truth",
    "nav_msgs/msg/Odometry",
    DATA_QOS,
    "robot_sim",
    "range_sensor (each), launcher",
    "as target/truth, child_frame_id = robot; orientation = yaw theta_R (the commanded heading; "
    "with v_R < 0 the robot moves against it); twist = v_R (cos theta_R, sin theta_R), 0 while "
    "waiting",
    publisher_node="robot_sim",
)
DETECTIONS = TopicSpec(
    "<sensor>/detections",
    "sensor_msgs/msg/PointCloud2",
    DATA_QOS,
    "range_sensor",
    "observer",
    "one point per detected object; header.stamp = the sample time of the truth it measured; "
    "frame_id = map; fields x, y, z (float32, the detected position in map [m], for "
    "RViz/Foxglove), range [m] and bearing [rad, (-pi, pi], from +x of map, seen from the "
    "sensor] (float64, what the filters use), object_id (uint32: 0 target, 1 robot), sensor_x, "
    "sensor_y (float64, the sensor's position [m]). The observer reads any valid layout: these "
    "fields in any order and at any offsets, among others, with padding, several rows, either "
    "byte order; range, bearing, sensor_x/y FLOAT32 or FLOAT64, object_id any integer type",
    publisher_node="<sensor>",
)
FUSED_TARGET = TopicSpec(
    "observer/target",
    "nav_msgs/msg/Odometry",
    DATA_QOS,
    "observer",
    "launcher, recorder",
    "fused target estimate X_0 (36) at the sample stamp; pose.covariance / twist.covariance: the "
    "x, y blocks of P_0 (37) (row-major 6x6, x and y entries only)",
    publisher_node="observer",
)
FUSED_ROBOT = TopicSpec(
    "observer/robot",
    "nav_msgs/msg/Odometry",
    DATA_QOS,
    "observer",
    "launcher, recorder",
    "fused robot estimate, as observer/target",
    publisher_node="observer",
)
LOCAL_ESTIMATE = TopicSpec(
    "observer/<sensor>/target",
    "nav_msgs/msg/Odometry",
    DATA_QOS,
    "observer",
    "launcher, recorder",
    "the local EKF estimate of one sensor for the target, with its covariance P_i",
    publisher_node="observer",
)
PREDICTED_TARGET = TopicSpec(
    "observer/target_predicted",
    "nav_msgs/msg/Odometry",
    DATA_QOS,
    "observer",
    "launcher, recorder",
    "the n-step prediction X(k+n|k), P(k+n|k) (40)-(41); header.stamp = t_k + n T_s",
    publisher_node="observer",
)
COMMAND = TopicSpec(
    "observer/cmd",
    "geometry_msgs/msg/TwistStamped",
    DATA_QOS,
    "observer",
    "command_link",
    "steering command as a world-frame velocity setpoint (as MAVROS setpoint_velocity/cmd_vel): "
    "header.stamp = the instant it must take effect (t_k + n T_s with the predictor, t_k "
    "without); header.frame_id = map; twist.linear.x/y = v_R (cos theta_R, sin theta_R) [m/s] in "
    "map (not body frame); twist.linear.z = 0; twist.angular = 0 [rad/s] (model (27) commands no "
    "turn rate). The heading theta_R is the velocity's direction, turned by pi when v_R < 0 (the "
    "robot, knowing its v_R, moves against its heading); a zero velocity, a frame other than map "
    "or a non-zero linear.z or angular field is rejected",
    publisher_node="observer",
)
ROBOT_COMMAND = TopicSpec(
    "robot/cmd",
    "geometry_msgs/msg/TwistStamped",
    DATA_QOS,
    "command_link",
    "robot_sim",
    "observer/cmd after the link's injected delay: the same serialized CDR message, never "
    "deserialized (Fast DDS may pad an odd-length payload with up to 3 zero bytes)",
    publisher_node="command_link",
)
CLOCK = TopicSpec(
    "/clock",
    "rosgraph_msgs/msg/Clock",
    CLOCK_QOS,
    "clock",
    "every node with use_sim_time",
    "simulated time, one step per message at rate_factor x wall time; never jumps (a busy machine "
    "slows it, counted as slipped steps). In lockstep: the next time only once every "
    "participant has finished the current one (/lockstep); nothing while held at the start",
)
DIAGNOSTICS = TopicSpec(
    "/diagnostics",
    "diagnostic_msgs/msg/DiagnosticArray",
    DIAGNOSTICS_QOS,
    "every node",
    "launcher",
    "one DiagnosticStatus per node; values are key/value strings (fusion weights, tr P, missing "
    "sensors, law saturation, link delays, late and early commands, command age)",
)

LOCKSTEP = TopicSpec(
    "/lockstep",
    "diagnostic_msgs/msg/DiagnosticStatus",
    LOCKSTEP_QOS,
    "every node with lockstep:=true",
    "sim_clock (lockstep)",
    "one report after each callback that completed work: name = hardware_id = the node's fully "
    "qualified name; values (los_interfaces_py.lockstep.to_values) incarnation, done_ns (the "
    "last sim time whose work is done), next_ns (its next own deadline, empty: none), "
    "sent:<topic> and taken:<topic> (cumulative counts per fully resolved topic name); left = "
    "true: the node was stopped on purpose (sent by the launcher)",
    taken_from="the participants (sim_clock's `lockstep_nodes`)",
)

TOPICS: tuple[TopicSpec, ...] = (
    TARGET_TRUTH,
    ROBOT_TRUTH,
    DETECTIONS,
    FUSED_TARGET,
    FUSED_ROBOT,
    LOCAL_ESTIMATE,
    PREDICTED_TARGET,
    COMMAND,
    ROBOT_COMMAND,
    CLOCK,
    DIAGNOSTICS,
    LOCKSTEP,
)


def allowed_publisher(spec: TopicSpec, sensor: str = "") -> str:
    """The node a subscriber of ``spec`` takes it from by default (relative name)."""
    return spec.publisher_node.replace("<sensor>", sensor)


def expected_publisher(topic: str) -> str | None:
    """The fully qualified node that publishes ``topic`` (a fully resolved name, in any
    namespace: ``/g1/sensor_1/detections`` -> ``/g1/sensor_1``) by the table, or None for a
    topic the table gives no publisher node (``/clock``, ``/diagnostics``, others')."""
    for spec in TOPICS:
        if not spec.publisher_node:
            continue
        pattern = re.escape(spec.name).replace(re.escape("<sensor>"), r"(?P<sensor>[^/]+)")
        match = re.fullmatch(rf"(?P<ns>(?:/[^/]+)*)/{pattern}", topic)
        if match:
            sensor = match.groupdict().get("sensor") or ""
            return f"{match['ns']}/{allowed_publisher(spec, sensor)}"
    return None


def detections_topic(sensor_name: str) -> str:
    return f"{sensor_name}/detections"


def local_estimate_topic(sensor_name: str) -> str:
    return f"observer/{sensor_name}/target"


def markdown_table() -> str:
    """The topic table as markdown, for the README."""
    lines = [
        "| topic | type | QoS | publisher | taken only from node | subscribers | fields |",
        "|---|---|---|---|---|---|---|",
    ]
    for t in TOPICS:
        only = f"`{t.publisher_node}`" if t.publisher_node else (t.taken_from or "anyone")
        lines.append(
            f"| `{t.name}` | `{t.type_name}` | {t.qos.describe()} | {t.publisher} | {only} | "
            f"{t.subscribers} | {t.fields} |"
        )
    return "\n".join(lines)
