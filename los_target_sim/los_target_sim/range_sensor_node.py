"""``range_sensor``: a noisy range-bearing sensor at a fixed position. Run one per sensor
(``--ros-args -r __node:=sensor_1``); detections go to its private ``~/detections``.

The sensor is the parameter subtree named by the node's name, the one the observer reads for
that sensor (``ros_params.SENSOR_PARAMETERS``): the node ``sensor_1`` reads
``sensor_1.position``, ``sensor_1.sigma_range``, ``sensor_1.sigma_bearing``, ``sensor_1.rate``
and ``sensor_1.seed``; started bare it is ``range_sensor`` and reads ``range_sensor.*``. How
it pairs truths and injects faults (``robot_wait``, ``silent_intervals``, ``corrupt_intervals``
and ``corruption``, ...) are the node's own parameters, not the sensor's. A corruption
(``core.corruption.Corruptor``, the offline simulator's too) replaces the detections of the
stamps in its intervals by plausible wrong values after the clean draws are made.

It subscribes target/truth and robot/truth (only from ``target_truth.allowed_publishers`` and
``robot_truth.allowed_publishers``: target_sim and robot_sim by default; README, "Trust") and
reports at the grid stamps whose scenario step
is a multiple of period_steps = 1 / (rate T_s). For each such stamp it waits for both truths
of exactly that stamp (``core.sampling.TruthPairer``) and draws, in stamp order, the target's
measurement first and then the robot's from one seeded ``RangeBearingSensor``: the offline
simulator's order, so equal seeds give equal detections. When the robot truth of a stamp has
not come once the truths have moved robot_wait (s of ROS time, on the truth stamps) past it,
it publishes the target alone (counted); the robot's draw is still made and discarded, so
later draws stay aligned with the offline simulator. Waits are measured on the truth stamps,
not on this node's clock: under load /clock runs ahead of the queued truths, and a clock-based
wait would give up on robot truths that are merely queued. Malformed, off-grid, late,
duplicate and future (more than pair_horizon ahead of the node clock) truths are rejected,
logged and counted. When ROS time jumps back (a sim clock restarted, a bag looping) the node
starts over: buffered truths are dropped (``flushed``), the noise generator is seeded again (a
restarted run draws what the first one drew) and the grid is resolved again (``time_resets``).
"""

from __future__ import annotations

from collections import Counter
from typing import Any

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from nav_msgs.msg import Odometry
from rclpy.node import Node
from sensor_msgs.msg import PointCloud2

from los_interfaces_py import topics
from los_interfaces_py.allowed_publishers import AllowedPublishers
from los_interfaces_py.conversions import (
    MAP_FRAME,
    ROBOT_ID,
    TARGET_ID,
    ConversionError,
    Detection,
    detections_cloud,
    state_from_odometry,
)
from los_interfaces_py.lockstep_participant import LOCKSTEP_PARAMETER, LockstepParticipant
from los_interfaces_py.measurement import X, Y
from los_interfaces_py.ros_params import (
    GRID_PARAMETERS,
    Param,
    ParameterError,
    declare_parameters,
    declare_sensor,
    diagnostics_message,
    on_backward_time_jump,
    qos_profile,
    report_matching_while_held,
    run_node,
)
from los_interfaces_py.scenario import SensorSpec
from los_interfaces_py.timebase import SampleGrid, period_steps, seconds_to_ns
from los_target_sim.core.corruption import (
    CORRUPTION_KINDS,
    CorruptionError,
    CorruptionSpec,
    Corruptor,
)
from los_target_sim.core.sampling import ROBOT, TARGET, TruthPairer
from los_target_sim.core.sensor import RangeBearingSensor, is_silent, sensor_seed, silent_intervals

REJECTIONS = ("malformed", "wrong_frame", "off_grid", "future", "late", "duplicate")


def _intervals_problem(value: list[float]) -> str | None:
    try:
        silent_intervals(value)
    except ValueError as error:
        return str(error)
    return None


def _offset_problem(value: list[float]) -> str | None:
    return None if len(value) == 2 else f"must be [dr, db], two numbers, got {value!r}"


PARAMETERS = (
    *GRID_PARAMETERS,
    Param(
        "run_seed",
        -1,
        "Monte Carlo run seed: >= 0 draws from the seed sequence [run_seed, seed], as the "
        "offline simulator does; -1: none",
        min=-1,
    ),
    Param(
        "robot_wait",
        0.0,
        "how far [s of ROS time, on the truth stamps] the truths may move past a stamp "
        "before its target is reported alone (0: 2 sample_time)",
        min=0.0,
    ),
    Param(
        "target_only",
        True,
        "report the target alone when the robot truth does not come within robot_wait "
        "(false: drop the stamp, counted as unmatched)",
    ),
    Param(
        "silent_intervals",
        [],
        "fault injection: scenario-time intervals [start0, end0, start1, end1, ...] "
        "[s], each [start, end), in which the sensor publishes nothing (its draws are still made, "
        "counted as silenced); empty: never silent",
        array_of=float,
        check=_intervals_problem,
    ),
    Param(
        "corrupt_intervals",
        [],
        "fault injection: scenario-time intervals [start0, end0, ...] "
        "[s], each [start, end), in which the sensor's detections are replaced by plausible "
        "wrong values of kind corruption (its clean draws are still made, counted as "
        "corrupted); empty: never",
        array_of=float,
        check=_intervals_problem,
    ),
    Param(
        "corruption",
        "random",
        "what corrupt_intervals publish: offset (corrupt_offset added "
        "to [range, bearing]), random (range uniform in [0, corrupt_max_range), any bearing) or "
        "stale (the clean detections of corrupt_stale_delay before)",
        choices=CORRUPTION_KINDS,
    ),
    Param(
        "corrupt_offset",
        [10.0, 0.05],
        "corruption offset: [dr [m], db [rad]] added to each detection",
        check=_offset_problem,
    ),
    Param("corrupt_max_range", 500.0, "corruption random: the ranges' upper limit [m]", min=1e-9),
    Param(
        "corrupt_stale_delay",
        5.0,
        "corruption stale: how old the replayed detections are [s]",
        min=1e-9,
    ),
    Param(
        "corrupt_seed",
        0,
        "corruption random: the draws' own seed (with the sensor's seed and run_seed)",
        min=0,
    ),
    Param(
        "pair_horizon",
        0.0,
        "an unpaired truth this much [s of ROS time] older than the newest truth is "
        "dropped, and a truth this much ahead of the node clock is rejected (0: the larger of 10 "
        "sample_time and 2 robot_wait); must exceed robot_wait",
        min=0.0,
    ),
    LOCKSTEP_PARAMETER,
)


class RangeSensorNode(Node):
    """Publishes sensor_msgs/PointCloud2 detections (target, then robot) on ~/detections."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__("range_sensor", **kwargs)
        p = declare_parameters(self, PARAMETERS)
        self.sample_time = float(p["sample_time"])
        self.time_origin = float(p["time_origin"])
        spec = declare_sensor(self, self.get_name(), self.sample_time)
        self.period_steps = period_steps(spec.rate, self.sample_time)
        self.pairer = self._make_pairer(p)
        run_seed = None if p["run_seed"] < 0 else int(p["run_seed"])
        self._make_models(p, spec, run_seed)
        self._make_counters()
        self._make_publishers(p["lockstep"])
        self._make_subscriptions()
        self._make_timers()
        self.get_logger().info(
            f"sensor at {list(spec.position)}, sigma {spec.sigma_range} m / "
            f"{spec.sigma_bearing} rad, every {self.period_steps} sample(s) "
            f"of {self.sample_time} s, seed {spec.seed}"
            + ("" if run_seed is None else f" (run seed {run_seed})")
            + f", detections on {self.detections_pub.topic_name}"
            + (
                f"; silent (fault injection) in {self.silent} s of scenario time"
                if self.silent
                else ""
            )
            + self._corruption_note(p)
        )

    def _make_pairer(self, p: dict) -> TruthPairer:
        """The truth pairing (robot_wait, pair_horizon); raises ParameterError."""
        robot_wait = float(p["robot_wait"]) or 2.0 * self.sample_time
        horizon = float(p["pair_horizon"]) or max(10.0 * self.sample_time, 2.0 * robot_wait)
        if horizon <= robot_wait:
            raise ParameterError(
                f"pair_horizon: must exceed robot_wait = {robot_wait!r} s, got {horizon!r}"
            )
        self.horizon_ns = seconds_to_ns(horizon)
        return TruthPairer(
            horizon_ns=self.horizon_ns,
            robot_wait_ns=seconds_to_ns(robot_wait) if p["target_only"] else None,
        )

    def _make_models(self, p: dict, spec: SensorSpec, run_seed: int | None) -> None:
        """The sensor model, its faults (silent, corrupted) and the sample grid."""
        self._make_sensor = lambda: RangeBearingSensor.from_spec(spec, self.period_steps, run_seed)
        self.sensor = self._make_sensor()
        self.silent = silent_intervals(p["silent_intervals"])
        self._make_corruptor = self._corruptor_factory(p, spec.seed, run_seed)
        self.corruptor = self._make_corruptor()
        self.grid: SampleGrid | None = None
        if self.time_origin >= 0.0:
            self.grid = SampleGrid.create(self.sample_time, self.time_origin, 0)

    def _make_counters(self) -> None:
        self.silenced = 0
        self.corrupted = 0  # reports corrupted before the last time reset
        self.rejected: Counter = Counter()
        self.before_origin = 0
        self.published = 0
        self.last_stamp: int | None = None
        self.time_resets = 0
        self._reported_problems = 0

    def _make_publishers(self, lockstep: bool) -> None:
        qos = qos_profile(topics.DATA_QOS)
        # Lockstep: message-driven (no deadline of its own); a silent one still takes and
        # reports, so its steps are done like any other's.
        self.lockstep = LockstepParticipant(self, lockstep)
        self.detections_pub = self.lockstep.publisher(PointCloud2, "~/detections", qos)
        self.diag_pub = self.create_publisher(
            DiagnosticArray, topics.DIAGNOSTICS.name, qos_profile(topics.DIAGNOSTICS_QOS)
        )

    def _make_subscriptions(self) -> None:
        fresh = qos_profile(topics.FRESH_READER_QOS)
        # target_truth / robot_truth.allowed_publishers: the two simulators by default.
        self.allowed = AllowedPublishers(
            self,
            {
                "target_truth": [topics.allowed_publisher(topics.TARGET_TRUTH)],
                "robot_truth": [topics.allowed_publisher(topics.ROBOT_TRUTH)],
            },
        )
        self.lockstep.subscription(
            Odometry,
            topics.TARGET_TRUTH.name,
            lambda m: self._on_truth(TARGET, m),
            fresh,
            gate=self.allowed.gate("target_truth"),
        )
        self.lockstep.subscription(
            Odometry,
            topics.ROBOT_TRUTH.name,
            lambda m: self._on_truth(ROBOT, m),
            fresh,
            gate=self.allowed.gate("robot_truth"),
        )

    def _make_timers(self) -> None:
        self.diag_timer = self.create_timer(1.0, self._publish_diagnostics)
        self._jump_handle = on_backward_time_jump(self, self._on_time_jump)
        report_matching_while_held(self, self.diag_pub)

    def _corruption_note(self, p: dict) -> str:
        if self.corruptor is None:
            return ""
        return (
            f"; corrupted ({p['corruption']}, fault injection) in "
            f"{silent_intervals(p['corrupt_intervals'])} s of scenario time"
        )

    def _corruptor_factory(self, p: dict, seed: int, run_seed: int | None):
        """A function making this sensor's Corruptor (None without corrupt_intervals); raises
        ParameterError naming the parameter."""
        intervals = silent_intervals(p["corrupt_intervals"])
        if not intervals:
            return lambda: None
        try:
            spec = CorruptionSpec(
                tuple(intervals),
                p["corruption"],
                tuple(p["corrupt_offset"]),
                p["corrupt_max_range"],
                p["corrupt_stale_delay"],
                p["corrupt_seed"],
            )
        except CorruptionError as error:
            raise ParameterError(str(error)) from None
        return lambda: Corruptor(spec, self.sample_time, [sensor_seed(seed, run_seed)])

    # ------------------------------------------------------------------ time
    def _now_ns(self) -> int:
        return self.lockstep.now_ns()

    def _clock_started(self, now: int) -> bool:
        if self.lockstep.enabled:
            return self.lockstep.done_ns is not None
        return now != 0 or not getattr(self.get_clock(), "ros_time_is_active", False)

    def _ensure_grid(self, now: int) -> SampleGrid | None:
        """The grid; with a negative time_origin it is fixed at the first valid node time."""
        if self.grid is None and self._clock_started(now):
            self.grid = SampleGrid.create(self.sample_time, self.time_origin, now)
            self.get_logger().info(
                f"scenario time 0 at ROS time {self.grid.origin_ns / 1e9:.9f} s"
            )
        return self.grid

    def _on_time_jump(self, delta_ns: int) -> None:
        if self.pairer.newest is None and self.last_stamp is None:
            return  # nothing seen yet: nothing to reset
        self.time_resets += 1
        flushed = self.pairer.restart()
        self.sensor = self._make_sensor()
        if self.corruptor is not None:
            self.corrupted += self.corruptor.corrupted
            self.corruptor = self._make_corruptor()
        self.last_stamp = None
        if self.time_origin < 0.0:
            self.grid = None
        self.get_logger().warning(
            f"ROS time jumped back by {-delta_ns / 1e9:.3f} s: sensor reset ({flushed} "
            "buffered stamps dropped, noise seeded again)"
        )

    # ------------------------------------------------------------------ input
    def _reject(self, reason: str, source: str, detail: str) -> None:
        self.rejected[reason] += 1
        self.get_logger().warning(
            f"rejected {source} truth ({reason}): {detail}", throttle_duration_sec=5.0
        )

    def _on_truth(self, source: str, msg: Odometry) -> None:
        now = self._now_ns()
        try:
            stamp, state, _ = state_from_odometry(msg)
        except ConversionError as error:
            self._reject("malformed", source, str(error))
            return
        if msg.header.frame_id != MAP_FRAME:
            self._reject(
                "wrong_frame", source, f"frame_id {msg.header.frame_id!r}, expected {MAP_FRAME!r}"
            )
            return
        grid = self._ensure_grid(now)
        if grid is None:
            self.before_origin += 1  # negative time_origin and no /clock yet
            return
        index = grid.index(stamp)
        if index is None:
            self._reject(
                "off_grid", source, f"stamp {stamp} ns is not a multiple of {grid.sample_ns} ns"
            )
            return
        if grid.scenario_step(index) < 0:
            self.before_origin += 1
            return
        if not grid.reports(index, self.period_steps):
            return
        if self._clock_started(now) and stamp - now > self.horizon_ns:
            self._reject(
                "future",
                source,
                f"stamp {stamp / 1e9:.9f} s is more than pair_horizon ahead of "
                f"the node clock {now / 1e9:.9f} s",
            )
            return
        reason = self.pairer.add(source, stamp, state[[X, Y]])
        if reason is not None:
            self._reject(reason, source, f"stamp {stamp / 1e9:.9f} s")
            return
        self._release()

    # ------------------------------------------------------------------ output
    def _release(self) -> None:
        for pair in self.pairer.pop_ready():
            target = self.sensor.measure(pair.target)
            # The robot's draw is made even without its truth, so the stream stays aligned.
            robot = self.sensor.measure(
                pair.robot if pair.robot is not None else self.sensor.position + [1.0, 0.0]
            )
            if self.corruptor is not None:  # an injected fault: plausible wrong values
                step = self.grid.scenario_step(self.grid.index(pair.stamp_ns))
                target, robot = self.corruptor.apply(step, np.array([[target, robot]]))[0]
            detections = [Detection(TARGET_ID, float(target[0]), float(target[1]))]
            if pair.robot is not None:
                detections.append(Detection(ROBOT_ID, float(robot[0]), float(robot[1])))
            if self.silent and is_silent(self.silent, (pair.stamp_ns - self.grid.origin_ns) / 1e9):
                self.silenced += 1  # an injected outage: drawn, not sent
                continue
            self.detections_pub.publish(
                detections_cloud(pair.stamp_ns, self.sensor.position, detections)
            )
            self.published += 1
            self.last_stamp = pair.stamp_ns

    def _publish_diagnostics(self) -> None:
        now = self._now_ns()
        pairing = self.pairer.summary()
        rejected = {
            reason: self.rejected[reason] for reason in REJECTIONS
        }  # late/duplicate: the pairer's verdicts
        values = {
            "published": str(self.published),
            "period_steps": str(self.period_steps),
            "last_stamp": "none" if self.last_stamp is None else f"{self.last_stamp / 1e9:.9f}",
            "time_origin": "unresolved"
            if self.grid is None
            else f"{self.grid.origin_ns / 1e9:.9f}",
            "paired": str(pairing["paired"]),
            "target_only": str(pairing["target_only"]),
            "unmatched_target": str(pairing["unmatched_target"]),
            "unmatched_robot": str(pairing["unmatched_robot"]),
            "pending": str(pairing["pending"]),
            "overflow": str(pairing["overflow"]),
            "flushed": str(pairing["flushed"]),
            "time_resets": str(self.time_resets),
            "silenced": str(self.silenced),
            "corrupted": str(self.corrupted + (self.corruptor.corrupted if self.corruptor else 0)),
            "before_origin": str(self.before_origin),
            **{f"rejected_{reason}": str(count) for reason, count in rejected.items()},
            **{k: str(v) for k, v in self.allowed.values().items()},
        }
        problems = (
            sum(rejected.values())
            + pairing["target_only"]
            + pairing["unmatched_target"]
            + pairing["unmatched_robot"]
            + pairing["overflow"]
            + self.time_resets
        )
        new_problems, self._reported_problems = problems - self._reported_problems, problems
        self.diag_pub.publish(
            diagnostics_message(
                self.get_name(),
                DiagnosticStatus.WARN if new_problems else DiagnosticStatus.OK,
                f"{self.published} detections"
                + (f", {new_problems} new problems" if new_problems else ""),
                values,
                now,
                self.get_fully_qualified_name(),
            )
        )


def main(args: list[str] | None = None) -> int:
    return run_node(RangeSensorNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
