"""Reference: the per-run observer (38)-(43) as it was, on the reference trackers (Command,
ObserverStep shared)."""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Mapping

import numpy as np
from numpy.typing import ArrayLike, NDArray

from los_interfaces_py.measurement import VX, VY, X, Y
from los_observer.observer.core.config import ObserverConfig
from los_observer.observer.core.ncv import process_noise, transition_matrix
from los_observer.observer.core.observer import Command, ObserverStep
from reference.guidance import los_heading
from reference.predictor import predict_n_steps
from reference.tracker import FusionTracker


class Observer:
    """Fusion trackers for target and robot, the n-step predictor and the LOS law."""

    def __init__(self, config: ObserverConfig, with_centralised: bool = True) -> None:
        self.config = config
        self.target_tracker = FusionTracker(
            config.sensors,
            config.target_accel_std,
            config.estimation.initial_velocity_std,
            with_centralised,
            config.estimation.innovation_gate,
        )
        self.robot_tracker = FusionTracker(
            config.sensors,
            config.robot_accel_std,
            config.estimation.initial_velocity_std,
            with_centralised,
            config.estimation.innovation_gate,
        )
        dt = config.sample_time
        self._transition = transition_matrix(dt)
        self._target_noise = process_noise(dt, config.target_accel_std)
        self._issued: deque[tuple[float, float]] = deque()  # (stamp, heading) of sent commands

    def step(
        self,
        t: float,
        target_measurements: Mapping[int, ArrayLike],
        robot_measurements: Mapping[int, ArrayLike],
        command: bool = True,
    ) -> ObserverStep:
        """Fuse one sample (time t, {sensor index: [range, bearing]} per object) and command
        (unless ``command`` is False). With no measurements the filters only predict."""
        target = self.target_tracker.step(t, target_measurements)
        robot = self.robot_tracker.step(t, robot_measurements)
        issued = None
        if command and target is not None and robot is not None:
            issued = self.command(
                t, target.fused.state, target.fused.covariance, robot.fused.state
            )
        return ObserverStep(target, robot, issued)

    def predict_target(
        self, target_state: ArrayLike, target_covariance: ArrayLike
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """X_T(k+n|k), P_T(k+n|k) of the n-step Kalman predictor (40)-(41),
        n = prediction_steps."""
        return predict_n_steps(
            target_state,
            target_covariance,
            self._transition,
            self._target_noise,
            self.config.prediction_steps,
        )

    def predict_robot_position(self, t: float, robot_position: ArrayLike) -> NDArray[np.float64]:
        """The robot's position at t + n T_s by its kinematics (27)/(42) under the commands
        already sent: each heading holds from its stamp to the next one's. Before the first
        command takes effect the robot stands still."""
        position = np.asarray(robot_position, dtype=float)[:2].copy()
        horizon_end = t + self.config.prediction_steps * self.config.sample_time
        while self._issued and len(self._issued) > 1 and self._issued[1][0] <= t + 1e-9:
            self._issued.popleft()  # superseded before t: no longer moves the robot
        for i, (stamp, heading) in enumerate(self._issued):
            begin = max(stamp, t)
            end = self._issued[i + 1][0] if i + 1 < len(self._issued) else horizon_end
            duration = min(end, horizon_end) - begin
            if duration > 0.0:
                position += (
                    self.config.robot_speed
                    * duration
                    * np.array([math.cos(heading), math.sin(heading)])
                )
        return position

    def command(
        self,
        t: float,
        target_state: ArrayLike,
        target_covariance: ArrayLike,
        robot_state: ArrayLike,
    ) -> Command:
        """The law (38)-(39) on the given states at t; with the predictor on, on the states
        predicted to t + n T_s, the instant the command takes effect (42)-(43)."""
        xt, _ = self.predict_target(target_state, target_covariance)
        robot_state = np.asarray(robot_state, dtype=float)
        robot_position = self.predict_robot_position(t, robot_state[[X, Y]])
        guidance = los_heading(
            self.config.observer_position,
            robot_position,
            (xt[X], xt[Y]),
            (xt[VX], xt[VY]),
            self.config.robot_speed,
            self.config.correction_gain,
        )
        stamp = t + self.config.prediction_steps * self.config.sample_time
        self._issued.append((stamp, guidance.heading))
        xr = robot_state.copy()
        xr[[X, Y]] = robot_position
        return Command(stamp, t, guidance.heading, self.config.robot_speed, guidance, xt, xr)
