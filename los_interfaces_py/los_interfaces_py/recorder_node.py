"""recorder node: record topics into a rosbag2 MCAP bag, like ``ros2 bag record``.

    ros2 run los_interfaces_py recorder --ros-args -p output:=my_bag            # every topic
    ros2 run los_interfaces_py recorder --ros-args -p "topics:=['/clock', '/target/truth']"
    ros2 run los_interfaces_py recorder --ros-args -p regex:='/observer/.*' -p use_sim_time:=true
    los_bag record -o my_bag --regex '/observer/.*' --use-sim-time                # the same,
                                                                                  # as a command

Subscriptions are raw: the serialized CDR bytes DDS delivers are written as they are, never
deserialized. Each topic is recorded with its publishers' offered QoS profiles and type hash,
and subscribed with QoS compatible with all of them (reliable only if every publisher is,
transient-local only if every publisher is). Topics that appear later are picked up (the
graph is polled every ``discovery_period``). Messages are stamped with the node's clock at
arrival: wall time, or sim time with ``use_sim_time``. A chunk is flushed to disk every
``flush_period``; SIGINT or SIGTERM finishes the bag; after SIGKILL, ``los_bag reindex``
recovers what was flushed.
"""

from __future__ import annotations

import os
import re
from datetime import datetime

from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosbags.interfaces import (
    Qos,
    QosDurability,
    QosHistory,
    QosLiveliness,
    QosReliability,
    QosTime,
)

from los_interfaces_py import topics
from los_interfaces_py.allowed_publishers import PublisherCensus
from los_interfaces_py.bag.store import COMPRESSIONS, BagError, BagWriter, MessageDefinitions
from los_interfaces_py.publisher_gid import mark
from los_interfaces_py.ros_params import (
    Param,
    ParameterError,
    declare_parameters,
    import_message_type,
    run_node,
)

HIDDEN = re.compile(r"(^|/)_")


def _regex_problem(value: str) -> str | None:
    try:
        re.compile(value)
    except re.error as error:
        return f"not a valid regular expression: {error}"
    return None


def _pairs_problem(values: list[str]) -> str | None:
    bad = [v for v in values if "=" not in v or not v.split("=", 1)[0]]
    return f"entries must be key=value, got {bad}" if bad else None


PARAMETERS = [
    Param(
        "output", "", "bag folder to create; empty: rosbag2_<date>-<time> in the working directory"
    ),
    Param("topics", [], "topics to record (exact names); empty with an empty regex: every topic"),
    Param(
        "regex",
        "",
        "record the topics whose full name matches this regular expression",
        check=_regex_problem,
    ),
    Param(
        "exclude_regex",
        "",
        "never record topics matching this regular expression",
        check=_regex_problem,
    ),
    Param(
        "include_hidden_topics", False, "also record hidden topics (a name part starting with _)"
    ),
    Param(
        "compression",
        "none",
        "zstd compresses each MCAP chunk (rosbag2's storage compression)",
        choices=COMPRESSIONS,
    ),
    Param(
        "flush_period",
        1.0,
        "close the pending chunk and flush to disk this often [wall s]",
        min=0.01,
    ),
    Param("discovery_period", 0.2, "poll the graph for new topics this often [wall s]", min=0.01),
    Param(
        "queue_depth", 1000, "keep-last depth of each recording subscription", min=1, max=100000
    ),
    Param(
        "custom_data",
        [],
        "key=value pairs for the bag's metadata custom_data",
        check=_pairs_problem,
    ),
    Param(
        "custom_data_files",
        [],
        "key=path pairs: the file's text goes into custom_data[key]",
        check=_pairs_problem,
    ),
]


def qos_to_rosbags(profile: QoSProfile) -> Qos:
    """An offered rclpy QoS profile as rosbags stores it in the bag (enum values are rmw's)."""

    def duration(value) -> QosTime:
        sec, nsec = divmod(int(value.nanoseconds), 1_000_000_000)
        return QosTime(sec, nsec)

    return Qos(
        QosHistory(int(profile.history)),
        int(profile.depth),
        QosReliability(int(profile.reliability)),
        QosDurability(int(profile.durability)),
        duration(profile.deadline),
        duration(profile.lifespan),
        QosLiveliness(int(profile.liveliness)),
        duration(profile.liveliness_lease_duration),
        bool(profile.avoid_ros_namespace_conventions),
    )


def subscription_qos(offered: list[QoSProfile], depth: int) -> QoSProfile:
    """A profile that matches every offered one (rosbag2's adaptation)."""
    reliable = bool(offered) and all(p.reliability == ReliabilityPolicy.RELIABLE for p in offered)
    transient = bool(offered) and all(
        p.durability == DurabilityPolicy.TRANSIENT_LOCAL for p in offered
    )
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=depth,
        reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if transient else DurabilityPolicy.VOLATILE,
    )


def _read_pairs(pairs: list[str], files: bool) -> dict[str, str]:
    values = {}
    for pair in pairs:
        key, value = pair.split("=", 1)
        if files:
            try:
                with open(value, encoding="utf-8") as stream:
                    value = stream.read()
            except OSError as error:
                raise ParameterError(
                    f"custom_data_files: {key}: cannot read {value}: {error.strerror}"
                ) from None
        values[key] = value
    return values


class RecorderNode(Node):
    """Thin wrapper: graph discovery and raw subscriptions -> ``BagWriter``."""

    def __init__(self, parameter_overrides: list | None = None) -> None:
        super().__init__("recorder", parameter_overrides=parameter_overrides or [])
        p = declare_parameters(self, PARAMETERS)
        self.wanted = set(p["topics"])
        self.regex = re.compile(p["regex"]) if p["regex"] else None
        self.exclude = re.compile(p["exclude_regex"]) if p["exclude_regex"] else None
        self.record_all = not self.wanted and self.regex is None
        self.include_hidden = p["include_hidden_topics"]
        self.queue_depth = p["queue_depth"]
        custom = {
            **_read_pairs(p["custom_data"], files=False),
            **_read_pairs(p["custom_data_files"], files=True),
        }
        output = p["output"] or datetime.now().strftime("rosbag2_%Y_%m_%d-%H_%M_%S")
        prefixes = [x for x in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if x]
        try:
            self.writer = BagWriter(
                output,
                compression=p["compression"],
                custom_data=custom,
                definitions=MessageDefinitions(prefixes),
            )
        except BagError as error:
            raise ParameterError(f"output: {error}") from None
        self.subscriptions_by_topic: dict[str, object] = {}
        self.skipped: dict[str, str] = {}  # topic -> why it is not recorded
        self.census: dict[str, PublisherCensus] = {}  # topic -> its publishers (topic table)
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(p["discovery_period"], self.discover, clock=steady)
        self.create_timer(p["flush_period"], self._flush, clock=steady)
        what = (
            "every topic"
            if self.record_all
            else f"topics {sorted(self.wanted)}"
            + (f" and /{self.regex.pattern}/" if self.regex else "")
        )
        self.get_logger().info(f"recording {what} into {self.writer.path}")
        self.discover()

    def selected(self, topic: str) -> bool:
        if self.exclude and self.exclude.search(topic):
            return False
        if topic in self.wanted:
            return True
        if not self.include_hidden and HIDDEN.search(topic):
            return False
        return self.record_all or bool(self.regex and self.regex.fullmatch(topic))

    def discover(self) -> None:
        for census in self.census.values():
            if census.unresolved:
                census.classify()
        for topic, types in self.get_topic_names_and_types():
            if (
                topic in self.subscriptions_by_topic
                or topic in self.skipped
                or not self.selected(topic)
            ):
                continue
            publishers = self.get_publishers_info_by_topic(topic)
            if not publishers:
                continue  # the offered QoS is known only once a publisher exists
            if len(types) != 1:
                self._skip(topic, f"more than one type on the topic: {types}")
                continue
            msgtype = types[0]
            offered = [info.qos_profile for info in publishers]
            hashes = {str(info.topic_type_hash) for info in publishers}
            try:
                cls = import_message_type(msgtype)
                self.writer.add_topic(
                    topic,
                    msgtype,
                    [qos_to_rosbags(q) for q in offered],
                    type_hash=hashes.pop() if len(hashes) == 1 else None,
                )
            except (ValueError, BagError) as error:
                self._skip(topic, str(error))
                continue
            handler = lambda data, topic=topic: self._on_message(topic, data)  # noqa: E731
            expected = topics.expected_publisher(topic)
            if expected is not None:  # say who else publishes on it (recorded all the same)
                census = self.census[topic] = PublisherCensus(self, topic, expected)
                handler = census.callback(handler)
            self.subscriptions_by_topic[topic] = self.create_subscription(
                cls, topic, handler, subscription_qos(offered, self.queue_depth), raw=True
            )
            if expected is not None:
                mark(self.subscriptions_by_topic[topic])
            self.get_logger().info(f"recording {topic} ({msgtype})")

    def foreign_summary(self) -> str:
        """Which topics had publishers other than the topic table's, with their counts."""
        parts = [f"{t}: {text}" for t, c in sorted(self.census.items()) if (text := c.summary())]
        return "foreign publishers: " + ("; ".join(parts) if parts else "none")

    def _skip(self, topic: str, why: str) -> None:
        self.skipped[topic] = why
        self.get_logger().warning(f"not recording {topic}: {why}")

    def _on_message(self, topic: str, data: bytes) -> None:
        self.writer.write(topic, self.get_clock().now().nanoseconds, data)

    def _flush(self) -> None:
        self.writer.flush(now_ns=self.get_clock().now().nanoseconds)

    def destroy_node(self) -> None:
        if hasattr(self, "writer") and not self.writer.closed:
            self.writer.close()
            counts = ", ".join(f"{t} {e.count}" for t, e in sorted(self.writer.topics.items()))
            print(
                f"recorder: wrote {self.writer.message_count} messages to {self.writer.path}: "
                f"{counts}",
                flush=True,
            )
            print(f"recorder: {self.foreign_summary()}", flush=True)
        super().destroy_node()


def main(args: list[str] | None = None) -> int:
    return run_node(RecorderNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
