"""The observer of the paper: tracks target and robot with fused estimates and commands the
robot's heading with the LOS law, compensating a command delay of n samples with the
n-step predictor (38)-(43). The ROS observer node (one run, ``step_one``), the offline
simulator and the batched Monte Carlo (M runs, ``step``) all run this.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, Generic, TypeVar

import numpy as np
from numpy.typing import ArrayLike, NDArray

from los_interfaces_py.measurement import X, Y
from los_observer.observer.core.commander import CommandBatch, Commander
from los_observer.observer.core.config import ObserverConfig
from los_observer.observer.core.guidance import GuidanceCommand
from los_observer.observer.core.imm import robot_models, target_models
from los_observer.observer.core.track_step import TrackStep
from los_observer.observer.core.tracker import FusionTracker, measurement_arrays

Array = NDArray[np.float64]


@dataclass(frozen=True)
class Command:
    """One run's steering command: heading and signed speed, to take effect at ``stamp`` [s]."""

    stamp: float
    computed_at: float
    heading: float
    speed: float
    guidance: GuidanceCommand
    target_state: Array  # target state [x, vx, y, vy] the law used (predicted to ``stamp`` if on)
    robot_state: Array  # robot state the law used (position predicted to ``stamp`` if on)
    target_covariance: Array | None = None  # of ``target_state``: P(k+n|k) (41) with the predictor

    @classmethod
    def from_batch(cls, batch: CommandBatch, robot_state: ArrayLike, m: int = 0) -> Command:
        guidance = batch.guidance.run(m)
        xr = np.array(robot_state, dtype=float)
        xr[[X, Y]] = batch.robot_position[m]
        return cls(
            batch.stamp,
            batch.computed_at,
            guidance.heading,
            guidance.robot_speed,
            guidance,
            batch.target_state[m, :4],
            xr,
            batch.target_covariance[m, :4, :4],
        )


#: An observer step's command: ``CommandBatch`` for M runs, ``Command`` in one run's view.
C = TypeVar("C", CommandBatch, Command)


@dataclass(frozen=True)
class ObserverStep(Generic[C]):
    """One sample's tracks and command: for M runs from ``Observer.step``; ``run(m)`` is run
    m's alone (the tracks' ``TrackStep.run``, the command as a ``Command``)."""

    target: TrackStep | None
    robot: TrackStep | None
    command: C | None

    def run(self: ObserverStep[CommandBatch], m: int) -> ObserverStep[Command]:
        command = self.command
        issued = None
        if command is not None and self.robot is not None:  # a command comes with a robot step
            issued = Command.from_batch(command, self.robot.fused_state[m], m)
        return ObserverStep(
            None if self.target is None else self.target.run(m),
            None if self.robot is None else self.robot.run(m),
            issued,
        )


class Observer:
    """Fusion trackers for target and robot, the n-step predictor and the LOS law, for M
    runs (``runs``; the node runs one)."""

    def __init__(
        self, config: ObserverConfig, with_centralised: bool = True, runs: int = 1
    ) -> None:
        self.config = config
        targets, robots = target_models(config), robot_models(config)
        shared: dict[str, Any] = dict(
            with_centralised=with_centralised,
            innovation_gate=config.estimation.innovation_gate,
            track_reset_after=config.estimation.track_reset_after,
            noise_window=config.estimation.noise_window,
            noise_max_scale=config.estimation.noise_max_scale,
            converted_within=config.estimation.converted_within,
            runs=runs,
            fusion_rule=config.estimation.fusion,
            health=config.health,
        )
        self.target_tracker = FusionTracker(
            config.sensors,
            config.target_accel_std,
            config.estimation.initial_velocity_std,
            models=targets,
            **shared,
        )
        self.robot_tracker = FusionTracker(
            config.sensors,
            config.robot_accel_std,
            config.estimation.initial_velocity_std,
            models=robots,
            **shared,
        )
        self.commander = Commander(config, targets)
        self._known_input = config.estimation.robot_model == "commanded"

    def step(
        self,
        t: float,
        z_target: Array,
        z_robot: Array,
        reported_target: NDArray[np.bool_],
        reported_robot: NDArray[np.bool_],
        command: bool = True,
    ) -> ObserverStep[CommandBatch]:
        """Fuse one sample of M runs (detections (M, N, 2) per object, which sensors reported)
        and command (unless ``command`` is False). With no measurements the filters only
        predict."""
        target = self.target_tracker.step(t, z_target, reported_target)
        last = self.robot_tracker.last_time
        known = (
            self.commander.motion_between(last, t)
            if self._known_input and last is not None
            else None
        )
        robot = self.robot_tracker.step(t, z_robot, reported_robot, known)
        issued = None
        if command and target is not None and robot is not None:
            issued = self.commander.command(
                t,
                target.full_state,
                target.full_covariance,
                robot.fused_state,
                target.mode_probabilities,
            )
        return ObserverStep(target, robot, issued)

    def step_one(
        self,
        t: float,
        target_measurements: Mapping[int, ArrayLike],
        robot_measurements: Mapping[int, ArrayLike],
        command: bool = True,
    ) -> ObserverStep[Command]:
        """One run's sample, {sensor index: [range, bearing]} per object: ``step`` with M = 1."""
        n = self.target_tracker.n_sensors
        z_target, reported_target = measurement_arrays(target_measurements, n)
        z_robot, reported_robot = measurement_arrays(robot_measurements, n)
        out = self.step(t, z_target, z_robot, reported_target, reported_robot, command)
        if out.command is not None and out.robot is not None:  # a command comes with a robot step
            if not out.command.guidance.valid[0]:
                self.commander.issued.pop()
                raise ValueError(
                    "guidance inputs must be finite, with the target away from the observer"
                )
        return out.run(0)

    def keep(self, mask: NDArray[np.bool_]) -> None:
        """Drop the runs where ``mask`` is False."""
        for part in (self.target_tracker, self.robot_tracker, self.commander):
            part.keep(mask)
