"""``target_sim``: publishes the target's true state on ``target/truth`` at every sample stamp.

A timer of period sample_time / 4 on the node clock (use_sim_time honoured) publishes, on
each call, every grid index k not yet published with t_k <= now, stamped t_k, with the motion
model's state at the scenario time of t_k (see ``core/sampling.py``); so no sample is skipped
when the clock jumps. Samples before time_origin are not published. Under use_sim_time, ROS
time 0 means that no /clock message has arrived yet, and nothing is published. When ROS time
jumps back (a sim clock restarted, a bag looping) the node starts over: the grid is resolved
again and the samples from time_origin on are published anew (``time_resets``, a warning).
"""

from __future__ import annotations

from typing import Any

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from nav_msgs.msg import Odometry
from rclpy.node import Node

from los_interfaces_py import topics
from los_interfaces_py.conversions import (
    OBJECT_NAMES,
    TARGET_ID,
    ConversionError,
    odometry,
)
from los_interfaces_py.lockstep_participant import LOCKSTEP_PARAMETER, LockstepParticipant
from los_interfaces_py.params import motion_settings
from los_interfaces_py.ros_params import (
    GRID_PARAMETERS,
    Param,
    ParameterError,
    declare_parameters,
    diagnostics_message,
    on_backward_time_jump,
    param_of,
    qos_profile,
    report_matching_while_held,
    run_node,
)
from los_interfaces_py.scenario import MOTION_SETTINGS, MotionSpec, motion_problem
from los_interfaces_py.settings import SettingError
from los_interfaces_py.timebase import SampleGrid
from los_target_sim.core.motion import TargetMotion, make_motion

PARAMETERS = (
    *GRID_PARAMETERS,
    Param("motion_type", "straight", "target motion model", choices=tuple(MOTION_SETTINGS)),
    # speed and every motion type's parameters: their scenario rows (target.motion.*)
    *(param_of(r) for r in motion_settings()),
    Param(
        "max_catch_up",
        10000,
        "most samples published in one timer call; at start more than this many "
        "due samples is an invalid time_origin, later the oldest are skipped (counted)",
        min=1,
    ),
    LOCKSTEP_PARAMETER,
)


def motion_from_parameters(values: dict[str, Any]) -> TargetMotion:
    """The motion model of the chosen ``motion_type``, its parameters checked by their
    scenario rows (``motion_problem`` too; waypoints: ``speeds``, when not empty, wins over
    ``speed``); raises ParameterError naming the parameter."""
    motion_type = values["motion_type"]
    params: dict[str, Any] = {}
    for r in MOTION_SETTINGS[motion_type]:
        value = values[r.name]
        if r.kind == "points":
            if len(value) % 2:
                raise ParameterError(
                    f"points: expected [x0, y0, x1, y1, ...] (an even count), got {value!r}"
                )
            value = [value[i : i + 2] for i in range(0, len(value), 2)]
        try:
            params[r.name] = r.convert(r.name, r.from_ros(value))
        except SettingError as error:
            raise ParameterError(str(error)) from None
    if params.get("speeds") is not None:
        params["speed"] = None
    spec = MotionSpec(motion_type, params)
    problem = motion_problem(spec)
    if problem:
        raise ParameterError(problem)
    try:
        motion = make_motion(spec)
        motion.state(0.0)
    except (ValueError, ArithmeticError) as error:
        key = {"waypoints": "points", "trajectory": "file"}.get(motion_type, "motion_type")
        raise ParameterError(f"{key}: {motion_type}: {error}") from None
    return motion


class TargetSimNode(Node):
    """Publishes nav_msgs/Odometry of the target's true state on target/truth, one per sample."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__("target_sim", **kwargs)
        p = declare_parameters(self, PARAMETERS)
        self.sample_time = float(p["sample_time"])
        self.time_origin = float(p["time_origin"])
        self.max_catch_up = int(p["max_catch_up"])
        self.motion_type = p["motion_type"]
        self.motion = motion_from_parameters(p)

        self.grid: SampleGrid | None = None
        self.next_index = 0
        self.published = 0
        self.last_stamp: int | None = None
        self.skipped = 0
        self.model_errors = 0
        self.clock_backwards = 0
        self.time_resets = 0

        # Lockstep: every sample is published from the tick of its own time (no timer).
        self.lockstep = LockstepParticipant(
            self, p["lockstep"], on_tick=self._publish_due, next_deadline=self._next_sample
        )
        self.truth_pub = self.lockstep.publisher(
            Odometry, topics.TARGET_TRUTH.name, qos_profile(topics.DATA_QOS)
        )
        self.diag_pub = self.create_publisher(
            DiagnosticArray, topics.DIAGNOSTICS.name, qos_profile(topics.DIAGNOSTICS_QOS)
        )
        if not self.lockstep.enabled:
            self.timer = self.create_timer(self.sample_time / 4.0, self._on_timer)
        self.diag_timer = self.create_timer(1.0, self._publish_diagnostics)
        self._jump_handle = on_backward_time_jump(self, self._on_time_jump)
        report_matching_while_held(self, self.diag_pub)
        self.get_logger().info(
            f"{self.motion_type} target, T_s = {self.sample_time} s, "
            f"time_origin = {self.time_origin} s"
        )

    def _now_ns(self) -> int | None:
        """Node time in ns, or None while use_sim_time waits for the first /clock message."""
        now = self.get_clock().now().nanoseconds
        if now == 0 and getattr(self.get_clock(), "ros_time_is_active", False):
            return None
        return now

    def _next_sample(self) -> int | None:
        return (
            None
            if self.grid is None
            else self.grid.stamp(max(self.next_index, self.grid.first_index))
        )

    def _on_timer(self) -> None:
        now = self._now_ns()
        if now is not None:
            self._publish_due(now)

    def _publish_due(self, now: int) -> None:
        """Publish every sample due at ``now`` (ROS time) not published yet."""
        if self.grid is None:
            self.grid = SampleGrid.create(self.sample_time, self.time_origin, now)
            self.next_index = self.grid.first_index
            backlog = len(self.grid.due(self.next_index, now))
            if (
                backlog > self.max_catch_up and not self.time_resets
            ):  # after a reset: skipped, counted
                raise ParameterError(
                    f"time_origin: {self.time_origin} s leaves {backlog} samples due at ROS time "
                    f"{now / 1e9:.3f} s (more than max_catch_up = {self.max_catch_up}); on wall "
                    f"time use a negative time_origin"
                )
            self.get_logger().info(
                f"scenario time 0 at ROS time {self.grid.origin_ns / 1e9:.9f} s"
            )
        if self.last_stamp is not None and now < self.last_stamp:
            self.clock_backwards += 1
            self.get_logger().warning(
                f"ROS time went back to {now / 1e9:.3f} s, before the last sample "
                f"{self.last_stamp / 1e9:.3f} s; waiting for it to catch up",
                throttle_duration_sec=5.0,
            )
            return
        due = self.grid.due(self.next_index, now)
        if len(due) > self.max_catch_up:
            self.skipped += len(due) - self.max_catch_up
            self.get_logger().warning(
                f"time jumped: skipped {len(due) - self.max_catch_up} samples "
                f"(more than max_catch_up = {self.max_catch_up})"
            )
            due = range(due.stop - self.max_catch_up, due.stop)
        for index in due:
            self._publish_sample(index)
        if len(due):
            self.next_index = due.stop

    def _on_time_jump(self, delta_ns: int) -> None:
        if self.grid is None:
            return
        self.time_resets += 1
        self.grid, self.last_stamp = None, None
        self.get_logger().warning(
            f"ROS time jumped back by {-delta_ns / 1e9:.3f} s: target reset, publishing "
            "again from scenario time 0"
        )

    def _publish_sample(self, index: int) -> None:
        stamp = self.grid.stamp(index)
        try:
            state = self.motion.state(self.grid.scenario_time(index)).as_state_vector()
            msg = odometry(state, None, stamp, OBJECT_NAMES[TARGET_ID])
        except (ValueError, ArithmeticError, ConversionError) as error:
            self.model_errors += 1
            self.get_logger().error(
                f"no target state at {stamp / 1e9:.3f} s: {error}", throttle_duration_sec=5.0
            )
            return
        self.truth_pub.publish(msg)
        self.published += 1
        self.last_stamp = stamp

    def _publish_diagnostics(self) -> None:
        now = self.get_clock().now().nanoseconds
        values = {
            "motion_type": self.motion_type,
            "sample_time": f"{self.sample_time:g}",
            "time_origin": "unresolved"
            if self.grid is None
            else f"{self.grid.origin_ns / 1e9:.9f}",
            "published": str(self.published),
            "last_stamp": "none" if self.last_stamp is None else f"{self.last_stamp / 1e9:.9f}",
            "skipped": str(self.skipped),
            "model_errors": str(self.model_errors),
            "clock_backwards": str(self.clock_backwards),
            "time_resets": str(self.time_resets),
        }
        problems = self.skipped + self.model_errors + self.clock_backwards + self.time_resets
        self.diag_pub.publish(
            diagnostics_message(
                self.get_name(),
                DiagnosticStatus.WARN if problems else DiagnosticStatus.OK,
                f"{self.published} samples" + (f", {problems} problems" if problems else ""),
                values,
                now,
                self.get_fully_qualified_name(),
            )
        )


def main(args: list[str] | None = None) -> int:
    return run_node(TargetSimNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
