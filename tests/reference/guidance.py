"""Reference: the LOS law (12)/(26) of one run in scalar code (GuidanceCommand shared)."""

from __future__ import annotations

import math
from collections.abc import Sequence

from los_interfaces_py.measurement import wrap_angle
from los_observer.observer.core.guidance import AT_OBSERVER_RADIUS, GuidanceCommand


def los_heading(
    observer: Sequence[float],
    robot_position: Sequence[float],
    target_position: Sequence[float],
    target_velocity: Sequence[float],
    robot_speed: float,
    correction_gain: float = 0.0,
) -> GuidanceCommand:
    """The heading theta_R that the LOS law commands, from positions and the target's velocity."""
    if robot_speed == 0.0 or not math.isfinite(robot_speed):
        raise ValueError(f"robot speed must be finite and non-zero, got {robot_speed!r}")
    values = [
        *observer[:2],
        *robot_position[:2],
        *target_position[:2],
        *target_velocity[:2],
        correction_gain,
    ]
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
        heading = sigma_robot + math.asin(clipped)  # (12)
    else:
        heading = sigma_robot + math.pi - math.asin(clipped)  # (26)
    return GuidanceCommand(
        wrap_angle(heading),
        float(robot_speed),
        sigma_target,
        sigma_robot,
        range_target,
        range_robot,
        target_speed,
        target_heading,
        argument,
        abs(argument) > 1.0,
    )
