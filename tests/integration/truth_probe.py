"""A probe for a graph on another host: take /robot/truth and /target/truth (the topic
table's QoS) until the sim clock passes UNTIL seconds, then print one JSON line
{"clock": t, "robot": {stamp_ns: [x, y]}, "target": {...}} and exit.

    python truth_probe.py UNTIL TIMEOUT

It prints READY once it has matched both truths' publishers.
"""

from __future__ import annotations

import json
import sys
import time

import rclpy
from nav_msgs.msg import Odometry
from rosgraph_msgs.msg import Clock

from los_interfaces_py import topics
from los_interfaces_py.ros_params import qos_profile


def main() -> None:
    until, timeout = float(sys.argv[1]), float(sys.argv[2])
    rclpy.init()
    node = rclpy.create_node("truth_probe")
    seen: dict[str, dict[int, list[float]]] = {"robot": {}, "target": {}}
    now = [0.0]

    def store(table: dict[int, list[float]], msg: Odometry) -> None:
        stamp = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
        table[stamp] = [msg.pose.pose.position.x, msg.pose.pose.position.y]

    def on_clock(msg: Clock) -> None:
        now[0] = msg.clock.sec + msg.clock.nanosec * 1e-9

    subs = []
    for key, spec in (("robot", topics.ROBOT_TRUTH), ("target", topics.TARGET_TRUTH)):
        subs.append(
            node.create_subscription(
                Odometry,
                "/" + spec.name,
                lambda msg, table=seen[key]: store(table, msg),
                qos_profile(spec.qos),
            )
        )
    node.create_subscription(Clock, "/clock", on_clock, qos_profile(topics.CLOCK_QOS))
    deadline = time.monotonic() + timeout
    # READY once both truths' publishers have matched: the clock is started after it, so
    # that the lockstep graph (which does not wait for this probe) sends nothing it misses
    while min(sub.get_publisher_count() for sub in subs) < 1 and time.monotonic() < deadline:
        rclpy.spin_once(node, timeout_sec=0.05)
    print("READY", flush=True)
    while now[0] <= until and time.monotonic() < deadline:
        rclpy.spin_once(node, timeout_sec=0.05)
    for _ in range(20):  # what is still in flight
        rclpy.spin_once(node, timeout_sec=0.05)
    print(json.dumps({"clock": now[0], **seen}), flush=True)


if __name__ == "__main__":
    main()
