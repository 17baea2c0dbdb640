"""observer node: local EKFs, cross-covariance, scalar-weighted fusion, n-step predictor and
the LOS law (``los_observer.observer.core.observer.Observer``) on the sensors' detections.

Its sensors are ``sensors`` (node names) and, for each name, the subtree ``<name>.position``,
``<name>.sigma_range``, ``<name>.sigma_bearing``, ``<name>.rate`` and ``<name>.seed`` that
the range_sensor node of that name reads too (``ros_params.declare_sensors``); the filters'
view of them is ``ObserverConfig.from_sensors``. Every parameter is read once and read-only.

Subscribes ``<sensor>/detections`` of every sensor; publishes ``~/target``, ``~/robot``,
``~/<sensor>/target``, ``~/target_predicted`` (nav_msgs/Odometry) and ``~/cmd``
(geometry_msgs/TwistStamped, stamped with the instant the command takes effect), and its
diagnostics on /diagnostics. See los_interfaces_py.topics for every field.

Each sensor's detections are taken only from the nodes in ``<sensor>.allowed_publishers``
(default: the sensor's node) and ``extra_allowed_publishers`` (README, "Trust"). With
``checkpoint_file`` it writes its tracks' state after every fused sample and, started again,
continues them from that file (``observer.core.resume``, ``observer.core.checkpoint``).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import TwistStamped
from nav_msgs.msg import Odometry
from rclpy.node import Node
from sensor_msgs.msg import PointCloud2

from los_interfaces_py import topics
from los_interfaces_py.allowed_publishers import AllowedPublishers
from los_interfaces_py.conversions import (
    MAP_FRAME,
    NS_PER_S,
    ROBOT_ID,
    TARGET_ID,
    ConversionError,
    command_twist,
    detections_from_cloud,
    odometry,
)
from los_interfaces_py.lockstep_participant import LOCKSTEP_PARAMETER, LockstepParticipant
from los_interfaces_py.params import ESTIMATOR_KEYS, OBSERVER_FROM_SCENARIO, scenario_row
from los_interfaces_py.ros_params import (
    SAMPLE_TIME,
    SENSORS,
    TIME_ORIGIN,
    Param,
    ParameterError,
    declare_parameters,
    declare_sensors,
    diagnostics_message,
    on_backward_time_jump,
    positive_problem,
    qos_profile,
    report_matching_while_held,
    run_node,
    scenario_parameters,
)
from los_interfaces_py.scenario import DelaySpec, EstimationSpec, health_problem
from los_interfaces_py.timebase import sample_period_ns, seconds_to_ns
from los_observer.observer.core.coasting import Coasting
from los_observer.observer.core.config import ObserverConfig
from los_observer.observer.core.counters import ObserverCounters
from los_observer.observer.core.fusion import FusionError
from los_observer.observer.core.health_book import HealthBook, HealthEvent
from los_observer.observer.core.observer import Observer
from los_observer.observer.core.resume import CheckpointResume
from los_observer.observer.core.sample_assembly import Sample, SampleAssembler, select_measurements
from los_observer.observer.core.status import (
    LastFusion,
    Level,
    noise_scale_values,
    observer_status,
    track_reset_values,
)

PARAMETERS = [
    SAMPLE_TIME,
    TIME_ORIGIN,  # negative: the first stamp seen
    # observer_position, robot_speed, the delay, the guidance gain, the tracks' process noise
    # and every estimation.* key: each from its scenario row (settings.py, scenario.py).
    *scenario_parameters(OBSERVER_FROM_SCENARIO),
    SENSORS,  # then each sensor's subtree <name>.* (ros_params.SENSOR_PARAMETERS)
    Param(
        "fusion_timeout",
        0.0,
        "fuse with the sensors at hand this long [s] after a sample's first "
        "detection; 0 = one sample time",
        min=0.0,
    ),
    Param(
        "coast_after",
        0.0,
        "with no detection of a sample this long [s] after its stamp, predict through it "
        "without updates; 0 = fusion_timeout + one sample time, at least 1 s",
        min=0.0,
    ),
    Param(
        "max_coast",
        1.0,
        "stop sending commands after coasting this long [s] without any detection; "
        "they resume with the next detections",
        min=0.0,
    ),
    Param(
        "max_range",
        1.0e6,
        "reject detections with a range above this [m]: a huge but finite range "
        "would make the EKF's state non-finite",
        min=0.0,
    ),
    Param(
        "max_future",
        5.0,
        "reject detections stamped more than this [s] ahead of the observer's clock",
        min=0.0,
    ),
    Param("diagnostics_period", 1.0, "diagnostics period [s of ROS time]", min=0.01),
    Param(
        "checkpoint_file",
        "",
        "write the tracks' state here after every fused sample, and resume from it at start "
        "(a restarted observer continues its tracks); empty: no checkpoint",
    ),
    Param(
        "checkpoint_max_age",
        10.0,
        "resume only from a checkpoint at most this far [s of sim time] before the first "
        "detection",
        check=positive_problem,
    ),
    LOCKSTEP_PARAMETER,
]


def declare_observer_parameters(node: Node) -> tuple[dict[str, Any], ObserverConfig]:
    """Declare and validate the observer's parameters (``PARAMETERS``, then each sensor's
    subtree) on ``node``: their values, and the filters' configuration built from them by
    ``ObserverConfig.from_sensors``. Raises ParameterError naming the parameter."""
    p = declare_parameters(node, PARAMETERS)
    specs = declare_sensors(node, p["sensors"], p["sample_time"])
    spec = {path: scenario_row(path).from_ros(p[name]) for name, path in OBSERVER_FROM_SCENARIO}
    estimation = EstimationSpec(**{key: spec[f"estimation.{key}"] for key in ESTIMATOR_KEYS})
    problem = health_problem(estimation)
    if problem:
        raise ParameterError(problem)
    config = ObserverConfig.from_sensors(
        specs,
        estimation,
        observer_position=spec["observer.position"],
        robot_speed=spec["robot.speed"],
        sample_time=p["sample_time"],
        delay=DelaySpec(spec["delay.steps"], spec["delay.predictor"]),
        correction_gain=spec["guidance.correction_gain"],
        target_accel_std=spec["target.process_noise_std"],
        robot_accel_std=spec["robot.process_noise_std"],
    )
    return p, config


def _track_resets(observer: Observer, names: list[str]) -> dict[str, Any]:
    """The diagnostics of the tracks lost and started again (``status.track_reset_values``)
    and of their process noise's scale (``status.noise_scale_values``)."""
    target, robot = observer.target_tracker, observer.robot_tracker
    return track_reset_values(names, target.track_resets[0], robot.track_resets[0]) | (
        noise_scale_values(target.filters.noise_scale[0], robot.filters.noise_scale[0])
    )


class ObserverNode(Node):
    """Thin wrapper: detections -> SampleAssembler -> Observer.step -> estimates and commands.
    What it counts, the sensors' health, the checkpoint resume and the diagnostics status are
    core objects (``ObserverCounters``, ``HealthBook``, ``CheckpointResume``,
    ``observer_status``); the node converts messages and logs what they return."""

    LEVELS = {Level.OK: DiagnosticStatus.OK, Level.WARN: DiagnosticStatus.WARN}

    def __init__(self, **kwargs: Any) -> None:
        super().__init__("observer", **kwargs)
        p, self.config = declare_observer_parameters(self)
        self.names = list(p["sensors"])
        # <sensor>.allowed_publishers: detections only from that sensor's node by default.
        self.allowed = AllowedPublishers(
            self,
            {name: [topics.allowed_publisher(topics.DETECTIONS, name)] for name in self.names},
        )
        self._make_core(p)
        self._make_publishers(p["lockstep"])
        self._make_subscriptions()
        self._make_timers(p["sample_time"], p["diagnostics_period"])
        self.get_logger().info(
            f"observer: {len(self.names)} sensors {self.names}, n = {p['delay_steps']}, "
            f"predictor {'on' if p['predictor'] else 'off'}, k = {p['correction_gain']}"
        )

    def _make_core(self, p: dict[str, Any]) -> None:
        """The filters, the sample grouping, coasting, counters, health and checkpoint."""
        ts = p["sample_time"]
        periods = [s.period_steps for s in self.config.sensors]
        self.sample_time_ns = sample_period_ns(ts)
        origin = p["time_origin"]
        timeout = p["fusion_timeout"] or ts
        origin_ns = None if origin < 0 else seconds_to_ns(origin)
        timeout_ns = seconds_to_ns(timeout)
        # New filters and sample grouping, at start and at every reset.
        self._new_observer = lambda: Observer(self.config, with_centralised=False)
        self._new_assembler = lambda: SampleAssembler(
            periods, self.sample_time_ns, origin_ns, timeout_ns
        )
        self.observer, self.assembler = self._new_observer(), self._new_assembler()
        self.counters = ObserverCounters()
        # By default at least 1 s: a loaded machine can hold detections back for a few
        # samples at a high clock rate, and a short wait would predict through samples whose
        # detections are coming.
        self.coast_after_ns = seconds_to_ns(p["coast_after"] or max(timeout + ts, 1.0))
        self.coasting = Coasting(seconds_to_ns(p["max_coast"]))
        self.max_future_ns = seconds_to_ns(p["max_future"])
        self.max_range = float(p["max_range"])
        path = Path(p["checkpoint_file"]) if p["checkpoint_file"] else None
        self.resume = CheckpointResume(path, seconds_to_ns(p["checkpoint_max_age"]))
        refused = self.resume.read()
        if refused:
            self.get_logger().warning(refused)
        self.last = LastFusion(self.names)
        # Who is in each track's fusion, counted here so that the counts survive a reset.
        self.health = HealthBook(self.names, self.config.health)

    def _make_publishers(self, lockstep: bool) -> None:
        qos = qos_profile(topics.DATA_QOS)
        # Lockstep: message-driven; the fusion timeouts and coasting are checked on each tick.
        self.lockstep = LockstepParticipant(self, lockstep, on_tick=self.release_due)
        pub = self.lockstep.publisher
        self.pub_target = pub(Odometry, "~/target", qos)
        self.pub_robot = pub(Odometry, "~/robot", qos)
        self.pub_predicted = pub(Odometry, "~/target_predicted", qos)
        self.pub_local = [pub(Odometry, f"~/{name}/target", qos) for name in self.names]
        self.pub_cmd = pub(TwistStamped, "~/cmd", qos)
        self.pub_diag = self.create_publisher(
            DiagnosticArray, topics.DIAGNOSTICS.name, qos_profile(topics.DIAGNOSTICS_QOS)
        )

    def _make_subscriptions(self) -> None:
        for i, name in enumerate(self.names):
            self.lockstep.subscription(
                PointCloud2,
                f"{name}/detections",
                lambda msg, i=i: self.on_detections(i, msg),
                qos_profile(topics.FRESH_READER_QOS),
                gate=self.allowed.gate(name),
            )

    def _make_timers(self, sample_time: float, diagnostics_period: float) -> None:
        if not self.lockstep.enabled:
            self.create_timer(sample_time / 4.0, self.on_timer)
        # A backward jump of ROS time (sim clock restarted, a bag looping) resets at once, before
        # the next detections of the new timeline are taken for late ones.
        self._jump_handle = on_backward_time_jump(self, self._on_time_jump)
        report_matching_while_held(self, self.pub_diag)
        self.create_timer(diagnostics_period, self.publish_diagnostics)

    def now_ns(self) -> int:
        return self.lockstep.now_ns()

    def on_detections(self, sensor: int, msg: PointCloud2) -> None:
        name = self.names[sensor]
        try:
            stamp, _, detections = detections_from_cloud(msg)
        except ConversionError as error:
            self.counters.rejected_detections += 1
            self.get_logger().warning(f"rejected detections from {name}: {error}")
            return
        if stamp > self.now_ns() + self.max_future_ns:
            self.counters.future_detections += 1
            self.get_logger().warning(
                f"rejected detections from {name} stamped "
                f"{(stamp - self.now_ns()) / NS_PER_S:.3f} s ahead of the clock",
                throttle_duration_sec=5.0,
            )
            return
        if msg.header.frame_id != MAP_FRAME:
            self.counters.wrong_frame_detections += 1
            self.get_logger().warning(
                f"rejected detections from {name} in frame "
                f"{msg.header.frame_id!r}, expected {MAP_FRAME!r}",
                throttle_duration_sec=5.0,
            )
            return
        objects, left_out = select_measurements(detections, (TARGET_ID, ROBOT_ID), self.max_range)
        for d in left_out:
            if self.counters.left_out(d.reason):  # never reaches a filter
                self.get_logger().warning(
                    f"rejected a detection from {name}: {d.reason} "
                    f"(range {d.range!r}, bearing {d.bearing!r})",
                    throttle_duration_sec=5.0,
                )
        self._resume(stamp)
        for sample in self.assembler.add(sensor, stamp, objects, self.now_ns()):
            self.fuse(sample)

    def _resume(self, first_stamp: int) -> None:
        """At the first detection: continue the checkpoint's tracks, or say why not."""
        outcome = self.resume.start(
            self.observer, self.config, first_stamp, self.assembler.origin_ns
        )
        if outcome is None:
            return
        if outcome.discard_observer:
            self.observer = self._new_observer()
        if not outcome.resumed:
            self.get_logger().warning(outcome.message)
            return
        self.assembler.origin_ns = outcome.origin_ns
        self.assembler.last_released_ns = outcome.stamp_ns
        self.get_logger().info(outcome.message)

    def _on_time_jump(self, delta_ns: int) -> None:
        if self.assembler.last_released_ns is not None:
            self.reset(f"ROS time jumped back by {-delta_ns / NS_PER_S:.3f} s")

    def on_timer(self) -> None:
        self.release_due(self.now_ns())

    def release_due(self, now: int) -> None:
        """Fuse the samples whose fusion timeout passed; coast through silent ones."""
        for sample in self.assembler.release(now):
            self.fuse(sample)
        for stamp in self.assembler.silent_stamps(now, self.coast_after_ns):
            self.coast(stamp)

    def reset(self, why: str, counter: str | None = "time_resets") -> None:
        """Start over: new filters, new sample grouping (a restarted sim clock, a looping bag, an
        estimate gone non-finite); ``counter`` (a field of ``ObserverCounters``) counts it."""
        self.observer, self.assembler = self._new_observer(), self._new_assembler()
        self.coasting = Coasting(self.coasting.max_coast_ns)
        self.health.reset()
        if counter:
            setattr(self.counters, counter, getattr(self.counters, counter) + 1)
        self.get_logger().warning(
            f"{why}: observer reset, tracks start again from the next detections"
        )

    def coast(self, stamp: int) -> None:
        """A sample no sensor reported: predict without updates; commands stop after max_coast."""
        started, allow = self.coasting.silent_sample(stamp)
        if started:
            self.get_logger().warning(
                f"no detections since t = {(stamp - self.assembler.origin_ns) / NS_PER_S:.3f} "
                "s: predicting without updates"
            )
        self.counters.coasted_samples += 1
        if not allow:
            self.counters.commands_withheld += 1
        self.fuse(Sample(stamp, stamp, frozenset()), allow_command=allow)

    def fuse(self, sample: Sample, allow_command: bool = True) -> None:
        origin = self.assembler.origin_ns
        t = (sample.stamp_ns - origin) / NS_PER_S
        lasted = self.coasting.detections(sample.stamp_ns) if sample.reports else None
        if lasted is not None:
            self.get_logger().info(
                f"t = {t:.3f} s: detections again after {lasted / NS_PER_S:.3f} s"
            )
        if sample.missing and sample.reports:
            self.counters.fused_with_missing_sensor += 1
            self.last.missing = [self.names[i] for i in sample.missing]
            self.get_logger().warning(
                f"t = {t:.3f} s fused without {self.last.missing}", throttle_duration_sec=1.0
            )
        elif sample.reports:
            self.last.missing = []
        try:
            step = self.observer.step_one(
                t,
                sample.measurements(TARGET_ID),
                sample.measurements(ROBOT_ID),
                command=allow_command,
            )
        except (FusionError, ValueError) as error:
            self.counters.rejected_detections += 1
            self.get_logger().error(f"t = {t:.3f} s: step rejected: {error}")
            return
        self.counters.samples_fused += 1
        self.log_health(self.health.note(t, self.monitors()))
        try:
            self.publish_step(step, sample.stamp_ns, origin)
        except ConversionError as error:  # a non-finite estimate or a stamp out of range
            self.reset(f"t = {t:.3f} s: estimate not publishable ({error})", "output_errors")
            return
        self._write_checkpoint(sample.stamp_ns)

    def _write_checkpoint(self, stamp: int) -> None:
        error = self.resume.write(self.observer, self.assembler.origin_ns, stamp)
        if error:
            self.counters.checkpoint_errors += 1
            self.get_logger().error(error, throttle_duration_sec=5.0)

    def monitors(self) -> list[tuple[str, Any]]:
        """(track, its health monitor or None) of the two tracks."""
        return [
            ("target", self.observer.target_tracker.health),
            ("robot", self.observer.robot_tracker.health),
        ]

    def log_health(self, events: list[HealthEvent]) -> None:
        """Each sensor a track's health monitor left out (a warning) or took back."""
        for event in events:
            if event.left_out:
                self.get_logger().warning(event.text)
            else:
                self.get_logger().info(event.text)

    def publish_step(self, step, stamp: int, origin: int) -> None:
        """The command of one fused sample first (what the robot waits for), then its
        prediction and the estimates."""
        command = step.command
        if command is not None:
            effect_ns = origin + int(round(command.stamp * NS_PER_S))
            self.pub_cmd.publish(command_twist(effect_ns, command.heading, command.speed))
            self.counters.commands_sent += 1
            self.counters.law_saturated += int(command.guidance.saturated)
            self.pub_predicted.publish(
                odometry(command.target_state, command.target_covariance, effect_ns, "target")
            )
        if step.target is not None:
            self.publish_target(step.target, stamp)
        if step.robot is not None:
            self.pub_robot.publish(
                odometry(step.robot.fused.state, step.robot.fused.covariance, stamp, "robot")
            )

    def publish_target(self, est, stamp: int) -> None:
        """The fused and the local target estimates; the weights and traces for diagnostics."""
        self.pub_target.publish(odometry(est.fused.state, est.fused.covariance, stamp, "target"))
        for i, publisher in enumerate(self.pub_local):
            if np.all(np.isfinite(est.local_states[i])):
                publisher.publish(
                    odometry(est.local_states[i], est.local_covariances[i], stamp, "target")
                )
        self.last.target(est.fused.weights, est.local_covariances, est.fused.covariance)
        self.counters.fusion_fallbacks = int(self.observer.target_tracker.fusion_failures[0])

    def publish_diagnostics(self) -> None:
        now = self.now_ns()
        status = observer_status(
            counters=self.counters,
            last=self.last,
            gated=int(
                self.observer.target_tracker.gated[0] + self.observer.robot_tracker.gated[0]
            ),
            assembler=self.assembler,
            allowed=self.allowed.values(),
            resume=self.resume.state,
            health=self.health.report(self.monitors()),
            coasting=self.coasting,
            now_ns=now,
            resets=_track_resets(self.observer, self.names),
        )
        self.pub_diag.publish(
            diagnostics_message(
                self.get_name(),
                self.LEVELS[status.level],
                status.message,
                status.values,
                now,
                self.get_fully_qualified_name(),
            )
        )


def main(args: list[str] | None = None) -> int:
    return run_node(ObserverNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
