"""player node: replay a rosbag2 bag into the graph, like ``ros2 bag play``.

    ros2 run los_interfaces_py player --ros-args -p bag:=runs/x/bag -p rate:=2.0 -p clock:=true
    los_bag play runs/x/bag --rate 2 --clock --topics /sensor_1/detections /sensor_2/detections
    los_bag play bag --remap /observer/cmd:=/replayed/cmd --loop

It republishes the recorded serialized bytes (never deserialized) with the QoS they were
recorded with (reliability, durability, deadline, lifespan, liveliness; discovery does not
report history and depth, so those are keep-last ``qos_depth``), at their recorded times
scaled by ``rate``. With ``clock`` it publishes the bag's time on /clock at
``clock_frequency`` and just before each message (never ahead of the next message), and
leaves the recorded /clock out; without it a recorded /clock is replayed as a topic.
"""

from __future__ import annotations

import sys
import threading
import time

import rclpy
from rclpy.duration import Duration
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import (
    DurabilityPolicy,
    HistoryPolicy,
    LivelinessPolicy,
    QoSProfile,
    ReliabilityPolicy,
)
from rosbags.interfaces import QosDurability, QosLiveliness, QosReliability
from rosgraph_msgs.msg import Clock

from los_interfaces_py.bag import store
from los_interfaces_py.bag.playback import (
    PlaybackClock,
    PlaybackError,
    output_topic,
    parse_remaps,
    select_topics,
)
from los_interfaces_py.conversions import clock_message
from los_interfaces_py.ros_params import (
    EXIT_INVALID_PARAMETER,
    Param,
    ParameterError,
    declare_parameters,
    import_message_type,
    init_rclpy,
)

PARAMETERS = [
    Param(
        "bag",
        "",
        "the bag folder to play",
        check=lambda v: None if v else "must name a bag folder",
    ),
    Param("rate", 1.0, "playback rate factor (2 = twice as fast as recorded)", min=1e-6),
    Param("topics", [], "bag topics to replay; empty: all"),
    Param("exclude_regex", "", "leave out bag topics matching this regular expression"),
    Param("remap", [], "from:=to topic renames, e.g. /observer/cmd:=/replayed/cmd"),
    Param("loop", False, "play again from the start when the bag ends"),
    Param("clock", False, "publish the bag time on /clock (and leave a recorded /clock out)"),
    Param(
        "clock_frequency",
        40.0,
        "/clock publications per wall second with clock:=true",
        min=0.1,
        max=10000.0,
    ),
    Param("start_offset", 0.0, "start this far into the bag [s of bag time]", min=0.0),
    Param("delay", 0.0, "wait this long before playing [wall s]", min=0.0),
    Param(
        "wait_for_subscribers",
        False,
        "before playing, wait until every replayed topic has a subscriber",
    ),
    Param(
        "wait_timeout",
        30.0,
        "give up waiting for subscribers after this long [wall s] and play",
        min=0.0,
    ),
    Param("qos_depth", 100, "keep-last depth of the replay publishers", min=1, max=100000),
]


def recorded_qos(topic: store.TopicInfo, depth: int) -> QoSProfile:
    """The profile to replay with: what all recorded publishers offered in common."""
    offered = topic.offered_qos
    reliable = all(q.reliability != QosReliability.BEST_EFFORT for q in offered)
    transient = bool(offered) and all(
        q.durability == QosDurability.TRANSIENT_LOCAL for q in offered
    )
    profile = QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=depth,
        reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if transient else DurabilityPolicy.VOLATILE,
    )
    if offered:
        first = offered[0]
        finite = [
            (name, getattr(first, name))
            for name in ("deadline", "lifespan", "liveliness_lease_duration")
        ]
        for name, value in finite:
            ns = value.sec * 1_000_000_000 + value.nsec
            if 0 < ns < 2**63 - 1:
                setattr(profile, name, Duration(nanoseconds=ns))
        if first.liveliness == QosLiveliness.MANUAL_BY_TOPIC:
            profile.liveliness = LivelinessPolicy.MANUAL_BY_TOPIC
    return profile


class PlayerNode(Node):
    """Reads the bag with ``bag.store`` and publishes its bytes on schedule (``play``)."""

    def __init__(self, parameter_overrides: list | None = None) -> None:
        super().__init__("player", parameter_overrides=parameter_overrides or [])
        p = declare_parameters(self, PARAMETERS)
        self.p = p
        try:
            self.info = store.info(p["bag"])
            remaps = parse_remaps(p["remap"])
            self.topics = select_topics(
                [t.name for t in self.info.topics],
                p["topics"],
                p["exclude_regex"],
                clock_from_bag_time=p["clock"],
            )
        except store.BagError as error:
            raise ParameterError(f"bag: {error}") from None
        except PlaybackError as error:
            raise ParameterError(str(error)) from None
        by_name = {t.name: t for t in self.info.topics}
        self.publishers_by_topic = {}
        for topic in self.topics:
            spec = by_name[topic]
            try:
                cls = import_message_type(spec.msgtype)
            except ValueError as error:
                raise ParameterError(f"topics: {topic}: type {spec.msgtype}: {error}") from None
            self.publishers_by_topic[topic] = self.create_publisher(
                cls, output_topic(topic, remaps), recorded_qos(spec, p["qos_depth"])
            )
        self.clock_pub = self.create_publisher(Clock, "/clock", 10) if p["clock"] else None
        self.published = {topic: 0 for topic in self.topics}
        self.stop_requested = threading.Event()

    # ------------------------------------------------------------------ playback
    def wait_for_subscribers(self) -> bool:
        deadline = time.monotonic() + self.p["wait_timeout"]
        while self.running():
            missing = [
                t
                for t, pub in self.publishers_by_topic.items()
                if pub.get_subscription_count() == 0
            ]
            if not missing:
                return True
            if time.monotonic() > deadline:
                self.get_logger().warning(
                    f"no subscriber on {', '.join(missing)} after "
                    f"{self.p['wait_timeout']} s; playing anyway"
                )
                return False
            time.sleep(0.02)
        return False

    def running(self) -> bool:
        """False once stopped or once rclpy shut down (SIGINT/SIGTERM)."""
        return not self.stop_requested.is_set() and self.context.ok()

    def play(self) -> None:
        """Play the bag once, or until stopped with ``loop``."""
        if self.p["delay"]:
            self.stop_requested.wait(self.p["delay"])
        if self.p["wait_for_subscribers"]:
            self.wait_for_subscribers()
        start_ns = self.info.start_ns + int(round(self.p["start_offset"] * 1e9))
        passes = 0
        while self.running():
            self._play_once(start_ns)
            passes += 1
            if not self.p["loop"]:
                break
        if self.context.ok():
            for pub in self.publishers_by_topic.values():
                pub.wait_for_all_acked(
                    Duration(seconds=5.0)
                )  # let reliable readers have the last messages
        counts = ", ".join(f"{t} {n}" for t, n in self.published.items())
        # print, not the logger: after SIGINT/SIGTERM rclpy has shut down and /rosout is gone
        print(
            f"player: played {sum(self.published.values())} messages in {passes} pass(es): {counts}",
            flush=True,
        )

    def _play_once(self, start_ns: int) -> None:
        clock = PlaybackClock(start_ns, time.monotonic(), self.p["rate"])
        clock_period = 1.0 / self.p["clock_frequency"]
        next_clock = clock.wall_start
        last_clock_ns = -1
        for message in store.read_messages(self.info.path, self.topics):
            if message.timestamp_ns < start_ns:
                continue
            due = clock.wall_time(message.timestamp_ns)
            while True:
                if not self.running():
                    return
                now = time.monotonic()
                if self.clock_pub is not None and now >= next_clock:
                    last_clock_ns = self._publish_clock(
                        clock.bag_time(now, message.timestamp_ns), last_clock_ns
                    )
                    next_clock += clock_period * max(1, int((now - next_clock) / clock_period) + 1)
                if now >= due:
                    break
                wake = min(due, next_clock) if self.clock_pub is not None else due
                time.sleep(min(max(wake - now, 0.0), 0.05))
            if self.clock_pub is not None:
                last_clock_ns = self._publish_clock(message.timestamp_ns, last_clock_ns)
            self.publishers_by_topic[message.topic].publish(message.data)
            self.published[message.topic] += 1

    def _publish_clock(self, stamp_ns: int, last_ns: int) -> int:
        if stamp_ns > last_ns:
            self.clock_pub.publish(clock_message(stamp_ns))
            return stamp_ns
        return last_ns


def _spin_until(executor: SingleThreadedExecutor, done: threading.Event) -> None:
    try:
        while not done.is_set():
            executor.spin_once(timeout_sec=0.05)
    except (ExternalShutdownException, KeyboardInterrupt):
        pass


def main(args: list[str] | None = None, parameter_overrides: list | None = None) -> int:
    """Jazzy main(): the executor spins in a thread (parameter services), playback in this one."""
    if not init_rclpy(args, "player"):
        return EXIT_INVALID_PARAMETER
    node = None
    status = 0
    executor = SingleThreadedExecutor()
    done = threading.Event()
    spinner = threading.Thread(target=_spin_until, args=(executor, done), daemon=True)
    try:
        node = PlayerNode(parameter_overrides)
        executor.add_node(node)
        spinner.start()
        node.play()
    except ParameterError as error:
        print(f"player: invalid parameter {error}", file=sys.stderr)
        status = EXIT_INVALID_PARAMETER
    except store.BagError as error:
        print(f"player: error: {error}", file=sys.stderr)
        status = 1
    except (KeyboardInterrupt, ExternalShutdownException):
        if node is not None:
            node.stop_requested.set()
    finally:
        done.set()
        if spinner.is_alive():
            spinner.join(timeout=2.0)
        executor.shutdown(timeout_sec=1.0)
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return status


if __name__ == "__main__":
    sys.exit(main())
