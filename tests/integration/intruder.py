"""An intruder for the trust tests: one more node in the graph's domain that publishes on a
data topic of the graph, a mix of junk and well-formed wrong messages.

    python intruder.py detections sensor_1/detections --count 200 --subscribers 1
    python intruder.py cmd robot/cmd --count 200 --subscribers 2

It waits until the topic's readers (``--subscribers``) have matched its writer and publishes
``--count`` messages at once, before the graph's clock runs (stamped on /clock: stale,
repeated, far-future and off-grid stamps, wrong positions or a command pointing away, and
NaN / inf / negative junk). Once every reader has acknowledged them it adds the node
``intruder_sent`` to the graph: ``los_graph --wait-for-node intruder_sent`` starts its clock
only then, so every one of these messages is in the readers' queues before the run begins
and must be counted, however loaded the machine. While the clock runs it goes on publishing
one message every ``--period`` wall seconds (those race the run's end: a test can only bound
their count). On SIGINT it prints ``{"before_start": N, "sent": M}`` (M >= N: all it sent)
and leaves. Its writer is reliable with a history deeper than ``--count``: nothing it sends
before the start is lost on its side.

``--best-effort``: a best-effort writer instead, which the graph's reliable readers never
match (incompatible QoS); it sends nothing before the start and adds ``intruder_sent`` at once.
"""

from __future__ import annotations

import argparse
import json
import math
import time

import rclpy
from geometry_msgs.msg import TwistStamped
from rclpy.duration import Duration
from rclpy.executors import ExternalShutdownException
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import PointCloud2

from los_interfaces_py.conversions import Detection, command_twist, detections_cloud

SAMPLE_NS = 500_000_000  # 6.4's sample time


def detections(k: int, now_ns: int) -> PointCloud2:
    """The k-th wrong detection message."""
    on_grid = now_ns - now_ns % SAMPLE_NS
    stamps = [on_grid, on_grid - 5 * SAMPLE_NS, on_grid + 100 * 10**9, on_grid + 123_456_789]
    stamp = max(0, stamps[k % len(stamps)])
    ranges = [120.0, math.nan, math.inf, -5.0, 1e9]
    target = Detection(0, ranges[k % len(ranges)], 0.3 * (k % 7))
    robot = Detection(1, 60.0 + k, -1.0)
    return detections_cloud(stamp, (0.0, 0.0), [target, robot])


def command(k: int, now_ns: int) -> TwistStamped:
    """The k-th wrong command: well-formed away from the target, or junk."""
    if k % 5 == 4:
        msg = command_twist(now_ns, 0.0, 8.0)
        msg.twist.linear.x = math.nan  # junk
        return msg
    if k % 5 == 3:
        return command_twist(now_ns, 1.0, 8.0, frame_id="odom")  # wrong frame
    return command_twist(now_ns + (k % 3) * SAMPLE_NS, math.pi + 0.1 * k, 8.0)


def wait_for_readers(node, pub, args: argparse.Namespace) -> None:
    deadline = time.monotonic() + args.match_timeout
    while pub.get_subscription_count() < args.subscribers:
        if time.monotonic() > deadline:
            raise SystemExit(f"intruder: {args.topic} not matched by {args.subscribers} readers")
        rclpy.spin_once(node, timeout_sec=0.05)


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("kind", choices=["detections", "cmd"])
    parser.add_argument("topic")
    parser.add_argument("--count", type=int, default=200)
    parser.add_argument("--period", type=float, default=0.02)
    parser.add_argument("--subscribers", type=int, default=1)
    parser.add_argument("--match-timeout", type=float, default=120.0)
    parser.add_argument("--best-effort", action="store_true")
    args = parser.parse_args()
    rclpy.init()
    node = rclpy.create_node("intruder")
    now = [0]
    node.create_subscription(
        Clock, "/clock", lambda m: now.__setitem__(0, m.clock.sec * 10**9 + m.clock.nanosec), 10
    )
    qos = QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=args.count + 10,
        reliability=ReliabilityPolicy.BEST_EFFORT
        if args.best_effort
        else ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.TRANSIENT_LOCAL,  # matches volatile and transient readers
    )
    msg_type, make = (
        (PointCloud2, detections)
        if args.kind == "detections"
        else (
            TwistStamped,
            command,
        )
    )
    pub = node.create_publisher(msg_type, args.topic, qos)
    if not args.best_effort:
        wait_for_readers(node, pub, args)
        for k in range(args.count):
            pub.publish(make(k, now[0]))
        if not pub.wait_for_all_acked(Duration(seconds=args.match_timeout)):
            raise SystemExit(f"intruder: {args.topic}: the readers did not acknowledge them")
    sent = 0 if args.best_effort else args.count
    signal_node = rclpy.create_node("intruder_sent")  # los_graph --wait-for-node starts now
    try:
        while rclpy.ok():
            if now[0] > 0:  # the clock runs: one more message per period
                pub.publish(make(sent, now[0]))
                sent += 1
            end = time.monotonic() + args.period
            while time.monotonic() < end:
                rclpy.spin_once(node, timeout_sec=max(0.0, end - time.monotonic()))
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    before = 0 if args.best_effort else args.count
    print(json.dumps({"before_start": before, "sent": sent}), flush=True)
    signal_node.destroy_node()
    node.destroy_node()
    rclpy.try_shutdown()


if __name__ == "__main__":
    main()
