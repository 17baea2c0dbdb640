"""Time-stamped steering commands applied on the robot's sample grid.

Pure: no rclpy, no clock; every time is integer nanoseconds of ROS time passed in.

A command's stamp is the instant it must take effect. On the grid t_k = k T_s the robot, for
each tick k in order:

1. reports its true state x(k) stamped t_k;
2. takes the command in effect: among the received commands with stamp <= t_k, the one with
   the latest stamp (the later received one for equal stamps); every other command with
   stamp <= t_k that was not applied yet is *superseded*, and so is a command older than the
   one already in effect; commands with stamp > t_k wait;
3. turns to its heading (``RobotKinematics.apply_heading``) and integrates (27) to x(k+1).

Lockstep (``deferred=True``): steps 2 and 3 of tick k wait for the first ``advance`` at a time
after t_k (``pending_step_ns`` is t_k + 1 ns, the robot's next deadline): by then the lockstep
barrier has made sure that every command sent at t_k has arrived, so a command computed from
the sample at t_k and stamped t_k acts from t_k, as in the offline simulator.

A command is *late* when it arrived after its stamp (it takes effect at the first tick after
its arrival), *early* when it arrived before its stamp (it waits). Its *age* when applied is
t_k - stamp: 0 for a command stamped on the tick it takes effect at.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import NamedTuple

from los_interfaces_py.timebase import NS_PER_S, index_at_or_after, ns_to_seconds
from los_robot_sim.core.kinematics import RobotKinematics, RobotState

ON_TIME, EARLY, LATE, REJECTED = "on_time", "early", "late", "rejected"


@dataclass(frozen=True)
class Command:
    """A received steering command (heading theta_R [rad], signed speed v_R [m/s])."""

    stamp_ns: int
    heading: float
    speed: float
    received_ns: int
    sequence: int = field(default=0, compare=False)  # reception order, breaks stamp ties


@dataclass(frozen=True)
class AppliedCommand:
    """A command taking effect at tick ``tick_ns``; ``age_ns`` = tick - stamp."""

    command: Command
    tick_ns: int
    age_ns: int


class Receipt(NamedTuple):
    """What ``CommandSchedule.receive`` made of a command: a status and, if rejected, why."""

    status: str  # ON_TIME | EARLY | LATE | REJECTED
    reason: str | None = None


class CommandSchedule:
    """Pending commands, the choice of the command in effect, and the timing counters."""

    def __init__(
        self,
        max_pending: int = 1000,
        max_speed: float = math.inf,
        age_limit_ns: int | None = None,
        lead_limit_ns: int | None = None,
    ) -> None:
        """``max_speed`` bounds |v_R| of a command; a command stamped more than ``age_limit_ns``
        before its arrival, or more than ``lead_limit_ns`` after it, is rejected (None: no
        bound)."""
        if max_pending < 1:
            raise ValueError(f"max_pending must be >= 1, got {max_pending!r}")
        if not max_speed > 0:
            raise ValueError(f"max_speed must be > 0, got {max_speed!r}")
        self.max_pending = int(max_pending)
        self.max_speed = float(max_speed)
        self.age_limit_ns, self.lead_limit_ns = age_limit_ns, lead_limit_ns
        self.rejections: dict[str, int] = {}  # kind -> count
        self.last_valid_received_ns: int | None = None
        self._pending: list[Command] = []
        self.current: AppliedCommand | None = None
        self.received = 0
        self.applied = 0
        self.late = 0
        self.early = 0
        self.superseded = 0
        self.rejected = 0
        self.flushed = 0  # pending commands dropped by clear()
        self.last_age_ns: int | None = None
        self.max_age_ns: int | None = None
        self.max_lateness_ns: int | None = None  # received - stamp, over the late commands
        self.last_late_stamp_ns: int | None = None
        self.last_rejection: str | None = None
        self._sequence = 0

    @property
    def pending(self) -> int:
        """Commands received and neither applied nor superseded yet."""
        return len(self._pending)

    def reject(self, reason: str, kind: str = "unreadable") -> Receipt:
        """Count a rejected command (``kind`` groups the counts: unreadable, non-finite, ...)."""
        self.received += 1
        self.rejected += 1
        self.last_rejection = reason
        self.rejections[kind] = self.rejections.get(kind, 0) + 1
        return Receipt(REJECTED, reason)

    def receive(self, stamp_ns: int, heading: float, speed: float, received_ns: int) -> Receipt:
        """Take a command stamped ``stamp_ns`` that arrived at ``received_ns``."""
        if not (math.isfinite(heading) and math.isfinite(speed)):
            return self.reject(
                f"non-finite command heading={heading!r} speed={speed!r}", "non-finite"
            )
        if abs(speed) > self.max_speed:
            return self.reject(
                f"speed {speed!r} m/s above the maximum {self.max_speed:g} m/s", "over speed"
            )
        if stamp_ns < 0:
            return self.reject(f"negative stamp {stamp_ns} ns", "stamp")
        if self.age_limit_ns is not None and stamp_ns < received_ns - self.age_limit_ns:
            return self.reject(
                f"stamp {(received_ns - stamp_ns) / NS_PER_S:.3f} s in the past", "stale stamp"
            )
        if self.lead_limit_ns is not None and stamp_ns > received_ns + self.lead_limit_ns:
            return self.reject(
                f"stamp {(stamp_ns - received_ns) / NS_PER_S:.3f} s in the future", "future stamp"
            )
        if len(self._pending) >= self.max_pending:
            return self.reject(f"{self.max_pending} commands already pending", "queue full")
        self.received += 1
        self.last_valid_received_ns = int(received_ns)
        command = Command(
            int(stamp_ns), float(heading), float(speed), int(received_ns), self._sequence
        )
        self._sequence += 1
        self._pending.append(command)
        if received_ns > stamp_ns:
            self.late += 1
            lateness = int(received_ns) - int(stamp_ns)
            self.max_lateness_ns = (
                lateness if self.max_lateness_ns is None else max(self.max_lateness_ns, lateness)
            )
            self.last_late_stamp_ns = int(stamp_ns)
            return Receipt(LATE)
        if received_ns < stamp_ns:
            self.early += 1
            return Receipt(EARLY)
        return Receipt(ON_TIME)

    def clear(self) -> int:
        """Drop the pending commands and the one in effect (time went back: a new timeline);
        the counters are kept. Returns how many pending commands were dropped."""
        dropped = len(self._pending)
        self.flushed += dropped
        self._pending = []
        self.current = None
        self.last_valid_received_ns = None
        return dropped

    def take_effect(self, tick_ns: int) -> AppliedCommand | None:
        """The command that newly takes effect at tick ``tick_ns`` (None: keep the current one).

        Ticks must be passed in increasing order.
        """
        due = [c for c in self._pending if c.stamp_ns <= tick_ns]
        if not due:
            return None
        self._pending = [c for c in self._pending if c.stamp_ns > tick_ns]
        best = max(due, key=lambda c: (c.stamp_ns, c.sequence))
        current = self.current.command if self.current is not None else None
        if current is not None and (best.stamp_ns, best.sequence) < (
            current.stamp_ns,
            current.sequence,
        ):
            self.superseded += len(due)  # all older than the command already in effect
            return None
        self.superseded += len(due) - 1
        age = int(tick_ns) - best.stamp_ns
        self.applied += 1
        self.last_age_ns = age
        self.max_age_ns = age if self.max_age_ns is None else max(self.max_age_ns, age)
        self.current = AppliedCommand(best, int(tick_ns), age)
        return self.current


class Tick(NamedTuple):
    """One processed grid tick: the state x(k) reported at t_k and the command that took effect."""

    k: int  # the grid index: t_k = k T_s (not ``index``: tuple.index)
    stamp_ns: int
    state: RobotState
    applied: AppliedCommand | None
    heading_set: (
        float | None
    )  # the heading actually set (turn-rate limited), if a command took effect


class ScheduledRobot:
    """RobotKinematics driven by a CommandSchedule on the grid t_k = k T_s.

    ``time_origin_ns`` is scenario t = 0: the first tick is the grid index at or after it; None
    means the first grid tick at or after the first ``advance`` call. If the origin lies more
    than ``max_start_lag_ns`` before the first ``advance`` (e.g. origin 0 on wall time), the
    robot starts at the current tick instead and ``skipped_ticks`` says how many it skipped.
    """

    def __init__(
        self,
        kinematics: RobotKinematics,
        schedule: CommandSchedule,
        sample_time_ns: int,
        time_origin_ns: int | None = None,
        max_start_lag_ns: int | None = None,
        command_timeout_ns: int | None = None,
        deferred: bool = False,
    ) -> None:
        """``command_timeout_ns``: with no valid command received for longer than this, the
        robot stops (speed 0) until the next command takes effect (None: never). ``deferred``:
        the lockstep order (module docstring)."""
        if sample_time_ns <= 0:
            raise ValueError(f"sample_time_ns must be > 0, got {sample_time_ns!r}")
        if time_origin_ns is not None and time_origin_ns < 0:
            raise ValueError(f"time_origin_ns must be >= 0 or None, got {time_origin_ns!r}")
        self.kinematics = kinematics
        self.schedule = schedule
        self.sample_time_ns = int(sample_time_ns)
        self.sample_time = ns_to_seconds(self.sample_time_ns)
        self.time_origin_ns = time_origin_ns
        self.max_start_lag_ns = max_start_lag_ns
        self.next_index: int | None = None
        self.first_index: int | None = None
        self.skipped_ticks = 0
        self.command_timeout_ns = command_timeout_ns
        self.stopped = False
        self.timeouts = 0
        self.deferred = bool(deferred)
        self._pending_k: int | None = None  # deferred: tick reported, not yet integrated

    @property
    def pending_step_ns(self) -> int | None:
        """Deferred: t_k + 1 ns of the tick reported and not yet integrated, else None."""
        return None if self._pending_k is None else self._pending_k * self.sample_time_ns + 1

    def next_tick_ns(self) -> int | None:
        """The robot's next deadline: its pending step, else its next tick (None before the
        first ``advance``)."""
        if self._pending_k is not None:
            return self.pending_step_ns
        return None if self.next_index is None else self.next_index * self.sample_time_ns

    @property
    def state(self) -> RobotState:
        return self.kinematics.state

    def restart(self, kinematics: RobotKinematics) -> int:
        """Start again from ``kinematics`` (its start state) at the next ``advance``, with the
        schedule cleared (time went back: a new timeline). Returns the pending commands dropped."""
        self.kinematics = kinematics
        self.next_index = self.first_index = None
        self.stopped = False
        self._pending_k = None
        return self.schedule.clear()

    def _timed_out(self, tick_ns: int) -> bool:
        last = self.schedule.last_valid_received_ns
        return (
            self.command_timeout_ns is not None
            and self.kinematics.has_command
            and last is not None
            and tick_ns - last > self.command_timeout_ns
        )

    def _start(self, now_ns: int) -> int:
        """Set the first tick (see the class docstring); returns its index."""
        now_index = index_at_or_after(now_ns, self.sample_time_ns)
        if self.time_origin_ns is None:
            self.next_index = self.first_index = now_index
            return now_index
        first = index_at_or_after(self.time_origin_ns, self.sample_time_ns)
        lag = now_ns - first * self.sample_time_ns
        if self.max_start_lag_ns is not None and lag > self.max_start_lag_ns:
            self.skipped_ticks = now_index - first
            first = now_index
        self.next_index = self.first_index = first
        return first

    def _integrate(self, k: int) -> tuple[AppliedCommand | None, float | None]:
        """Steps 2 and 3 of tick k: the command in effect at t_k, then x(k+1)."""
        t_k = k * self.sample_time_ns
        applied = self.schedule.take_effect(t_k)
        heading = None
        if applied is not None:
            heading = self.kinematics.apply_heading(applied.command.heading, self.sample_time)
            self.stopped = False
        elif self._timed_out(t_k):
            self.kinematics.stop()
            self.stopped = True
            self.timeouts += 1
        self.kinematics.step(self.sample_time)  # x(k+1)
        return applied, heading

    def advance(self, now_ns: int) -> list[Tick]:
        """Process every tick t_k <= ``now_ns`` not processed yet, in order."""
        k = self.next_index
        if k is None:
            k = self._start(int(now_ns))
        if self.deferred:
            return self._advance_deferred(int(now_ns), k)
        ticks: list[Tick] = []
        while k * self.sample_time_ns <= now_ns:
            t_k = k * self.sample_time_ns
            state = self.kinematics.state  # x(k), reported at t_k
            applied, heading = self._integrate(k)
            ticks.append(Tick(k, t_k, state, applied, heading))
            k = self.next_index = k + 1
        return ticks

    def _advance_deferred(self, now_ns: int, k: int) -> list[Tick]:
        """Lockstep: integrate the pending tick once the time is past it, then report every
        tick due; the last one reported stays pending (its Tick carries no command)."""
        ticks: list[Tick] = []
        while True:
            if self._pending_k is not None:
                if now_ns <= self._pending_k * self.sample_time_ns:
                    break
                self._integrate(self._pending_k)
                self._pending_k = None
                k = self.next_index = k + 1
            t_k = k * self.sample_time_ns
            if t_k > now_ns:
                break
            ticks.append(Tick(k, t_k, self.kinematics.state, None, None))
            self._pending_k = k
        return ticks
