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
from typing import Sequence

from los_interfaces_py.measurement import wrap_angle

#: Below this observer-robot distance [m] the robot counts as at the observer (example 6.2b):
#: its own LOS angle is undefined and the target's is used.
AT_OBSERVER_RADIUS = 1e-6


@dataclass(frozen=True)
class GuidanceCommand:
    heading: float          # theta_R [rad], in (-pi, pi]
    robot_speed: float      # v_R [m/s], signed
    sigma_target: float     # LOS angle of the target from the observer [rad]
    sigma_robot: float      # LOS angle of the robot [rad] (= sigma_target at the observer)
    range_target: float     # r_T [m]
    range_robot: float      # r_R [m]
    target_speed: float     # v_T [m/s]
    target_heading: float   # theta_T [rad]
    sin_argument: float     # a before clipping
    saturated: bool         # |a| > 1: Assumption 3.1 violated, a was clipped

    @property
    def radial_speed(self) -> float:
        """v_R cos(theta_R - sigma_R): the robot's speed outward along its LOS."""
        return self.robot_speed * math.cos(self.heading - self.sigma_robot)


def los_heading(observer: Sequence[float], robot_position: Sequence[float], target_position: Sequence[float],
                target_velocity: Sequence[float], robot_speed: float, correction_gain: float = 0.0) -> GuidanceCommand:
    """The heading theta_R that the LOS law commands, from positions and the target's velocity."""
    if robot_speed == 0.0 or not math.isfinite(robot_speed):
        raise ValueError(f"robot speed must be finite and non-zero, got {robot_speed!r}")
    values = [*observer[:2], *robot_position[:2], *target_position[:2], *target_velocity[:2], correction_gain]
    if not all(math.isfinite(v) for v in values):
        raise ValueError("guidance inputs must be finite")
    ox, oy = float(observer[0]), float(observer[1])
    tx, ty = float(target_position[0]) - ox, float(target_position[1]) - oy
    rx, ry = float(robot_position[0]) - ox, float(robot_position[1]) - oy
    range_target, range_robot = math.hypot(tx, ty), math.hypot(rx, ry)
    if range_target <= AT_OBSERVER_RADIUS:
        raise ValueError("the target is at the observer: the LOS is undefined")
    sigma_target = math.atan2(ty, tx)
    sigma_robot = math.atan2(ry, rx) if range_robot > AT_OBSERVER_RADIUS else sigma_target
    target_speed = math.hypot(float(target_velocity[0]), float(target_velocity[1]))
    target_heading = math.atan2(float(target_velocity[1]), float(target_velocity[0]))
    target_los_rate = target_speed * math.sin(target_heading - sigma_target) / range_target
    los_offset = wrap_angle(sigma_target - sigma_robot)
    argument = range_robot * (target_los_rate + correction_gain * los_offset) / robot_speed
    clipped = min(1.0, max(-1.0, argument))
    if robot_speed > 0.0:
        heading = sigma_robot + math.asin(clipped)            # (12)
    else:
        heading = sigma_robot + math.pi - math.asin(clipped)  # (26)
    return GuidanceCommand(wrap_angle(heading), float(robot_speed), sigma_target, sigma_robot, range_target,
                           range_robot, target_speed, target_heading, argument, abs(argument) > 1.0)
