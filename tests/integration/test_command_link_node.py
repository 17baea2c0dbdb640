"""command_link as a real process: the delay it injects, byte-for-byte forwarding of any type,
drops, its diagnostics and shutdown summary, and its parameter validation."""

from __future__ import annotations

import time

import pytest
from geometry_msgs.msg import TwistStamped
from rclpy.serialization import deserialize_message, serialize_message
from ros_support import Diagnostics
from rosgraph_msgs.msg import Clock
from std_msgs.msg import String
from support import assert_parameter_error

from los_interfaces_py.conversions import clock_message, command_twist
from los_interfaces_py.ros_params import qos_profile
from los_interfaces_py.topics import CLOCK_QOS, DATA_QOS

T_NS = 100_000_000
MS_NS = 1_000_000
NODE = "command_link"


class Link:
    """Probe-side ends of one link: a typed publisher on the input, raw subscribers on the input
    (the bytes as the wire carries them to any reader) and on the output."""

    def __init__(self, probe, msg_type, input_topic: str, output_topic: str):
        qos = qos_profile(DATA_QOS)
        self.probe, self.msg_type = probe, msg_type
        self.pub = probe.node.create_publisher(msg_type, input_topic, qos)
        self.inputs: list[bytes] = []
        self.arrivals: list[tuple[float, bytes]] = []
        self.input_sub = probe.node.create_subscription(
            msg_type, input_topic, self.inputs.append, qos, raw=True
        )
        self.sub = probe.node.create_subscription(
            msg_type,
            output_topic,
            lambda data: self.arrivals.append((time.monotonic(), data)),
            qos,
            raw=True,
        )
        self.sent: list[tuple[float, object]] = []

    def wait_connected(self) -> None:
        self.probe.wait_for(
            lambda: self.pub.get_subscription_count() >= 2 and self.sub.get_publisher_count() >= 1,
            15.0,
            "the link's subscriber and publisher to match the probe",
        )

    def send_paced(self, messages: list, period: float) -> None:
        """Publish the messages one per ``period`` (a probe timer), recording the send instants."""
        queue = list(messages)

        def send():
            if queue:
                msg = queue.pop(0)
                self.sent.append((time.monotonic(), msg))
                self.pub.publish(msg)

        self.timer = self.probe.node.create_timer(period, send)

    def check_unchanged(self) -> None:
        """Every message arrived once, in order, with the very bytes the input carried.

        Fast DDS pads a raw-published payload with zeros to a multiple of 4 bytes (RTPS aligns
        submessages on 32 bits, eProsima/Fast-DDS#1363), so an input whose CDR length is not a
        multiple of 4 comes out with up to 3 trailing zero bytes; nothing else may differ."""
        assert len(self.arrivals) == len(self.sent) == len(self.inputs)
        for (_, out), data in zip(self.arrivals, self.inputs):
            assert out == data + b"\0" * (-len(data) % 4)
        assert [deserialize_message(data, self.msg_type) for _, data in self.arrivals] == [
            m for _, m in self.sent
        ]

    def delays(self) -> list[float]:
        """Arrival - send [s], message by message (in order: check_unchanged)."""
        return [arrival - sent for (arrival, _), (sent, _) in zip(self.arrivals, self.sent)]


def commands(n: int) -> list[TwistStamped]:
    return [command_twist((i + 1) * T_NS, 0.1 * i - 1.0, 2.5) for i in range(n)]


# --------------------------------------------------------------------------- the delay
def test_delay_of_0_2_s_is_applied_and_bytes_are_identical(start_node, probe):
    link_proc = start_node("command_link", ["-p", "delay:=0.2"])
    diagnostics = Diagnostics(probe, NODE)
    link = Link(probe, TwistStamped, "observer/cmd", "robot/cmd")
    link.wait_connected()
    link.send_paced(commands(20), 0.03)
    probe.wait_for(
        lambda: len(link.arrivals) >= 20 and len(link.inputs) >= 20,
        10.0,
        "20 commands on robot/cmd",
    )

    # Byte for byte, in order: a TwistStamped is 4-byte aligned, so no padding and the bytes are
    # exactly serialize_message()'s.
    link.check_unchanged()
    assert [data for _, data in link.arrivals] == [serialize_message(m) for _, m in link.sent]
    delays = link.delays()
    print(
        f"\ncommand_link delay 0.2 s, measured arrival - send over {len(delays)} messages [ms]: "
        f"mean {1e3 * sum(delays) / len(delays):.1f}, min {1e3 * min(delays):.1f}, max "
        f"{1e3 * max(delays):.1f}"
    )
    print("  each:", " ".join(f"{1e3 * d:.1f}" for d in delays))
    # Never early. The upper bound only catches a release held for good (the link on wall time
    # cannot be exact under load; a latency figure belongs in a benchmark, not an assertion).
    assert min(delays) >= 0.2 - 0.001
    assert max(delays) <= 0.2 + 2.0

    # The link's own account: 20 received and released, applied delays >= 200 ms, none dropped.
    probe.wait_for(
        lambda: diagnostics.get("applied_delay_count") == "20",
        5.0,
        "diagnostics counting 20 releases",
    )
    v = diagnostics.values
    print(
        f"  link diagnostics [ms]: mean {v['applied_delay_mean_ms']}, min "
        f"{v['applied_delay_min_ms']}, max {v['applied_delay_max_ms']}, release lateness max "
        f"{v['max_release_lateness_ms']}"
    )
    assert (v["received"], v["released"], v["dropped"], v["pending"]) == ("20", "20", "0", "0")
    assert (
        v["configured_delay_ms"] == "200.000"
        and v["message_type"] == "geometry_msgs/msg/TwistStamped"
    )
    # Never below the delay; above it only a release held for good fails (wall time, as above).
    assert 200.0 <= float(v["applied_delay_min_ms"]) <= float(v["applied_delay_max_ms"]) <= 2200.0

    code, out, err = link_proc.stop()
    assert code == 0, err
    summary = [line for line in (out + err).splitlines() if "applied delay [ms]" in line]
    assert len(summary) == 1 and "received 20, released 20, dropped 0" in summary[0], out + err
    assert "Traceback" not in err and "rosout" not in err, err
    print(" ", summary[0])


def test_drop_probability_one_drops_everything(start_node, probe):
    start_node("command_link", ["-p", "drop_probability:=1.0", "-p", "seed:=3"])
    diagnostics = Diagnostics(probe, NODE)
    link = Link(probe, TwistStamped, "observer/cmd", "robot/cmd")
    link.wait_connected()
    link.send_paced(commands(20), 0.01)
    probe.wait_for(
        lambda: diagnostics.get("received") == "20" and len(link.inputs) == 20,
        8.0,
        "the link to report 20 received",
    )
    assert diagnostics.get("dropped") == "20" and diagnostics.get("released") == "0"
    assert len(link.inputs) == 20 and link.arrivals == []


def test_any_type_passes_unchanged_with_detected_type_and_delay_steps(start_node, probe):
    """std_msgs/String on other topics, message_type "" (detected from the graph), delay 0.05 s +
    2 steps of 0.05 s = 0.15 s."""
    link = Link(
        probe, String, "sensor_a/raw", "sensor_a/delayed"
    )  # the publisher exists before the link
    start_node(
        "command_link",
        [
            "-p",
            "input_topic:=sensor_a/raw",
            "-p",
            "output_topic:=sensor_a/delayed",
            "-p",
            "message_type:=''",
            "-p",
            "delay:=0.05",
            "-p",
            "delay_steps:=2",
            "-p",
            "sample_time:=0.05",
        ],
    )
    diagnostics = Diagnostics(probe, NODE)
    link.wait_connected()
    texts = [f"reading {i}: " + "x" * (7 * i) + " \u00e9\u00e8" for i in range(10)]
    link.send_paced([String(data=t) for t in texts], 0.02)
    probe.wait_for(
        lambda: len(link.arrivals) >= 10 and len(link.inputs) >= 10, 10.0, "10 delayed strings"
    )
    link.check_unchanged()
    assert [deserialize_message(data, String).data for _, data in link.arrivals] == texts
    assert any(len(data) % 4 for data in link.inputs)  # the padding case was exercised
    delays = link.delays()
    print(
        f"\ncommand_link String, delay 0.05 + 2 x 0.05 s: measured [ms] mean "
        f"{1e3 * sum(delays) / len(delays):.1f}, min {1e3 * min(delays):.1f}, max "
        f"{1e3 * max(delays):.1f}"
    )
    assert (
        0.15 - 0.001 <= min(delays) and max(delays) <= 0.15 + 0.5
    )  # never early; sanity bound only
    probe.wait_for(
        lambda: diagnostics.get("released") == "10", 5.0, "diagnostics counting 10 releases"
    )
    assert diagnostics.get("message_type") == "std_msgs/msg/String"
    assert diagnostics.get("configured_delay_ms") == "150.000"


def test_delay_runs_on_ros_time_with_use_sim_time(start_node, probe):
    """use_sim_time: a message that arrives at 1.0 s of /clock is held at 1.49 s however long the
    wall clock runs, and released once /clock passes 1.5 s (a first message, taken before
    0.9 s, is released by 1.4 s)."""
    start_node(
        "command_link",
        ["-p", "use_sim_time:=true", "-p", "delay:=0.5", "-p", "diagnostics_period:=0.001"],
    )
    diagnostics = Diagnostics(probe, NODE)
    link = Link(probe, TwistStamped, "observer/cmd", "robot/cmd")
    clock = probe.node.create_publisher(Clock, "/clock", qos_profile(CLOCK_QOS))
    link.wait_connected()
    probe.wait_for(
        lambda: clock.get_subscription_count() >= 1, 10.0, "the link's /clock subscription"
    )

    def at(now_ns: int, condition, what: str) -> None:
        """Publish /clock = now_ns (again every 0.2 s: the link reads /clock best effort) until
        condition."""
        deadline = time.monotonic() + 5.0
        while not condition():
            assert time.monotonic() < deadline, f"timed out waiting for {what}"
            clock.publish(clock_message(now_ns))
            resend = time.monotonic() + 0.2
            probe.wait_for(
                lambda resend=resend: condition() or time.monotonic() > resend, 1.0, what
            )

    def step_until(start_ms: int, stop_ms: int, condition, what: str) -> None:
        """1 ms steps of /clock from start_ms until condition (before stop_ms)."""
        for ms in range(start_ms, stop_ms):
            if condition():
                return
            count = diagnostics.count
            at(ms * MS_NS, lambda count=count: diagnostics.count > count, "fresh diagnostics")
        assert condition(), what

    # A first message, whenever it is taken: the link holds a message of a publisher the graph
    # has not named yet (allow-lists), so the measured one comes from a publisher it knows.
    at(100 * MS_NS, lambda: diagnostics.stamp_ns >= 100 * MS_NS, "the link at 0.1 s")
    link.pub.publish(commands(2)[0])
    step_until(101, 900, lambda: diagnostics.get("received") == "1", "the first message taken")
    at(
        1000 * MS_NS,
        lambda: diagnostics.stamp_ns >= 1000 * MS_NS,
        "the link at 1.0 s of ROS time",
    )
    link.pub.publish(commands(2)[1])
    # 1 ms steps until the link has counted it: it arrived in [1.000, 1.049] s
    step_until(1001, 1050, lambda: diagnostics.get("received") == "2", "the message taken")
    at(1490 * MS_NS, lambda: diagnostics.stamp_ns >= 1490 * MS_NS, "the link at 1.49 s")
    assert (diagnostics.get("released"), diagnostics.get("pending"), len(link.arrivals)) == (
        "1",
        "1",
        1,
    )
    at(1600 * MS_NS, lambda: len(link.arrivals) == 2, "the release after 1.5 s of ROS time")
    at(
        1601 * MS_NS,
        lambda: diagnostics.get("released") == "2",
        "diagnostics counting the release",
    )
    print(
        f"\ncommand_link on sim time: applied delay {diagnostics.get('applied_delay_last_ms')} ms "
        f"of ROS time"
    )
    assert 500.0 <= float(diagnostics.get("applied_delay_last_ms")) <= 600.0


# --------------------------------------------------------------------------- invalid parameters
@pytest.mark.parametrize(
    "arg, name",
    [
        ("drop_probability:=2.0", "drop_probability"),
        ("delay:=-0.1", "delay"),
        ("jitter:=-1.0", "jitter"),
        ("message_type:=std_msgs/msg/NoSuchType", "message_type"),
        ("message_type:=geometry_msgs/TwistStamped", "message_type"),
        ("check_period:=0.0", "check_period"),
    ],
)
def test_invalid_parameter_exits_2_with_one_line_naming_it(start_node, arg, name):
    assert_parameter_error(start_node("command_link", ["-p", arg]), "command_link", name)
