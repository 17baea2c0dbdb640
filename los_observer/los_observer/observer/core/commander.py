"""The commander: from the fused estimates at t_k to the heading command, for M runs (the
node runs one). With the predictor on (n = delay steps), the target is predicted by the
n-step Kalman predictor (40)-(41) and the robot by its kinematics (27)/(42) under the
commands already sent, both to t_k + n T_s, the instant the command takes effect; then the
LOS law (12)/(26) on those states (38)-(39), (42)-(43).
"""
from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from los_interfaces_py.measurement import X, Y
from los_observer.observer.core.config import ObserverConfig
from los_observer.observer.core.guidance import GuidanceBatch, los_heading_batch
from los_observer.observer.core.ncv import process_noise, transition_matrix
from los_observer.observer.core.predictor import predict_n_steps

Array = NDArray[np.float64]
STAMP_TOLERANCE = 1e-9  # [s] a command stamped up to this after t counts as in force at t


@dataclass(frozen=True)
class CommandBatch:
    """The commands of M runs computed at ``computed_at``, to act from ``stamp``."""
    stamp: float
    computed_at: float
    guidance: GuidanceBatch
    target_state: Array     # (M, 4) the target state the law used (predicted to ``stamp``)
    target_covariance: Array
    robot_position: Array   # (M, 2) the robot position the law used (predicted to ``stamp``)


class Commander:
    """The n-step predictor, the robot predicted under the commands already sent, the law."""

    def __init__(self, config: ObserverConfig) -> None:
        self.config = config
        self.observer = np.asarray(config.observer_position, dtype=float)
        dt = config.sample_time
        self.transition, self.target_noise = transition_matrix(dt), process_noise(dt, config.target_accel_std)
        self.issued: deque[tuple[float, Array]] = deque()  # (stamp, heading per run) of sent commands

    @property
    def horizon(self) -> float:
        """n T_s [s]: how far ahead the law looks (0 without the predictor)."""
        return self.config.prediction_steps * self.config.sample_time

    def predict_target(self, state: Array, covariance: Array) -> tuple[Array, Array]:
        """X_T(k+n|k), P_T(k+n|k) (40)-(41), n = prediction_steps."""
        return predict_n_steps(state, covariance, self.transition, self.target_noise,
                               self.config.prediction_steps)

    def predict_robot_position(self, t: float, robot_position: Array) -> Array:
        """The robots' positions (M, 2) at t + n T_s by (27)/(42) under the commands already
        sent: each heading holds from its stamp to the next one's. Before the first command
        takes effect the robot stands still."""
        position = np.array(robot_position, dtype=float)
        horizon_end = t + self.horizon
        while len(self.issued) > 1 and self.issued[1][0] <= t + STAMP_TOLERANCE:
            self.issued.popleft()  # superseded before t: no longer moves the robot
        speed = self.config.robot_speed
        for i, (stamp, heading) in enumerate(self.issued):
            begin = max(stamp, t)
            end = self.issued[i + 1][0] if i + 1 < len(self.issued) else horizon_end
            duration = min(end, horizon_end) - begin
            if duration > 0.0:
                position[:, 0] += speed * duration * np.cos(heading)
                position[:, 1] += speed * duration * np.sin(heading)
        return position

    def command(self, t: float, target_state: Array, target_covariance: Array,
                robot_state: Array) -> CommandBatch:
        """The law at t on target states (M, 4) and robot states (M, 4), each predicted to
        t + n T_s; the command is remembered as sent."""
        xt, pt = self.predict_target(target_state, target_covariance)
        robot_position = self.predict_robot_position(t, np.asarray(robot_state, dtype=float)[:, [X, Y]])
        guidance = los_heading_batch(self.observer, robot_position, xt, self.config.robot_speed,
                                     self.config.correction_gain)
        stamp = t + self.horizon
        self.issued.append((stamp, guidance.heading))
        return CommandBatch(stamp, t, guidance, xt, pt, robot_position)

    def keep(self, mask: NDArray[np.bool_]) -> None:
        """Drop the runs where ``mask`` is False."""
        self.issued = deque((stamp, heading[mask]) for stamp, heading in self.issued)
