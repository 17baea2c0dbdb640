"""``los_bench_latency --executors``: one DDS relay hop spun by each rclpy executor that works
here, side by side in one run.

    los_bench_latency --executors              # 400 pings per executor, twice, interleaved

A relay process (``python -m los_observer.benchmarks.executor_bench KIND``) takes each ping
(raw, never deserialized) and publishes it back as a pong, its node spun by one executor:

- ``single``: rclpy's ``SingleThreadedExecutor``;
- ``gid``: ``publisher_gid.GidExecutor``, what every node of the graph runs (the allow-lists
  need each message's publisher GID, taken through rcl's C API);
- ``events``: ``rclpy.experimental.EventsExecutor`` (C++, event driven), which cannot give
  the publisher GID and so cannot spin an allow-listed node.

The probe (this process, a SingleThreadedExecutor) sends a ping every 1 / RATE s and notes
ping -> pong, two DDS transfers and one relay; each executor's relay runs in turn, twice, in
the order single, gid, events, events, gid, single, so that a drift in the machine's load
shows as a difference between the two rounds. Printed: p50 / p99 / max per executor and the
ratio of each p50 and p99 to the single-threaded one.
"""

from __future__ import annotations

import subprocess
import sys
import time

from los_observer import reporting
from los_observer.benchmarks import stats

KINDS = ("single", "gid", "events")
ROUNDS = (KINDS, tuple(reversed(KINDS)))


def _topics(kind: str) -> tuple[str, str]:
    return f"/los_bench/exec_ping_{kind}", f"/los_bench/exec_pong_{kind}"


def relay_main(kind: str) -> int:
    """The relay process: ping -> pong on ``kind``'s topics, spun by ``kind``'s executor."""
    import rclpy
    from geometry_msgs.msg import TwistStamped
    from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor

    from los_interfaces_py import topics
    from los_interfaces_py.publisher_gid import GidExecutor, mark
    from los_interfaces_py.ros_params import qos_profile

    rclpy.init()
    node = rclpy.create_node(f"los_bench_exec_relay_{kind}")
    ping, pong = _topics(kind)
    qos = qos_profile(topics.DATA_QOS)
    pub = node.create_publisher(TwistStamped, pong, qos)
    if kind == "gid":
        sub = node.create_subscription(
            TwistStamped, ping, lambda data, info: pub.publish(data), qos, raw=True
        )
        mark(sub)
        executor = GidExecutor()
    else:
        node.create_subscription(TwistStamped, ping, lambda data: pub.publish(data), qos, raw=True)
        if kind == "events":
            from rclpy.experimental import EventsExecutor

            executor = EventsExecutor()
        else:
            executor = SingleThreadedExecutor()
    executor.add_node(node)
    try:
        while rclpy.ok():
            executor.spin_once(timeout_sec=0.1)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


class Pinger:
    """The probe: pings one relay at a time and notes the round trips [s]."""

    def __init__(self, domain_id: int) -> None:
        import rclpy
        from geometry_msgs.msg import TwistStamped
        from rclpy.context import Context
        from rclpy.executors import SingleThreadedExecutor

        self._rclpy = rclpy
        self.context = Context()
        rclpy.init(context=self.context, domain_id=domain_id)
        self.node = rclpy.create_node("los_bench_exec_probe", context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self._twist = TwistStamped
        self.sent: dict[int, float] = {}
        self.times: list[float] = []

    def measure(self, kind: str, pings: int, rate_hz: float, timeout: float = 30.0) -> list[float]:
        """``pings`` round trips through ``kind``'s relay (which must be running)."""
        from los_interfaces_py import topics
        from los_interfaces_py.ros_params import qos_profile
        from los_observer.benchmarks.probe import header_stamp_ns

        ping, pong = _topics(kind)
        qos = qos_profile(topics.DATA_QOS)
        pub = self.node.create_publisher(self._twist, ping, qos)
        self.sent, self.times = {}, []

        def on_pong(data: bytes) -> None:
            sent = self.sent.pop(header_stamp_ns(data) // 1_000_000_000, None)
            if sent is not None:
                self.times.append(time.perf_counter() - sent)

        sub = self.node.create_subscription(self._twist, pong, on_pong, qos, raw=True)
        try:
            deadline = time.monotonic() + timeout
            while not (pub.get_subscription_count() and sub.get_publisher_count()):
                if time.monotonic() > deadline:
                    raise RuntimeError(f"the {kind} relay did not connect")
                self.executor.spin_once(timeout_sec=0.05)
            self._spin(0.5)  # both directions matched
            for seq in range(1, pings + 1):
                msg = self._twist()
                msg.header.stamp.sec = seq
                self.sent[seq] = time.perf_counter()
                pub.publish(msg)
                self._spin(1.0 / rate_hz)
            self._spin(0.5)
        finally:
            self.node.destroy_subscription(sub)
            self.node.destroy_publisher(pub)
        return list(self.times)

    def _spin(self, seconds: float) -> None:
        end = time.perf_counter() + seconds
        while time.perf_counter() < end:
            self.executor.spin_once(timeout_sec=0.005)

    def close(self) -> None:
        self.executor.shutdown()
        self.node.destroy_node()
        self._rclpy.try_shutdown(context=self.context)


def compare(env: dict[str, str], domain: int, pings: int, rate_hz: float) -> dict[str, list]:
    """Round trips [s] per executor kind over both rounds."""
    from los_observer.benchmarks.probe import stop_process

    pinger = Pinger(domain)
    times: dict[str, list[float]] = {kind: [] for kind in KINDS}
    try:
        for order in ROUNDS:
            for kind in order:
                relay = subprocess.Popen(
                    [sys.executable, "-m", "los_observer.benchmarks.executor_bench", kind],
                    env=env,
                    stdout=subprocess.DEVNULL,
                    stderr=subprocess.DEVNULL,
                    start_new_session=True,
                )
                try:
                    times[kind] += pinger.measure(kind, pings, rate_hz)
                finally:
                    stop_process(relay)
    finally:
        pinger.close()
    return times


def table(times: dict[str, list[float]], pings: int) -> list[str]:
    """The comparison as markdown lines."""
    summary = {kind: stats.summarise([v * 1e3 for v in values]) for kind, values in times.items()}
    ref = summary["single"]
    rows = []
    for kind in KINDS:
        s = summary[kind]
        rows.append(
            [
                kind,
                f"{s.count}/{2 * pings}",
                reporting.fmt(s.p50, 3),
                reporting.fmt(s.p99, 3),
                reporting.fmt(s.max, 3),
                reporting.fmt(s.p50 / ref.p50 if ref.p50 else None, 2),
                reporting.fmt(s.p99 / ref.p99 if ref.p99 else None, 2),
            ]
        )
    head = ["relay executor", "pongs", "p50 [ms]", "p99 [ms]", "max [ms]", "p50 / single"]
    return [reporting.markdown_table([*head, "p99 / single"], rows)]


if __name__ == "__main__":
    raise SystemExit(relay_main(sys.argv[1]))
