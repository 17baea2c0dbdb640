"""A node's side of the lockstep clock (``los_interfaces_py.lockstep``; docs/design.md,
"Lockstep"): count what the node sends and takes per topic, do its time-driven work from the
clock's ticks, and report after each callback that completed work.

A node makes one ``LockstepParticipant`` before its data endpoints and creates them through
it (``publisher``, ``subscription``; a subscription with an allow-list gate takes messages
only from its allowed publishers, ``allowed_publishers``). With ``enabled`` false
(free-running) the participant only hands back plain rclpy endpoints and the node's clock;
nothing is counted or reported.

With ``enabled`` true:

- it subscribes to /clock itself, before the node's data subscriptions (the executor serves
  ready entities in creation order, so a tick is processed before a message that became ready
  with it), and calls ``on_tick(t_ns)`` once per /clock message: the node's time-driven work
  at t (publish a sample, release a held command, integrate a step);
- until its first tick it announces itself every 0.2 s of steady time (done_ns = -1,
  ``lockstep.NOT_STARTED``), once each of its counted endpoints has matched every peer the
  graph shows (and a subscription at least one publisher) for two checks in a row:
  a node (re)started into a running graph is then not awaited for what was sent before, and
  the clock sends the current time again for it;
- ``now_ns()`` is the time of the last tick (not the node clock: rclpy's own /clock
  subscription may be served after the tick);
- after each tick and after each message callback it publishes its ``StepReport`` on
  ``/lockstep`` (``diagnostic_msgs/DiagnosticStatus``, name = the node's fully qualified
  name, values = ``lockstep.to_values``): done = the last tick, next = ``next_deadline()``,
  the cumulative counts per fully resolved topic name. A report is published only after the
  callback's processing and publishes, so a message in flight always shows as sent and not
  taken.
"""

from __future__ import annotations

import os
import time
from collections import Counter
from collections.abc import Callable
from typing import Any

from diagnostic_msgs.msg import DiagnosticStatus, KeyValue
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rosgraph_msgs.msg import Clock as ClockMsg

from los_interfaces_py import lockstep, topics
from los_interfaces_py.allow_list import qualify
from los_interfaces_py.allowed_publishers import InputGate
from los_interfaces_py.ros_params import Param, qos_profile

HELLO_PERIOD = 0.5  # [s, steady] how often a node announces itself before its first tick

LOCKSTEP_PARAMETER = Param(
    "lockstep",
    False,
    "take part in the lockstep sim clock (sim_clock lockstep:=true): do the time-driven work "
    "from each /clock tick and report the step done and the messages sent and taken on "
    "/lockstep (needs use_sim_time)",
)


class CountingPublisher:
    """An rclpy publisher whose ``publish`` counts in its participant."""

    def __init__(self, publisher: Any, counts: Counter) -> None:
        self.publisher, self._counts = publisher, counts
        self.topic_name = publisher.topic_name

    def publish(self, msg: Any) -> None:
        self.publisher.publish(msg)
        self._counts[self.topic_name] += 1

    def get_subscription_count(self) -> int:
        return self.publisher.get_subscription_count()


class LockstepParticipant:
    """Counts, ticks and reports for one node (see the module docstring)."""

    def __init__(
        self,
        node: Node,
        enabled: bool,
        on_tick: Callable[[int], None] | None = None,
        next_deadline: Callable[[], int | None] = lambda: None,
    ) -> None:
        self.node, self.enabled = node, bool(enabled)
        self.on_tick, self.next_deadline = on_tick, next_deadline
        self.sent: Counter = Counter()
        self.taken: Counter = Counter()
        self.done_ns: int | None = None
        self.hold_at_ns: int | None = None  # ``hold``: the reports from this tick on wait
        self.incarnation = f"{os.getpid()}.{time.time_ns()}"
        self.name = node.get_fully_qualified_name()
        self._report_pub = None
        self._hello_timer = None
        if not self.enabled:
            return
        if not node.get_parameter("use_sim_time").value:
            from los_interfaces_py.ros_params import ParameterError

            raise ParameterError("lockstep: needs use_sim_time:=true (the lockstep clock)")
        self._report_pub = node.create_publisher(
            DiagnosticStatus, topics.LOCKSTEP.name, qos_profile(topics.LOCKSTEP_QOS)
        )
        self._tick_sub = node.create_subscription(
            ClockMsg, topics.CLOCK.name, self._on_clock, qos_profile(topics.CLOCK_QOS)
        )
        self._subscriptions: list[Any] = []
        self._allowed: dict[str, frozenset[str] | None] = {}  # topic -> its allow-list
        self._publishers: list[Any] = []
        self._last_connected = False
        self._hello_timer = node.create_timer(
            HELLO_PERIOD, self._hello, clock=Clock(clock_type=ClockType.STEADY_TIME)
        )

    # ------------------------------------------------------------------ endpoints
    def publisher(self, msg_type: Any, topic: str, qos: Any) -> Any:
        publisher = self.node.create_publisher(msg_type, topic, qos)
        if not self.enabled:
            return publisher
        self._publishers.append(publisher)
        return CountingPublisher(publisher, self.sent)

    def subscription(
        self,
        msg_type: Any,
        topic: str,
        callback: Callable[[Any], None],
        qos: Any,
        raw: bool = False,
        gate: InputGate | None = None,
    ) -> Any:
        """A data subscription; with ``gate`` (``AllowedPublishers.gate``) it takes messages
        only from the gate's allowed publishers: a dropped message is neither counted nor
        awaited, a held one is counted when it is delivered."""
        holder: list[Any] = []

        def counted(msg: Any) -> None:
            callback(msg)
            self.taken[holder[0].topic_name] += 1
            self.report()

        deliver = counted if self.enabled else callback
        handler = deliver if gate is None else gate.callback(deliver)
        holder.append(self.node.create_subscription(msg_type, topic, handler, qos, raw=raw))
        if gate is not None:
            gate.attach(holder[0])
        if self.enabled:
            self.taken[holder[0].topic_name] += 0  # reported (and awaited) from the start
            self._subscriptions.append(holder[0])
            self._allowed[holder[0].topic_name] = None if gate is None else gate.gate.allowed
        return holder[0]

    # ------------------------------------------------------------------ time
    def now_ns(self) -> int:
        """The time of the last tick (lockstep), else the node clock's time."""
        if self.enabled:
            return 0 if self.done_ns is None else self.done_ns
        return self.node.get_clock().now().nanoseconds

    def _on_clock(self, msg: ClockMsg) -> None:
        t = msg.clock.sec * 1_000_000_000 + msg.clock.nanosec
        self.done_ns = t
        if self._hello_timer is not None:
            self._hello_timer.cancel()
            self.node.destroy_timer(self._hello_timer)
            self._hello_timer = None
        if self.on_tick is not None:
            self.on_tick(t)
        self.report()

    # ------------------------------------------------------------------ report
    def connected(self) -> bool:
        """Every counted endpoint has matched the peers the graph shows (each subscription at
        least one publisher): a message sent to or from an unmatched peer would be lost and
        awaited for ever. A subscription with an allow-list counts only its allowed
        publishers: a foreign one that never matches (incompatible QoS) must not hold the
        start."""
        node = self.node
        subs = all(
            0 < self._expected_publishers(sub.topic_name) <= sub.get_publisher_count()
            for sub in self._subscriptions
        )
        pubs = all(
            node.count_subscribers(pub.topic_name) <= pub.get_subscription_count()
            for pub in self._publishers
        )
        return subs and pubs

    def _expected_publishers(self, topic: str) -> int:
        """The graph's publishers of ``topic`` that this node takes messages from."""
        every = self.node.count_publishers(topic)
        allowed = self._allowed.get(topic)
        if allowed is None or every <= 1:  # the common case, without a list of endpoints
            return every
        return sum(
            qualify(info.node_namespace, info.node_name) in allowed
            for info in self.node.get_publishers_info_by_topic(topic)
        )

    def _hello(self) -> None:
        """Before the first tick: announce this node once its endpoints have been connected
        for two checks in a row (a reader may match a moment after its writer does)."""
        connected = self.connected()
        if connected and self._last_connected:
            self._report_pub.publish(status_message(self.step_report()))
        self._last_connected = connected

    def step_report(self) -> lockstep.StepReport:
        return lockstep.StepReport(
            self.name,
            self.incarnation,
            lockstep.NOT_STARTED if self.done_ns is None else self.done_ns,
            self.next_deadline(),
            dict(self.sent),
            dict(self.taken),
        )

    def report(self) -> None:
        """Publish the report (lockstep, once the first tick came, and not held); else
        nothing."""
        if self._report_pub is None or self.done_ns is None:
            return
        if self.hold_at_ns is not None and self.done_ns >= self.hold_at_ns:
            return
        self._report_pub.publish(status_message(self.step_report()))

    def hold(self, t_ns: int) -> None:
        """Withhold the reports of the ticks at or after t_ns until ``release``: the clock
        then waits at the first such tick (the launcher's faults act at an exact time)."""
        self.hold_at_ns = int(t_ns)

    def release(self) -> None:
        """Report again (the held tick's report at once)."""
        self.hold_at_ns = None
        self.report()


def status_message(report: lockstep.StepReport) -> DiagnosticStatus:
    """A report as the DiagnosticStatus sent on /lockstep."""
    return DiagnosticStatus(
        level=DiagnosticStatus.OK,
        name=report.node,
        message="left" if report.left else f"done {report.done_ns / 1e9:.6f} s",
        hardware_id=report.node,
        values=[KeyValue(key=k, value=v) for k, v in lockstep.to_values(report)],
    )


def report_from_message(msg: DiagnosticStatus) -> lockstep.StepReport:
    """The report a /lockstep status carries; LockstepError when it cannot be read."""
    return lockstep.from_values(msg.name, [(kv.key, kv.value) for kv in msg.values])
