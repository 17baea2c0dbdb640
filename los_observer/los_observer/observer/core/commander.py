"""The commander: from the fused estimates at t_k to the heading command, for M runs (the
node runs one). With the predictor on (n = delay steps), the target is predicted by the
n-step Kalman predictor (40)-(41) through its motion models and the robot by its kinematics
(27)/(42) under the commands already sent, both to t_k + n T_s, the instant the command
takes effect; then the LOS law (12)/(26) on those states (38)-(39), (42)-(43).
With ``delay_compensation: adaptive`` the target's prediction is taken in part
(``prediction_weight``).
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from los_interfaces_py.measurement import X, Y
from los_observer.observer.core.config import ObserverConfig
from los_observer.observer.core.guidance import GuidanceBatch, los_heading_batch
from los_observer.observer.core.imm import KnownMotion, ModelSet, NcvModel

Array = NDArray[np.float64]
STAMP_TOLERANCE = 1e-9  # [s] a command stamped up to this after t counts as in force at t


@dataclass(frozen=True)
class CommandBatch:
    """The commands of M runs computed at ``computed_at``, to act from ``stamp``."""

    stamp: float
    computed_at: float
    guidance: GuidanceBatch
    target_state: Array  # (M, 4) the target state the law used (predicted to ``stamp``)
    target_covariance: Array
    robot_position: Array  # (M, 2) the robot position the law used (predicted to ``stamp``)


def prediction_weight(state: Array, covariance: Array, predicted: Array) -> Array:
    """The adaptive compensation's weight (...,) of the target's n-step prediction:
    w = |d|^2 / (|d|^2 + tr P_pos), d the predicted displacement over the horizon, P_pos the
    current position covariance. A target that moves much farther than its position is known
    is predicted whole (w -> 1, the paper's predictor); one that moves less than that is
    barely extrapolated, since the prediction would add its noise for little gain. A
    heuristic (a Wiener-like weight), measured against the full prediction in
    docs/evaluation.md; the robot is always predicted under the commands sent (42)."""
    d = predicted[..., [X, Y]] - state[..., [X, Y]]
    squared = np.einsum("...i,...i->...", d, d)
    spread = covariance[..., X, X] + covariance[..., Y, Y]
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.nan_to_num(squared / (squared + spread), nan=0.0)


class Commander:
    """The n-step predictor, the robot predicted under the commands already sent, the law."""

    def __init__(self, config: ObserverConfig, target_models: ModelSet | None = None) -> None:
        self.config = config
        self.observer = np.asarray(config.observer_position, dtype=float)
        self.target_models = (
            target_models
            if target_models is not None
            else ModelSet((NcvModel(config.target_accel_std),))
        )
        self.issued: deque[tuple[float, Array]] = (
            deque()
        )  # (stamp, heading per run) of sent commands

    @property
    def horizon(self) -> float:
        """n T_s [s]: how far ahead the law looks (0 without the predictor)."""
        return self.config.prediction_steps * self.config.sample_time

    def predict_target(
        self, state: Array, covariance: Array, mode_probabilities: Array | None = None
    ) -> tuple[Array, Array]:
        """X_T(k+n|k), P_T(k+n|k) (40)-(41), n = prediction_steps, through the target's motion
        models (states and covariances in the models' d dimensions)."""
        models = self.target_models
        mu = (
            np.broadcast_to(
                np.asarray(models.initial, dtype=float), state.shape[:-1] + (models.r,)
            )
            if mode_probabilities is None
            else np.asarray(mode_probabilities, dtype=float)
        )
        predicted, predicted_cov = models.predict_n(
            state, covariance, mu, self.config.sample_time, self.config.prediction_steps
        )
        adaptive = self.config.estimation.delay_compensation == "adaptive"
        if adaptive and self.config.prediction_steps > 0:
            weight = prediction_weight(state, covariance, predicted)
            predicted = state + weight[..., None] * (predicted - state)
        return predicted, predicted_cov

    def motion_between(self, t0: float, t1: float) -> KnownMotion:
        """The robots' displacement (M, 2) from t0 to t1 by (27)/(42) under the commands
        already sent (each heading holds from its stamp to the next one's; the robot stands
        still before the first takes effect) and the velocity in force at t1."""
        while len(self.issued) > 1 and self.issued[1][0] <= t0 + STAMP_TOLERANCE:
            self.issued.popleft()  # superseded before t0: no longer moves the robot
        runs = len(self.issued[0][1]) if self.issued else None
        displacement = np.zeros((runs or 1, 2))
        in_force = None  # the heading in force at t1
        speed = self.config.robot_speed
        for i, (stamp, heading) in enumerate(self.issued):
            begin = max(stamp, t0)
            end = self.issued[i + 1][0] if i + 1 < len(self.issued) else t1
            duration = min(end, t1) - begin
            if duration > 0.0:
                displacement[:, 0] += speed * duration * np.cos(heading)
                displacement[:, 1] += speed * duration * np.sin(heading)
            if stamp <= t1 + STAMP_TOLERANCE:
                in_force = heading
        velocity = (
            np.zeros((runs or 1, 2))
            if in_force is None
            else speed * np.stack([np.cos(in_force), np.sin(in_force)], axis=-1)
        )
        return KnownMotion(displacement, velocity)

    def predict_robot_position(self, t: float, robot_position: Array) -> Array:
        """The robots' positions (M, 2) at t + n T_s by (27)/(42) under the commands already
        sent (``motion_between``)."""
        return (
            np.array(robot_position, dtype=float)
            + self.motion_between(t, t + self.horizon).displacement
        )

    def command(
        self,
        t: float,
        target_state: Array,
        target_covariance: Array,
        robot_state: Array,
        target_modes: Array | None = None,
    ) -> CommandBatch:
        """The law at t on target states (M, d) and robot states (M, 4), each predicted to
        t + n T_s; the command is remembered as sent."""
        xt, pt = self.predict_target(target_state, target_covariance, target_modes)
        robot_position = self.predict_robot_position(
            t, np.asarray(robot_state, dtype=float)[:, [X, Y]]
        )
        guidance = los_heading_batch(
            self.observer, robot_position, xt, self.config.robot_speed, self.config.correction_gain
        )
        stamp = t + self.horizon
        self.issued.append((stamp, guidance.heading))
        return CommandBatch(stamp, t, guidance, xt, pt, robot_position)

    def keep(self, mask: NDArray[np.bool_]) -> None:
        """Drop the runs where ``mask`` is False."""
        self.issued = deque((stamp, heading[mask]) for stamp, heading in self.issued)
