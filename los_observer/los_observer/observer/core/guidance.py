"""Line-of-sight (three-point) guidance law, paper equations (3)-(6), (12), (26).

The law keeps the robot on the line observer-target by matching LOS rates,
sigma_R' = sigma_T' (3). With the optional correction gain k it also steers back onto the
line: sigma_R' = sigma_T' + k (sigma_T - sigma_R). From r_R sigma_R' = v_R sin(theta_R - sigma_R)
and r_T sigma_T' = v_T sin(theta_T - sigma_T):

    sin(theta_R - sigma_R) = r_R / v_R * (v_T sin(theta_T - sigma_T) / r_T + k (sigma_T - sigma_R))

which on the LOS (sigma_R = sigma_T = sigma) with k = 0 is the paper's (6). The branch
    theta_R = sigma_R + asin(a)        for v_R > 0   (12)
    theta_R = sigma_R + pi - asin(a)   for v_R < 0   (26)
makes the robot's radial speed v_R cos(theta_R - sigma_R) positive: it moves outward toward
the target. |a| > 1 breaks Assumption 3.1 (the robot cannot keep up); a is then clipped to
[-1, 1] and the command is flagged ``saturated``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from los_interfaces_py.measurement import VX, VY, X, Y, wrap_angle

#: Below this observer-robot distance [m] the robot counts as at the observer (example 6.2b):
#: its own LOS angle is undefined and the target's is used.
AT_OBSERVER_RADIUS = 1e-6

Array = NDArray[np.float64]


@dataclass(frozen=True)
class GuidanceCommand:
    heading: float  # theta_R [rad], in (-pi, pi]
    robot_speed: float  # v_R [m/s], signed
    sigma_target: float  # LOS angle of the target from the observer [rad]
    sigma_robot: float  # LOS angle of the robot [rad] (= sigma_target at the observer)
    range_target: float  # r_T [m]
    range_robot: float  # r_R [m]
    target_speed: float  # v_T [m/s]
    target_heading: float  # theta_T [rad]
    sin_argument: float  # a before clipping
    saturated: bool  # |a| > 1: Assumption 3.1 violated, a was clipped


@dataclass(frozen=True)
class GuidanceBatch:
    """The law's output for M runs: every field of ``GuidanceCommand`` as an (M,) array."""

    heading: Array
    robot_speed: float
    sigma_target: Array
    sigma_robot: Array
    range_target: Array
    range_robot: Array
    target_speed: Array
    target_heading: Array
    sin_argument: Array
    saturated: NDArray[np.bool_]
    valid: NDArray[np.bool_]  # finite inputs and the target away from the observer

    def run(self, m: int) -> GuidanceCommand:
        return GuidanceCommand(
            float(self.heading[m]),
            self.robot_speed,
            float(self.sigma_target[m]),
            float(self.sigma_robot[m]),
            float(self.range_target[m]),
            float(self.range_robot[m]),
            float(self.target_speed[m]),
            float(self.target_heading[m]),
            float(self.sin_argument[m]),
            bool(self.saturated[m]),
        )


def los_heading_batch(
    observer: ArrayLike,
    robot_positions: ArrayLike,
    target_states: ArrayLike,
    robot_speed: float,
    correction_gain: float = 0.0,
) -> GuidanceBatch:
    """The LOS law for M runs: robot positions (M, 2), target states (M, 4) = [x, vx, y, vy]."""
    if robot_speed == 0.0 or not math.isfinite(robot_speed):
        raise ValueError(f"robot speed must be finite and non-zero, got {robot_speed!r}")
    observer = np.asarray(observer, dtype=float)[:2]
    robot = np.asarray(robot_positions, dtype=float)
    target = np.asarray(target_states, dtype=float)
    tx, ty = target[:, X] - observer[0], target[:, Y] - observer[1]
    rx, ry = robot[:, 0] - observer[0], robot[:, 1] - observer[1]
    range_target, range_robot = np.hypot(tx, ty), np.hypot(rx, ry)
    sigma_target = np.arctan2(ty, tx)
    sigma_robot = np.where(range_robot > AT_OBSERVER_RADIUS, np.arctan2(ry, rx), sigma_target)
    target_speed = np.hypot(target[:, VX], target[:, VY])
    target_heading = np.arctan2(target[:, VY], target[:, VX])
    with np.errstate(divide="ignore", invalid="ignore"):
        target_los_rate = target_speed * np.sin(target_heading - sigma_target) / range_target
        los_offset = wrap_angle(sigma_target - sigma_robot)
        argument = range_robot * (target_los_rate + correction_gain * los_offset) / robot_speed
    clipped = np.minimum(np.maximum(argument, -1.0), 1.0)  # np.clip, without its wrappers
    if robot_speed > 0.0:
        heading = sigma_robot + np.arcsin(clipped)  # (12)
    else:
        heading = sigma_robot + math.pi - np.arcsin(clipped)  # (26)
    valid = (
        np.logical_and.reduce(np.isfinite(target), axis=1)  # np.all, without its wrappers
        & np.logical_and.reduce(np.isfinite(robot), axis=1)
        & (range_target > AT_OBSERVER_RADIUS)
        & bool(math.isfinite(correction_gain))
    )
    return GuidanceBatch(
        np.asarray(wrap_angle(heading), dtype=float).reshape(-1),
        float(robot_speed),
        sigma_target,
        sigma_robot,
        range_target,
        range_robot,
        target_speed,
        target_heading,
        argument,
        np.abs(argument) > 1.0,
        valid,
    )
