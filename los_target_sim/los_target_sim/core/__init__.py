"""Pure core of los_target_sim (numpy, scipy; no rclpy)."""

from los_target_sim.core.motion import (
    CircleMotion,
    MotionState,
    StraightMotion,
    TargetMotion,
    TimeVaryingHeadingMotion,
    WaypointMotion,
    make_motion,
)
from los_target_sim.core.sensor import RangeBearingSensor

__all__ = [
    "CircleMotion",
    "MotionState",
    "StraightMotion",
    "TargetMotion",
    "TimeVaryingHeadingMotion",
    "WaypointMotion",
    "make_motion",
    "RangeBearingSensor",
]
