"""The latency probe of the graph benchmarks: an rclpy node in the benchmark's process that
notes the wall-clock arrival time (``time.perf_counter``) of every detection and command of a
group, matched by header stamp, and pings a zero-delay ``command_link`` relay for the floor.

Subscriptions are raw (``raw=True``): the header stamp is read from the first bytes of the
CDR payload (encapsulation, then ``std_msgs/Header`` = ``int32 sec, uint32 nanosec, ...``), so
the probe never deserializes a message and adds as little as it can to what it measures.
"""

from __future__ import annotations

import struct
import subprocess
import time
from collections import defaultdict
from dataclasses import dataclass, field

from los_interfaces_py import topics
from los_observer.benchmarks import common

PING_TOPIC = "/los_bench/ping"
PONG_TOPIC = "/los_bench/pong"
RELAY_NODE = "los_bench_relay"
PROBE_NODE = "los_bench_probe"  # the benchmark's own node (pings, and listens to the graph)


def header_stamp_ns(data: bytes) -> int:
    """The header stamp [ns] of a serialized message that starts with std_msgs/Header."""
    little = data[1] in (1, 3)  # CDR_LE / PL_CDR_LE (encapsulation id 0x0001 / 0x0003)
    sec, nanosec = struct.unpack_from("<iI" if little else ">iI", data, 4)
    return sec * 1_000_000_000 + nanosec


@dataclass
class GroupArrivals:
    """Arrival times [s, perf_counter] by header stamp [ns] for one group."""

    detections: dict[int, list[float]] = field(default_factory=lambda: defaultdict(list))
    observer_cmd: dict[int, float] = field(default_factory=dict)
    robot_cmd: dict[int, float] = field(default_factory=dict)

    def latencies(self, command_offset_ns: int = 0, warmup: int = 3) -> dict[str, list[float]]:
        """Per sample [s]: last (and first) detection -> robot/cmd, last detection -> observer/cmd,
        observer/cmd -> robot/cmd. A command stamped s answers the detections stamped
        s - command_offset_ns (0 with n = 0). The first ``warmup`` samples are left out."""
        out = {"e2e_last": [], "e2e_first": [], "observer": [], "link": []}
        stamps = sorted(self.detections)[warmup:]
        for stamp in stamps:
            arrivals = self.detections[stamp]
            robot = self.robot_cmd.get(stamp + command_offset_ns)
            observer = self.observer_cmd.get(stamp + command_offset_ns)
            if robot is not None:
                out["e2e_last"].append(robot - max(arrivals))
                out["e2e_first"].append(robot - min(arrivals))
            if observer is not None:
                out["observer"].append(observer - max(arrivals))
            if observer is not None and robot is not None:
                out["link"].append(robot - observer)
        return out

    def unanswered(self, command_offset_ns: int = 0, warmup: int = 3) -> int:
        """Samples with detections but no command on robot/cmd (within the run)."""
        stamps = sorted(self.detections)[warmup:]
        if not stamps or not self.robot_cmd:
            return len(stamps)
        last = max(self.robot_cmd) - command_offset_ns
        return sum(1 for s in stamps if s <= last and s + command_offset_ns not in self.robot_cmd)

    @property
    def first_detection(self) -> float | None:
        return min((min(v) for v in self.detections.values()), default=None)

    @property
    def last_detection(self) -> float | None:
        return max((max(v) for v in self.detections.values()), default=None)


class LatencyProbe:
    """Subscribes to the detections and commands of the given groups; pings the relay."""

    def __init__(
        self,
        domain_id: int | None,
        namespaces: list[str],
        sensor_names: list[str],
        observer_cmd: bool = True,
        ping_hz: float = 20.0,
    ) -> None:
        import rclpy
        from geometry_msgs.msg import TwistStamped
        from rclpy.context import Context
        from rclpy.executors import SingleThreadedExecutor
        from sensor_msgs.msg import PointCloud2

        from los_interfaces_py.ros_params import qos_profile

        self._rclpy = rclpy
        self.context = Context()
        rclpy.init(context=self.context, domain_id=domain_id)
        self.node = rclpy.create_node(PROBE_NODE, context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        qos = qos_profile(topics.DATA_QOS)
        self.groups = {ns: GroupArrivals() for ns in namespaces}
        for ns, arrivals in self.groups.items():
            for name in sensor_names:
                self.node.create_subscription(
                    PointCloud2,
                    f"{ns}/{topics.detections_topic(name)}",
                    lambda data, a=arrivals: self._on_detection(a, data),
                    qos,
                    raw=True,
                )
            self.node.create_subscription(
                TwistStamped,
                f"{ns}/{topics.ROBOT_COMMAND.name}",
                lambda data, a=arrivals: self._on_command(a.robot_cmd, data),
                qos,
                raw=True,
            )
            if observer_cmd:
                self.node.create_subscription(
                    TwistStamped,
                    f"{ns}/{topics.COMMAND.name}",
                    lambda data, a=arrivals: self._on_command(a.observer_cmd, data),
                    qos,
                    raw=True,
                )
        self._twist = TwistStamped
        self.ping_pub = self.node.create_publisher(TwistStamped, PING_TOPIC, qos)
        self.node.create_subscription(TwistStamped, PONG_TOPIC, self._on_pong, qos, raw=True)
        self.ping_sent: dict[int, float] = {}
        self.pongs: list[tuple[float, float]] = []  # (send time, one-way relay time) [s]
        self._seq = 0
        self.pinging = False
        self.node.create_timer(1.0 / ping_hz, self._ping)

    # ------------------------------------------------------------------ callbacks
    @staticmethod
    def _on_detection(arrivals: GroupArrivals, data: bytes) -> None:
        now = time.perf_counter()
        arrivals.detections[header_stamp_ns(data)].append(now)

    @staticmethod
    def _on_command(table: dict[int, float], data: bytes) -> None:
        now = time.perf_counter()
        table.setdefault(header_stamp_ns(data), now)

    def _ping(self) -> None:
        if not self.pinging:
            return
        self._seq += 1
        msg = self._twist()
        msg.header.stamp.sec = self._seq
        self.ping_sent[self._seq] = time.perf_counter()
        self.ping_pub.publish(msg)

    def _on_pong(self, data: bytes) -> None:
        now = time.perf_counter()
        sent = self.ping_sent.pop(header_stamp_ns(data) // 1_000_000_000, None)
        if sent is not None:
            self.pongs.append((sent, now - sent))

    # ------------------------------------------------------------------ driving
    def spin_for(self, seconds: float) -> None:
        end = time.perf_counter() + seconds
        while time.perf_counter() < end:
            self.executor.spin_once(timeout_sec=0.02)

    def spin_until_exit(self, proc: subprocess.Popen) -> None:
        while proc.poll() is None:
            self.executor.spin_once(timeout_sec=0.02)
        self.spin_for(0.2)

    def wait_for_relay(self, timeout: float = 30.0) -> bool:
        end = time.perf_counter() + timeout
        while time.perf_counter() < end:
            if (
                self.ping_pub.get_subscription_count() >= 1
                and self.node.count_publishers(PONG_TOPIC) >= 1
            ):
                self.spin_for(0.5)  # let the relay's reader and writer match both ways
                return True
            self.executor.spin_once(timeout_sec=0.05)
        return False

    def relay_times(self, start: float | None = None, end: float | None = None) -> list[float]:
        """One-way relay times [s] of the pings sent within [start, end] (perf_counter)."""
        return [
            dt
            for sent, dt in self.pongs
            if (start is None or sent >= start) and (end is None or sent <= end)
        ]

    def close(self) -> None:
        self.executor.shutdown()
        self.node.destroy_node()
        self._rclpy.try_shutdown(context=self.context)


def start_relay(env: dict[str, str], log_path) -> subprocess.Popen:
    """A command_link process with zero delay (wall time) relaying the probe's pings to pongs."""
    log = open(log_path, "w")  # noqa: SIM115 (closed with the process by the caller's exit)
    return subprocess.Popen(
        [
            common.executable("command_link"),
            "--ros-args",
            "-r",
            f"__node:={RELAY_NODE}",
            "-p",
            f"input_topic:={PING_TOPIC}",
            "-p",
            f"output_topic:={PONG_TOPIC}",
            "-p",
            f"message_type:={topics.COMMAND.type_name}",
            "-p",
            "delay:=0.0",
            "-p",
            "use_sim_time:=false",
            "-p",  # the pings come from the probe, not from an observer (README "Trust")
            f"cmd.allowed_publishers:=['{PROBE_NODE}']",
        ],
        env=env,
        stdout=log,
        stderr=subprocess.STDOUT,
        start_new_session=True,
    )


def stop_process(proc: subprocess.Popen, timeout: float = 10.0) -> None:
    import signal

    if proc.poll() is None:
        proc.send_signal(signal.SIGINT)
    try:
        proc.wait(timeout=timeout)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait()
