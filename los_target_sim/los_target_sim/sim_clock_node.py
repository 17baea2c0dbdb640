"""``sim_clock``: the one source of /clock. It runs on wall time (never use_sim_time) and
advances simulated time by ``step`` every ``step / rate_factor`` wall seconds.

Every message advances the time by one step, on the grid start_time + n step. When the
process falls behind (its timer fired late: the machine was busy), the time does not jump:
the steps it could not publish on schedule are counted in ``slipped_steps`` and the achieved
rate factor falls below ``rate_factor``. A jump would hand every node several samples at once
and make the commands computed from them late (measured: a 6.4 graph at x3 whose clock
jumped from 0 to 1 s at its start got two commands late and captured 0.9 s later). With
``catch_up`` true the clock keeps the rate on average instead: the time after a wall time w
is start_time + floor(w rate_factor / step) step, and one message advances several steps
(counted in ``coalesced_steps``). With ``wait_for_subscribers`` = N it publishes start_time until N
subscriptions to /clock exist, and with ``wait_for_start`` also until its ``~/start`` service
(std_srvs/Trigger) is called; then it starts. At ``end_time`` (> 0) it stops advancing and keeps
publishing end_time once per wall second.

With ``lockstep`` true the clock is the lockstep barrier instead (``lockstep_clock``; docs/
design.md, "Lockstep"): the time advances only when every participant has finished the
current step, to the earliest deadline after it (at most ``step``), as fast as the graph can
(``max_rate``) or at most ``rate_factor`` x real time.
"""

from __future__ import annotations

import time

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rosgraph_msgs.msg import Clock as ClockMsg
from std_srvs.srv import Trigger

from los_interfaces_py import topics
from los_interfaces_py.conversions import clock_message
from los_interfaces_py.ros_params import (
    Param,
    ParameterError,
    declare_parameters,
    diagnostics_message,
    positive_problem,
    qos_profile,
    run_node,
)
from los_interfaces_py.timebase import NS_PER_S, sample_time_problem, seconds_to_ns
from los_target_sim.lockstep_clock import LockstepClock

PARAMETERS = (
    Param(
        "rate_factor",
        1.0,
        "simulated seconds per wall second (1 = real time, 10 = ten times faster)",
        min=0.0,
        check=positive_problem,
    ),
    Param(
        "step",
        0.005,
        "simulated seconds per /clock message [s] (> 0, at least 1 ns)",
        min=0.0,
        check=sample_time_problem,
    ),
    Param("start_time", 0.0, "simulated time of the first /clock message [s]", min=0.0),
    Param(
        "wait_for_subscribers",
        0,
        "hold the time at start_time until at least this many subscriptions to "
        "/clock exist (0: start at once)",
        min=0,
    ),
    Param(
        "wait_for_start",
        False,
        "also hold the time at start_time until the ~/start service (std_srvs/Trigger) "
        "is called, e.g. by a launcher once every data path is matched",
    ),
    Param("end_time", 0.0, "stop advancing at this simulated time [s] (0: run forever)", min=0.0),
    Param(
        "catch_up",
        False,
        "when behind schedule, jump several steps to keep the rate factor on average "
        "(false: one step per message, the rate falls instead)",
    ),
    Param(
        "lockstep",
        False,
        "lockstep: advance to the next step only when every participant (its reports on "
        "/lockstep) has finished the current one; step is then the largest step",
    ),
    Param(
        "lockstep_nodes",
        [],
        "lockstep: fully qualified names of the nodes awaited from the first step (others "
        "join by reporting)",
    ),
    Param(
        "max_rate",
        False,
        "lockstep: step as fast as the graph can (rate_factor is ignored)",
    ),
    Param(
        "lockstep_timeout",
        10.0,
        "lockstep: a participant holding the clock that has been gone from the graph this "
        "long [wall s] ends the run (exit status 3)",
        min=0.0,
        check=positive_problem,
    ),
    Param(
        "lockstep_warn_after",
        1.0,
        "lockstep: warn when a node has held the clock this long [wall s]",
        min=0.0,
        check=positive_problem,
    ),
)


class SimClockNode(Node):
    """Publishes rosgraph_msgs/Clock on /clock from a wall-clock (steady) timer."""

    def __init__(self) -> None:
        super().__init__("sim_clock")
        if self.get_parameter("use_sim_time").value:
            raise ParameterError(
                "use_sim_time: sim_clock is the source of /clock and runs on wall time; "
                "it cannot use simulated time"
            )
        p = declare_parameters(self, PARAMETERS)
        self.rate_factor = float(p["rate_factor"])
        self.step_ns = seconds_to_ns(p["step"])
        self.start_ns = seconds_to_ns(p["start_time"])
        self.end_ns = seconds_to_ns(p["end_time"]) if p["end_time"] > 0.0 else None
        if self.end_ns is not None and self.end_ns <= self.start_ns:
            raise ParameterError(
                f"end_time: must be > start_time = {p['start_time']!r} (or 0: run forever), "
                f"got {p['end_time']!r}"
            )
        self.wait_for_subscribers = int(p["wait_for_subscribers"])
        self.catch_up = bool(p["catch_up"])
        self.start_requested = not p["wait_for_start"]

        self.sim_ns = self.start_ns
        self.running_since: float | None = (
            None  # wall (monotonic) time when time started advancing
        )
        self.published = 0
        self.coalesced_steps = 0
        self.slipped_steps = 0
        self.finished = False
        self._last_end_publish = 0.0
        self._last_diag_sim_ns = self.start_ns
        self._last_diag_wall = time.monotonic()

        self.clock_pub = self.create_publisher(
            ClockMsg, topics.CLOCK.name, qos_profile(topics.CLOCK_QOS)
        )
        self.diag_pub = self.create_publisher(
            DiagnosticArray, topics.DIAGNOSTICS.name, qos_profile(topics.DIAGNOSTICS_QOS)
        )
        if not self.start_requested:
            self.create_service(Trigger, "~/start", self._on_start)
        self.lockstep: LockstepClock | None = None
        if p["lockstep"]:
            self.lockstep = LockstepClock(self, list(p["lockstep_nodes"]), p)
        else:
            period = self.step_ns / NS_PER_S / self.rate_factor
            self.timer = self.create_timer(
                period, self._on_timer, clock=Clock(clock_type=ClockType.STEADY_TIME)
            )
        self.get_logger().info(self._start_line(p))

    def _start_line(self, p: dict) -> str:
        if self.lockstep is not None:
            pace = (
                "as fast as the graph can" if p["max_rate"] else f"at most x{self.rate_factor:g}"
            )
            how = f"lockstep, steps of at most {p['step']} s, {pace}"
        else:
            period = self.step_ns / NS_PER_S / self.rate_factor
            how = (
                f"step {p['step']} s every {period:.6f} wall s "
                f"(rate x{self.rate_factor:g}{', catching up' if self.catch_up else ''})"
            )
        return (
            f"/clock from {p['start_time']} s, {how}"
            + (
                f", waiting for {self.wait_for_subscribers} subscribers"
                if self.wait_for_subscribers
                else ""
            )
            + ("" if self.start_requested else ", waiting for ~/start")
            + (f", until {p['end_time']} s" if self.end_ns is not None else "")
        )

    def ready_to_start(self) -> bool:
        """The start was requested and the /clock subscriptions waited for are matched (the
        graph's count and the publisher's own: a subscription can be in the graph a moment
        before this publisher matches it; messages sent before are lost)."""
        subscribers = min(
            self.count_subscribers(topics.CLOCK.name), self.clock_pub.get_subscription_count()
        )
        if subscribers < self.wait_for_subscribers or not self.start_requested:
            return False
        self.get_logger().info(f"starting: {subscribers} subscriber(s) on {topics.CLOCK.name}")
        return True

    # ------------------------------------------------------------------ timer
    def _on_timer(self) -> None:
        wall = time.monotonic()
        if self.running_since is None:
            if not self.ready_to_start():
                self._publish(self.start_ns)  # hold at start_time
                self.maybe_diagnostics(wall)
                return
            # Half a period back: the timer's ticks fall mid-step, so their jitter never crosses
            # a step boundary (which would count a slipped step on an idle machine).
            self.running_since = wall - 0.5 * self.step_ns / NS_PER_S / self.rate_factor
            self._publish(self.start_ns)
        if self.finished:
            if wall - self._last_end_publish >= 1.0:
                self._publish(self.sim_ns)
                self._last_end_publish = wall
            self.maybe_diagnostics(wall)
            return
        scheduled = (
            self.start_ns
            + int((wall - self.running_since) * self.rate_factor * NS_PER_S // self.step_ns)
            * self.step_ns
        )
        if self.catch_up:
            target = scheduled
        else:
            target = min(scheduled, self.sim_ns + self.step_ns)
            self.slipped_steps = max(self.slipped_steps, (scheduled - target) // self.step_ns)
        if self.end_ns is not None and target >= self.end_ns:
            target, self.finished = self.end_ns, True
            self._last_end_publish = wall
            self.get_logger().info(f"reached end_time {self.end_ns / NS_PER_S} s; holding")
        if target > self.sim_ns or self.published == 0:
            advanced = (target - self.sim_ns) // self.step_ns
            self.coalesced_steps += max(advanced - 1, 0)
            self.sim_ns = target
            self._publish(target)
        self.maybe_diagnostics(wall)

    def _on_start(self, request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        self.start_requested = True
        response.success = True
        response.message = (
            "already running"
            if self.running_since is not None
            else f"starting once {self.wait_for_subscribers} /clock subscriptions are matched"
        )
        return response

    def _publish(self, stamp_ns: int) -> None:
        self.clock_pub.publish(clock_message(stamp_ns))
        self.published += 1

    def publish_time(self, stamp_ns: int) -> None:
        """Lockstep: the time is now ``stamp_ns``."""
        self.sim_ns = stamp_ns
        self._publish(stamp_ns)

    # ------------------------------------------------------------------ diagnostics
    def achieved_rate(self, wall: float) -> float:
        if self.running_since is None or wall <= self.running_since:
            return 0.0
        return (self.sim_ns - self.start_ns) / NS_PER_S / (wall - self.running_since)

    def maybe_diagnostics(self, wall: float) -> None:
        """About once per simulated second, and at least once per wall second."""
        if self.sim_ns - self._last_diag_sim_ns < NS_PER_S and wall - self._last_diag_wall < 1.0:
            return
        self._last_diag_sim_ns, self._last_diag_wall = self.sim_ns, wall
        state = (
            "finished"
            if self.finished
            else "running"
            if self.running_since is not None
            else "waiting"
        )
        values = {
            "sim_time": f"{self.sim_ns / NS_PER_S:.6f}",
            "state": state,
            "rate_factor": f"{self.rate_factor:g}",
            "achieved_rate_factor": f"{self.achieved_rate(wall):.4f}",
            "step": f"{self.step_ns / NS_PER_S:g}",
            "messages": str(self.published),
            "coalesced_steps": str(self.coalesced_steps),
            "slipped_steps": str(self.slipped_steps),
            "catch_up": str(self.catch_up).lower(),
            "subscribers": str(self.count_subscribers(topics.CLOCK.name)),
        }
        if self.lockstep is not None:
            values.update(self.lockstep.values(wall))
        self.diag_pub.publish(
            diagnostics_message(
                self.get_name(),
                DiagnosticStatus.OK,
                f"{state} at {self.sim_ns / NS_PER_S:.3f} s",
                values,
                self.sim_ns,
                self.get_fully_qualified_name(),
            )
        )


def main(args: list[str] | None = None) -> int:
    return run_node(SimClockNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
