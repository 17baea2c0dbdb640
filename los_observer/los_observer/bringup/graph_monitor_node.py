"""graph_monitor node (inside the launcher's process): watches the graph of one scenario.

It subscribes to the true states, the observer's fused and local estimates and /diagnostics,
detects capture with the same rule as the offline simulator (CaptureMonitor), and keeps what
the launcher needs for its result table. It counts the commands on both sides of the command
link (observer/cmd, robot/cmd) so that the launcher knows when the link is empty. It runs on
sim time.

With ``namespace`` (e.g. ``/g2``) it watches one group of a multi-group graph: its topic names
are relative, so they resolve into the group (``/g2/target/truth``), and it reads the
diagnostics on ``diagnostics_topic`` (the launcher gives each group its own,
``/g2/diagnostics``). A status whose ``hardware_id`` (the nodes that set one put their fully
qualified name there) or, for the command link, whose ``input_topic`` names another
namespace is ignored, so the groups could also share ``/diagnostics`` but for the nodes
that set neither (robot_sim).
"""

from __future__ import annotations

import math

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import TwistStamped
from nav_msgs.msg import Odometry
from rclpy.node import Node
from rclpy.parameter import Parameter

from los_interfaces_py import topics
from los_interfaces_py.allow_list import qualify
from los_interfaces_py.allowed_publishers import AllowedPublishers
from los_interfaces_py.conversions import NS_PER_S, ConversionError, state_from_odometry
from los_interfaces_py.lockstep_participant import LockstepParticipant
from los_interfaces_py.measurement import X, Y
from los_interfaces_py.ros_params import MATCH_REPORT_SUFFIX, qos_profile
from los_interfaces_py.scenario import Scenario
from los_observer.simulation.capture import CaptureMonitor, rmse_by_stamp

#: The monitor's inputs (allow-list key: topic), each only from the node the topic table names.
INPUTS = {
    "target_truth": topics.TARGET_TRUTH,
    "robot_truth": topics.ROBOT_TRUTH,
    "fused_target": topics.FUSED_TARGET,
    "local_estimates": topics.LOCAL_ESTIMATE,
    "observer_cmd": topics.COMMAND,
    "robot_cmd": topics.ROBOT_COMMAND,
}


class GraphMonitorNode(Node):
    """Collects truth and estimates by stamp; feeds the capture monitor in stamp order."""

    def __init__(
        self,
        scenario: Scenario,
        time_origin_ns: int = 0,
        namespace: str = "",
        diagnostics_topic: str = topics.DIAGNOSTICS.name,
        lockstep: bool = False,
    ) -> None:
        super().__init__(
            "graph_monitor",
            namespace=namespace or None,
            parameter_overrides=[Parameter("use_sim_time", value=True)],
        )
        self.group = namespace.rstrip("/")  # "" for the whole graph in the root namespace
        self.scenario = scenario
        self.origin_ns = time_origin_ns
        self.sensor_names = [s.name for s in scenario.sensors]
        self.capture = CaptureMonitor(scenario.observer, scenario.capture_radius)
        self._make_tables()
        # Lockstep: the monitor takes part (what it reads is the run's result: a reader that
        # lagged more than the topics' depth behind would lose samples, seen under load).
        self.lockstep = LockstepParticipant(self, lockstep)
        # Each input only from the node the topic table names (what it reads is the result).
        self.allowed = AllowedPublishers(
            self, {key: [topics.allowed_publisher(spec)] for key, spec in INPUTS.items()}
        )
        qos = qos_profile(topics.DATA_QOS)
        self._subscribe_estimates(qos)
        self.create_subscription(
            DiagnosticArray,
            diagnostics_topic,
            self._on_diagnostics,
            qos_profile(topics.DIAGNOSTICS_QOS),
        )
        self._subscribe_commands(qos)

    def _make_tables(self) -> None:
        """Truth and estimates by stamp, the diagnostics by node, the counts."""
        self.target_truth: dict[int, object] = {}
        self.robot_truth: dict[int, object] = {}
        self.fused: dict[int, object] = {}
        self.local: dict[str, dict[int, object]] = {name: {} for name in self.sensor_names}
        self.diagnostics: dict[str, dict[str, str]] = {}
        # node -> its endpoints' matched counts
        self.match_reports: dict[str, dict[str, str]] = {}
        self.diagnostics_stamp: dict[str, int] = {}
        self.rejected = 0
        self._fed_until = -1
        self.counted_until: int | None = None  # the last sample stamp before the capture
        self.latest_distance = math.nan
        self.commands_seen = 0
        self.robot_commands_seen = 0

    def _subscribe_estimates(self, qos) -> None:
        """The true states, the fused and each sensor's local target estimate."""
        gate = self.allowed.gate
        for key, table in (
            ("target_truth", self.target_truth),
            ("robot_truth", self.robot_truth),
            ("fused_target", self.fused),
        ):
            self.lockstep.subscription(
                Odometry,
                INPUTS[key].name,
                lambda m, table=table: self._store(table, m),
                qos,
                gate=gate(key),
            )
        for name in self.sensor_names:
            self.lockstep.subscription(
                Odometry,
                topics.local_estimate_topic(name),
                lambda m, name=name: self._store(self.local[name], m),
                qos,
                gate=gate("local_estimates"),
            )

    def _subscribe_commands(self, qos) -> None:
        """Commands counted on both sides of the link (raw: never deserialized), so that the
        launcher can stop the graph once the link holds nothing."""
        for key, count in (
            ("observer_cmd", self._count_command),
            ("robot_cmd", self._count_robot_command),
        ):
            self.lockstep.subscription(
                TwistStamped, INPUTS[key].name, count, qos, raw=True, gate=self.allowed.gate(key)
            )

    def _store(self, table: dict, msg: Odometry) -> None:
        try:
            stamp, state, _ = state_from_odometry(msg)
        except ConversionError:
            self.rejected += 1
            return
        table[stamp] = state
        self._feed_capture()

    def _count_command(self, _data: bytes) -> None:
        self.commands_seen += 1

    def _count_robot_command(self, _data: bytes) -> None:
        self.robot_commands_seen += 1

    def _feed_capture(self) -> None:
        both = self.target_truth.keys() & self.robot_truth.keys()
        for stamp in sorted(s for s in both if s > self._fed_until):
            target, robot = self.target_truth[stamp], self.robot_truth[stamp]
            t = (stamp - self.origin_ns) / NS_PER_S
            if not self.capture.add(t, target[[X, Y]], robot[[X, Y]]):
                self.counted_until = stamp  # a sample before the capture's segment ended
            self.latest_distance = math.hypot(target[X] - robot[X], target[Y] - robot[Y])
            self._fed_until = stamp

    def _on_diagnostics(self, msg: DiagnosticArray) -> None:
        stamp = msg.header.stamp.sec * NS_PER_S + msg.header.stamp.nanosec
        for status in msg.status:
            if self.group and not self._in_group(status):
                continue
            name = status.name.lstrip("/")
            values = {kv.key: kv.value for kv in status.values}
            if name.endswith(MATCH_REPORT_SUFFIX):
                self.match_reports[name.removesuffix(MATCH_REPORT_SUFFIX)] = values
                continue
            self.diagnostics[name] = values
            self.diagnostics_stamp[name] = stamp

    def _in_group(self, status) -> bool:
        """False when the status names a node or topic outside this monitor's namespace."""
        names = [status.hardware_id] + [
            kv.value for kv in status.values if kv.key == "input_topic"
        ]
        for name in names:
            if name.startswith("/") and not name.startswith(self.group + "/"):
                return False
        return True

    @property
    def sim_time(self) -> float:
        return (self.get_clock().now().nanoseconds - self.origin_ns) / NS_PER_S

    def diagnostics_newer_than(self, names: list[str], sim_time: float) -> bool:
        """True when every named node has reported diagnostics stamped after ``sim_time``."""
        limit = self.origin_ns + int(sim_time * NS_PER_S)
        return all(self.diagnostics_stamp.get(name, -1) > limit for name in names)

    def rmse(self) -> dict[str, float]:
        """Target position RMSE of the fused and of each local estimate, over the samples before
        the one that ended the capture's segment (the offline simulator's steps: t_0 ... t_k
        for a capture in (t_k, t_k+1]), or all samples when there was none."""
        truth = self.target_truth
        if self.capture.captured and self.counted_until is not None:
            last = self.counted_until
            truth = {stamp: state for stamp, state in truth.items() if stamp <= last}
        table = {"fused": rmse_by_stamp(self.fused, truth)}
        for name in self.sensor_names:
            table[name] = rmse_by_stamp(self.local[name], truth)
        return table

    def recorder_ready(self, recorder: str) -> list[str]:
        """The published topics the recorder node has not subscribed to yet (hidden ones aside)."""
        missing = []
        for topic, _ in self.get_topic_names_and_types():
            if "/_" in topic or not self.get_publishers_info_by_topic(topic):
                continue
            readers = self.get_subscriptions_info_by_topic(topic)
            if not any(info.node_name == recorder for info in readers):
                missing.append(f"{topic}: not recorded yet")
        return missing

    def endpoints_matched(self, nodes: list[str]) -> list[str]:
        """What is not matched yet at both ends, from the named nodes' match reports
        (``ros_params.report_matching_while_held``): every data publisher must have matched as
        many readers as this monitor sees in the graph, every subscription as many writers."""
        missing = []
        for node in nodes:
            report = self.match_reports.get(node)
            if report is None:
                missing.append(f"{node}: no match report yet")
                continue
            for key, value in report.items():
                kind, _, topic = key.partition(" ")
                count = self.count_subscribers if kind == "pub" else self._table_publishers
                seen = count(topic)
                if int(value) < seen:
                    missing.append(
                        f"{node} {topic}: matched {value}/{seen} "
                        + ("readers" if kind == "pub" else "writers")
                    )
        return missing

    def _table_publishers(self, topic: str) -> int:
        """The graph's publishers of ``topic`` that its readers take messages from: the
        topic table's publisher node (the default allow-lists), else every publisher. A
        foreign publisher that never matches (incompatible QoS) must not hold the start."""
        every = self.count_publishers(topic)
        expected = topics.expected_publisher(topic)
        if expected is None or every <= 1:  # the common case, without a list of endpoints
            return every
        return sum(
            qualify(info.node_namespace, info.node_name) == expected
            for info in self.get_publishers_info_by_topic(topic)
        )

    def graph_ready(
        self, extra_clock_subscribers: int = 0, clock_subscribers: int | None = None
    ) -> list[str]:
        """What is not yet connected (empty when every data path has its both ends).

        Topics are counted in this monitor's namespace; /clock is global: by default it needs
        the subscriptions of one group (its nodes and this monitor) plus
        ``extra_clock_subscribers``; ``clock_subscribers`` gives the whole graph's count
        instead."""
        n = len(self.sensor_names)
        if clock_subscribers is None:
            clock_subscribers = n + 5 + extra_clock_subscribers
        need = [
            (self.count_publishers, topics.TARGET_TRUTH.name, 1),
            (self.count_subscribers, topics.TARGET_TRUTH.name, n + 1),
            (self.count_publishers, topics.ROBOT_TRUTH.name, 1),
            (self.count_subscribers, topics.ROBOT_TRUTH.name, n + 1),
            (self.count_subscribers, topics.COMMAND.name, 1),
            (self.count_publishers, topics.COMMAND.name, 1),
            (self.count_publishers, topics.ROBOT_COMMAND.name, 1),
            (self.count_subscribers, topics.ROBOT_COMMAND.name, 1),
            (self.count_publishers, topics.FUSED_TARGET.name, 1),
            (self.count_subscribers, topics.CLOCK.name, clock_subscribers),
        ]
        for name in self.sensor_names:
            need.append((self.count_publishers, topics.detections_topic(name), 1))
            need.append((self.count_subscribers, topics.detections_topic(name), 1))
        missing = []
        for count, topic, wanted in need:
            have = count(topic)
            if have < wanted:
                kind = "publishers" if count == self.count_publishers else "subscribers"
                relative = self.group and not topic.startswith("/")
                shown = f"{self.group}/{topic}" if relative else topic
                missing.append(f"{shown}: {have}/{wanted} {kind}")
        return missing
