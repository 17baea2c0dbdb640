"""robot_sim: the paper's robot (27) on the sample grid t_k = k * sample_time of ROS time.

For every grid tick the node publishes the true state x(k) on robot/truth (nav_msgs/Odometry,
child_frame_id "robot", stamped t_k), takes the command in effect (the received command on
robot/cmd with the latest stamp <= t_k) and integrates to x(k+1). Timing, command choice and
the late/early/superseded/age bookkeeping are ``los_robot_sim.core.command_schedule``; this
node converts messages and reads the clock (``get_clock()``, so use_sim_time is honoured).
Commands are taken only from ``cmd.allowed_publishers`` (default: command_link; README,
"Trust").
"""

from __future__ import annotations

import sys
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import TwistStamped
from nav_msgs.msg import Odometry
from rclpy.node import Node

from los_interfaces_py.allowed_publishers import AllowedPublishers
from los_interfaces_py.conversions import (
    ConversionError,
    command_from_twist,
    odometry,
)
from los_interfaces_py.lockstep_participant import LOCKSTEP_PARAMETER, LockstepParticipant
from los_interfaces_py.params import ROBOT_FROM_SCENARIO, ROBOT_NODE
from los_interfaces_py.ros_params import (
    GRID_PARAMETERS,
    Param,
    declare_parameters,
    diagnostics_message,
    on_backward_time_jump,
    positive_problem,
    qos_profile,
    report_matching_while_held,
    run_node,
    scenario_parameters,
)
from los_interfaces_py.timebase import sample_period_ns, seconds_to_ns
from los_interfaces_py.topics import (
    DATA_QOS,
    DIAGNOSTICS,
    DIAGNOSTICS_QOS,
    FRESH_READER_QOS,
    ROBOT_COMMAND,
    ROBOT_TRUTH,
    allowed_publisher,
)
from los_robot_sim.core.command_schedule import (
    REJECTED,
    CommandSchedule,
    ScheduledRobot,
)
from los_robot_sim.core.kinematics import RobotKinematics

CHILD_FRAME = "robot"


PARAMETERS = (
    *GRID_PARAMETERS,  # the first tick is the grid point at or after time_origin
    # start, speed and max_turn_rate: their scenario rows (robot.*; params.ROBOT_FROM_SCENARIO)
    *scenario_parameters(ROBOT_FROM_SCENARIO),
    Param(
        "initial_heading",
        0.0,
        "heading before the first command [rad] (los_graph gives the scenario's: "
        "robot.initial_heading, or along the initial LOS)",
    ),
    Param(
        "command_timeout",
        2.0,
        "with no valid command received for longer than this [s of ROS time] the "
        "robot stops (speed 0) until the next command; 0 = never",
        min=0.0,
    ),
    Param("max_speed", 0.0, "reject commands with |v_R| above this [m/s]; 0 = |speed|", min=0.0),
    Param(
        "max_command_age",
        10.0,
        "reject commands stamped more than this [s] before they arrived; 0 = no bound",
        min=0.0,
    ),
    Param(
        "max_command_lead",
        60.0,
        "reject commands stamped more than this [s] after they arrived; 0 = no bound",
        min=0.0,
    ),
    Param(
        "check_period",
        0.0,
        "timer period [s of ROS time] that processes due ticks; 0 = sample_time / 4",
        min=0.0,
    ),
    Param("max_pending", 1000, "most commands waiting for their stamp; more are rejected", min=1),
    Param(
        "max_start_lag",
        600.0,
        "if time_origin lies more than this [s] before the first tick, start at the "
        "current tick instead of catching up (e.g. time_origin 0 on wall time)",
        min=0.0,
    ),
    Param(
        "diagnostics_period",
        1.0,
        "period of the /diagnostics status [s of ROS time]",
        min=0.0,
        check=positive_problem,
    ),
    LOCKSTEP_PARAMETER,
)


def _ms(ns: int | None) -> str:
    return "nan" if ns is None else f"{ns / 1e6:.3f}"


class RobotSimNode(Node):
    """Publishes the robot's true state on the grid and applies time-stamped commands."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(ROBOT_NODE, **kwargs)
        p = declare_parameters(self, PARAMETERS)
        self._speed = p["speed"]
        origin = seconds_to_ns(p["time_origin"]) if p["time_origin"] >= 0.0 else None
        self._make_robot(p, origin)
        self._was_stopped = False
        self._speed_mismatch = 0
        self._published = 0
        self._time_resets = 0
        self._skip_reported = False
        self._make_publishers(p["lockstep"])
        self._make_subscriptions()
        self._make_timers(p)
        origin_text = "the first tick" if origin is None else f"{p['time_origin']:.6g} s"
        self.get_logger().info(
            f"robot at {p['start']} m, v_R {p['speed']:.6g} m/s, T_s {p['sample_time']:.6g} s, "
            f"time origin {origin_text}"
        )

    def _make_robot(self, p: dict, origin: int | None) -> None:
        """The kinematics, the command schedule and the robot stepping them on the grid."""
        self._make_kinematics = lambda: RobotKinematics(
            tuple(p["start"]), p["speed"], p["initial_heading"], p["max_turn_rate"] or None
        )
        kinematics = self._make_kinematics()
        max_speed = p["max_speed"] or abs(p["speed"]) * (1.0 + 1e-9)
        self._schedule = CommandSchedule(
            p["max_pending"],
            max_speed,
            seconds_to_ns(p["max_command_age"]) if p["max_command_age"] else None,
            seconds_to_ns(p["max_command_lead"]) if p["max_command_lead"] else None,
        )
        self._command_timeout = p["command_timeout"]
        sample_ns = sample_period_ns(p["sample_time"])
        self._robot = ScheduledRobot(
            kinematics,
            self._schedule,
            sample_ns,
            origin,
            seconds_to_ns(p["max_start_lag"]),
            seconds_to_ns(p["command_timeout"]) if p["command_timeout"] else None,
            deferred=p["lockstep"],
        )

    def _make_publishers(self, lockstep: bool) -> None:
        qos = qos_profile(DATA_QOS)
        # Lockstep: x(k) is published from the tick t_k and the step [t_k, t_k+1] integrated
        # from the tick t_k + 1 ns, when every command sent at t_k has arrived.
        self._lockstep = LockstepParticipant(
            self, lockstep, on_tick=self._advance, next_deadline=self._robot.next_tick_ns
        )
        self._truth_pub = self._lockstep.publisher(Odometry, ROBOT_TRUTH.name, qos)
        self._diag_pub = self.create_publisher(
            DiagnosticArray, DIAGNOSTICS.name, qos_profile(DIAGNOSTICS_QOS)
        )

    def _make_subscriptions(self) -> None:
        # cmd.allowed_publishers: commands only from the command link by default.
        self._allowed = AllowedPublishers(self, {"cmd": [allowed_publisher(ROBOT_COMMAND)]})
        self._cmd_sub = self._lockstep.subscription(
            TwistStamped,
            ROBOT_COMMAND.name,
            self._on_command,
            qos_profile(FRESH_READER_QOS),
            gate=self._allowed.gate("cmd"),
        )

    def _make_timers(self, p: dict) -> None:
        if not self._lockstep.enabled:
            period = p["check_period"] or p["sample_time"] / 4.0
            self._tick_timer = self.create_timer(period, self._on_timer)
        self._diag_timer = self.create_timer(p["diagnostics_period"], self._publish_diagnostics)
        self._jump_handle = on_backward_time_jump(self, self._on_time_jump)
        report_matching_while_held(self, self._diag_pub)

    def _on_command(self, msg: TwistStamped) -> None:
        now = self._lockstep.now_ns()
        try:
            # the velocity setpoint's heading: its direction, turned by pi when v_R < 0
            stamp, heading, speed = command_from_twist(msg, self._speed)
        except ConversionError as error:
            receipt = self._schedule.reject(
                str(error), "non-finite" if "non-finite" in str(error) else "unreadable"
            )
        else:
            receipt = self._schedule.receive(stamp, heading, speed, now)
            if receipt.status != REJECTED and abs(speed - self._speed) > 1e-6 * max(
                1.0, abs(self._speed)
            ):
                self._speed_mismatch += 1
                self.get_logger().warning(
                    f"command speed {speed:.6g} m/s differs from v_R {self._speed:.6g} m/s; "
                    "the robot keeps v_R",
                    throttle_duration_sec=5.0,
                )
        if receipt.status == REJECTED:
            self.get_logger().warning(
                f"rejected command ({self._schedule.rejected} so far): {receipt.reason}",
                throttle_duration_sec=1.0,
            )

    def _on_time_jump(self, delta_ns: int) -> None:
        """ROS time went back (a sim clock restarted, a bag looping): a new run from the start."""
        if self._robot.next_index is None:
            return  # not started yet: nothing to reset
        self._time_resets += 1
        dropped = self._robot.restart(self._make_kinematics())
        self._was_stopped = False
        self.get_logger().warning(
            f"ROS time jumped back by {-delta_ns / 1e9:.3f} s: robot reset to its start "
            f"state, {dropped} pending commands dropped"
        )

    def _on_timer(self) -> None:
        self._advance(self.get_clock().now().nanoseconds)

    def _advance(self, now: int) -> None:
        for tick in self._robot.advance(now):
            if self._robot.stopped != self._was_stopped:
                self._was_stopped = self._robot.stopped
                if self._robot.stopped:
                    self.get_logger().warning(
                        f"no valid command for more than {self._command_timeout:g} s: "
                        "stopped (speed 0) until the next command"
                    )
                else:
                    self.get_logger().info("commands again: moving")
            self._truth_pub.publish(
                odometry(
                    tick.state.as_state_vector(),
                    None,
                    tick.stamp_ns,
                    CHILD_FRAME,
                    yaw=tick.state.heading,
                )
            )
            self._published += 1
            if tick.applied is not None:
                self.get_logger().debug(
                    f"tick {tick.k}: heading {tick.heading_set:.6g} rad (command stamped "
                    f"{tick.applied.command.stamp_ns} ns, age {_ms(tick.applied.age_ns)} ms)"
                )
        if self._robot.skipped_ticks and not self._skip_reported:
            self._skip_reported = True
            self.get_logger().warning(
                f"time_origin lies more than max_start_lag before now: started at tick "
                f"{self._robot.first_index}, {self._robot.skipped_ticks} ticks skipped"
            )

    def _values(self) -> dict[str, str]:
        s, state = self._schedule, self._robot.state
        return {
            "commands_received": str(s.received),
            "commands_applied": str(s.applied),
            "commands_late": str(s.late),
            "commands_early": str(s.early),
            "commands_superseded": str(s.superseded),
            "commands_rejected": str(s.rejected),
            "commands_pending": str(s.pending),
            "speed_mismatch": str(self._speed_mismatch),
            **{k: str(v) for k, v in self._allowed.values().items()},
            "last_command_age_ms": _ms(s.last_age_ns),
            "max_command_age_ms": _ms(s.max_age_ns),
            "max_command_lateness_ms": _ms(s.max_lateness_ns),
            "last_late_command_stamp": "none"
            if s.last_late_stamp_ns is None
            else f"{s.last_late_stamp_ns / 1e9:.3f}",
            "last_rejection": s.last_rejection or "",
            "ticks_published": str(self._published),
            "skipped_ticks": str(self._robot.skipped_ticks),
            "time_resets": str(self._time_resets),
            "commands_flushed": str(s.flushed),
            "stopped": str(self._robot.stopped).lower(),
            "command_timeouts": str(self._robot.timeouts),
            **{f"rejected: {kind}": str(n) for kind, n in sorted(s.rejections.items())},
            "x": f"{state.x:.6f}",
            "y": f"{state.y:.6f}",
            "heading": f"{state.heading:.6f}",
            "speed": f"{state.speed:.6g}",
        }

    def _publish_diagnostics(self) -> None:
        if self._robot.stopped:
            level, message = (
                DiagnosticStatus.WARN,
                f"stopped: no valid command for > {self._command_timeout:g} s",
            )
        elif self._schedule.rejected:
            level, message = DiagnosticStatus.WARN, f"{self._schedule.rejected} commands rejected"
        elif not self._robot.kinematics.has_command:
            level, message = DiagnosticStatus.OK, "waiting for the first command"
        else:
            level, message = DiagnosticStatus.OK, "moving"
        self._diag_pub.publish(
            diagnostics_message(
                self.get_name(),
                level,
                message,
                self._values(),
                self.get_clock().now().nanoseconds,
                self.get_fully_qualified_name(),
            )
        )


def main(args: list[str] | None = None) -> int:
    return run_node(RobotSimNode, args)


if __name__ == "__main__":
    sys.exit(main())
