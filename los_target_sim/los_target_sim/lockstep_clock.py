"""sim_clock's lockstep mode: /clock advances to the next step only when every participant has
finished the current one (``los_interfaces_py.lockstep.Barrier``; docs/design.md, "Lockstep").

It takes the participants' reports on /lockstep, and once the barrier lets the time leave t it
publishes /clock = ``barrier.next_time(t)``: at once with ``max_rate``, else no earlier than
the wall time at which ``rate_factor`` x real time reaches it. Nothing is published while the
clock waits for its start; the first tick is ``start_time``. Who holds the clock, why and for
how long goes into the clock's diagnostics (and a warning after ``lockstep_warn_after``); a
participant that holds the clock and has been gone from the graph for ``lockstep_timeout``
wall seconds ends the process with exit status 3 and one line naming it.
"""

from __future__ import annotations

import time
from dataclasses import replace
from typing import Any

from diagnostic_msgs.msg import DiagnosticStatus
from rclpy.clock import Clock, ClockType

from los_interfaces_py import lockstep, topics
from los_interfaces_py.allow_list import ANY
from los_interfaces_py.allowed_publishers import AllowedPublishers
from los_interfaces_py.lockstep_participant import report_from_message
from los_interfaces_py.ros_params import NodeExit, qos_profile
from los_interfaces_py.timebase import NS_PER_S

EXIT_PARTICIPANT_GONE = 3
CHECK_PERIOD = 0.1  # [s, steady] holders and departures are checked this often
PACE_PERIOD = 0.005  # [s, steady] finest pacing of a --rate X run


def holders_text(holders: list[lockstep.Holder], now: float) -> str:
    """``/observer (has not finished 15.000000 s) for 2.3 s; ...``: each node once, with its
    reasons and the longest it has held the clock for one of them."""
    reasons: dict[str, list[str]] = {}
    since: dict[str, float] = {}
    for h in holders:
        reasons.setdefault(h.node, []).append(h.reason)
        since[h.node] = min(since.get(h.node, h.since), h.since)
    return "; ".join(
        f"{node} ({', '.join(why)}) for {now - since[node]:.1f} s" for node, why in reasons.items()
    )


#: Reports one participant can send within one step, bounded from above: one after each
#: callback that completed work, and in one step a node takes its tick and the messages of
#: that step (a group node takes at most a dozen).
REPORTS_PER_STEP = 50
#: The reader's depth without lockstep_nodes (the nodes join as they come).
UNKNOWN_PARTICIPANTS_DEPTH = 1000


def reports_qos(participants: int) -> topics.QosSpec:
    """The QoS of the clock's report reader. The topic is keyless: its KEEP_LAST history is
    shared by every participant, and a report pushed out before it was taken can be a node's
    last of the step, which the clock would then wait for for ever (seen: 56 participants at
    a depth of 100 held the first step). The clock takes every report of a step before it
    ticks the next, so a step's reports of all participants must fit."""
    depth = REPORTS_PER_STEP * participants if participants else UNKNOWN_PARTICIPANTS_DEPTH
    return replace(topics.LOCKSTEP_QOS, depth=max(topics.LOCKSTEP_QOS.depth, depth))


class LockstepClock:
    """The lockstep side of a SimClockNode (``node``): its publish, its clock state."""

    def __init__(self, node: Any, expected: list[str], params: dict[str, Any]) -> None:
        self.node = node
        self.max_rate = bool(params["max_rate"])
        self.timeout = float(params["lockstep_timeout"])
        self.warn_after = float(params["lockstep_warn_after"])
        self.barrier = lockstep.Barrier(expected, step_ns=node.step_ns)
        self.watch = lockstep.DepartureWatch()
        self.ticked = False  # the first tick (start_time) is out
        self.bad_reports = 0
        self._last_warning = 0.0
        self._last_warned: tuple[str, ...] = ()
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        # reports.allowed_publishers: reports only from the participants (the launcher's
        # "left" reports come from its monitor, a participant); without lockstep_nodes the
        # nodes join as they come, from anyone.
        self.allowed = AllowedPublishers(node, {"reports": expected or [ANY]})
        gate = self.allowed.gate("reports")
        gate.attach(
            node.create_subscription(
                DiagnosticStatus,
                topics.LOCKSTEP.name,
                gate.callback(self._on_report),
                qos_profile(reports_qos(len(expected))),
            )
        )
        period = CHECK_PERIOD if self.max_rate else min(CHECK_PERIOD, PACE_PERIOD)
        self._timer = node.create_timer(period, self._on_timer, clock=steady)
        self._last_check = 0.0
        self._last_retick = 0.0

    # ------------------------------------------------------------------ reports
    def _on_report(self, msg: DiagnosticStatus) -> None:
        try:
            report = report_from_message(msg)
        except lockstep.LockstepError as error:
            self.bad_reports += 1
            self.node.get_logger().warning(str(error), throttle_duration_sec=5.0)
            return
        self.barrier.report(report)
        if report.done_ns == lockstep.NOT_STARTED:
            self.retick()
        self.advance()

    def retick(self, wall: float | None = None) -> None:
        """A node (re)started into the running graph has had no tick yet: send the current time
        again (every node's work at a time it has done is idempotent). From the timer, at most
        once a second while one is waiting."""
        waiting = any(r.done_ns == lockstep.NOT_STARTED for r in self.barrier.latest.values())
        if not (self.ticked and waiting):
            return
        if wall is not None and wall - self._last_retick < 1.0:
            return
        self._last_retick = time.monotonic()
        self.node.publish_time(self.node.sim_ns)

    # ------------------------------------------------------------------ time
    def advance(self) -> None:
        """Publish the next time if the barrier lets the clock leave the current one and the
        pace allows it (the first tick once the clock may start)."""
        node = self.node
        if node.finished:
            return
        if not self.ticked:
            if node.ready_to_start():
                node.running_since = time.monotonic()
                self.ticked = True
                node.publish_time(node.start_ns)
            return
        t = node.sim_ns
        if not self.barrier.may_advance(t):
            return
        nxt = self.barrier.next_time(t)
        if node.end_ns is not None:
            nxt = min(nxt, node.end_ns)
        if not self.max_rate:
            due = node.running_since + (nxt - node.start_ns) / NS_PER_S / node.rate_factor
            if time.monotonic() < due:
                return
        self.barrier.start()
        node.publish_time(nxt)
        if node.end_ns is not None and nxt >= node.end_ns:
            node.finished = True
            node.get_logger().info(f"reached end_time {node.end_ns / NS_PER_S} s; holding")

    def _on_timer(self) -> None:
        self.advance()
        wall = time.monotonic()
        if wall - self._last_check < CHECK_PERIOD:
            return
        self._last_check = wall
        self.retick(wall)
        self.check_holders(wall)
        self.node.maybe_diagnostics(wall)

    # ------------------------------------------------------------------ holders
    def holders(self, wall: float) -> list[lockstep.Holder]:
        if not self.ticked or self.node.finished:
            return []
        return self.barrier.holders(self.node.sim_ns, wall)

    def check_holders(self, wall: float) -> None:
        """Warn about a node that holds the clock for long; end the run when one that holds it
        has been gone from the graph for ``timeout``."""
        holders = self.holders(wall)
        if not holders:
            return
        longest = min(holders, key=lambda h: h.since)
        names = tuple(sorted({h.node for h in holders}))
        repeat = names == self._last_warned and wall - self._last_warning < 5.0
        if wall - longest.since >= self.warn_after and not repeat:
            self._last_warning, self._last_warned = wall, names
            self.node.get_logger().warning(
                f"lockstep: held at {self.node.sim_ns / NS_PER_S:.3f} s by "
                + holders_text(holders, wall)
            )
        reported = [h.node for h in holders if h.node in self.barrier.latest]
        present = [
            f"{ns.rstrip('/')}/{name}" for name, ns in self.node.get_node_names_and_namespaces()
        ]
        gone = self.watch.gone(reported, present, wall)
        if gone and gone[0][1] >= self.timeout:
            node, _ = gone[0]
            held = wall - min(h.since for h in holders if h.node == node)
            raise NodeExit(
                EXIT_PARTICIPANT_GONE,
                f"lockstep: {node} left the graph and did not come back within "
                f"{self.timeout:g} s; it held the clock at {self.node.sim_ns / NS_PER_S:.3f} s "
                f"for {held:.1f} s: ending the run",
            )

    def values(self, wall: float) -> dict[str, str]:
        """The lockstep part of the clock's diagnostics."""
        holders = self.holders(wall)
        return {
            "mode": "lockstep",
            "max_rate": str(self.max_rate).lower(),
            "participants": ",".join(self.barrier.participants),
            "holders": holders_text(holders, wall),
            "held_for": f"{max((wall - h.since for h in holders), default=0.0):.3f}",
            "restarts": ",".join(f"{n}:{k}" for n, k in sorted(self.barrier.restarts.items())),
            "departed": ",".join(sorted(self.barrier.departed)),
            "bad_reports": str(self.bad_reports),
            **{k: str(v) for k, v in self.allowed.values().items()},
        }
