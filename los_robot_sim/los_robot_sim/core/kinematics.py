"""Robot kinematics, paper equation (27):

    x_R(k+1) = x_R(k) + v_R cos(theta_R(k)) T_s
    y_R(k+1) = y_R(k) + v_R sin(theta_R(k)) T_s

v_R is the signed speed: with v_R < 0 the robot moves opposite to its heading. The robot
holds still until its first command arrives. An optional turn-rate limit bounds how far
the heading may turn toward the commanded one in one step (off by default: the paper's
robot turns instantly).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from los_interfaces_py.measurement import wrap_angle
from los_interfaces_py.timebase import check_sample_time


@dataclass(frozen=True)
class RobotState:
    """Position (m), heading (rad) and signed speed (m/s; 0 while waiting for a command)."""

    x: float
    y: float
    heading: float
    speed: float

    @property
    def position(self) -> NDArray[np.float64]:
        return np.array([self.x, self.y])

    @property
    def velocity(self) -> NDArray[np.float64]:
        return self.speed * np.array([math.cos(self.heading), math.sin(self.heading)])

    def as_state_vector(self) -> NDArray[np.float64]:
        """[x, vx, y, vy], the paper's state order."""
        vx, vy = self.velocity
        return np.array([self.x, vx, self.y, vy])


def turn_limited_heading(
    current: ArrayLike,
    commanded: ArrayLike,
    max_turn_rate: float | None,
    sample_time: float,
    has_command: ArrayLike = True,
) -> NDArray[np.float64]:
    """The heading the robot takes on a command (any shape): the commanded one, or with a
    turn-rate limit at most max_turn_rate * T_s away from the current heading once it moves
    (the first command turns at once)."""
    commanded = np.asarray(commanded, dtype=float)
    heading = commanded
    if max_turn_rate is not None:
        max_turn = max_turn_rate * sample_time
        limited = np.asarray(current, dtype=float) + np.clip(
            wrap_angle(commanded - np.asarray(current)), -max_turn, max_turn
        )
        heading = np.where(has_command, limited, commanded)
    return np.asarray(wrap_angle(heading), dtype=float)


def advance(
    position: ArrayLike, heading: ArrayLike, speed: ArrayLike, sample_time: float
) -> NDArray[np.float64]:
    """(27): positions (..., 2) one sample step on, at signed speeds (...) along headings (...)."""
    position = np.asarray(position, dtype=float)
    step = np.asarray(speed, dtype=float) * sample_time
    return position + np.stack([step * np.cos(heading), step * np.sin(heading)], axis=-1)


class RobotKinematics:
    """Integrates (27) one sample step at a time."""

    def __init__(
        self,
        start: tuple[float, float],
        speed: float,
        initial_heading: float = 0.0,
        max_turn_rate: float | None = None,
    ) -> None:
        if not math.isfinite(speed) or speed == 0.0:
            raise ValueError(f"robot speed must be finite and non-zero, got {speed!r}")
        if max_turn_rate is not None and not (
            max_turn_rate > 0.0 and math.isfinite(max_turn_rate)
        ):
            raise ValueError(
                f"max_turn_rate must be finite and > 0, or None, got {max_turn_rate!r}"
            )
        if not (
            math.isfinite(start[0]) and math.isfinite(start[1]) and math.isfinite(initial_heading)
        ):
            raise ValueError("robot start and initial heading must be finite")
        self.commanded_speed = float(speed)
        self.max_turn_rate = max_turn_rate
        self.state = RobotState(float(start[0]), float(start[1]), float(initial_heading), 0.0)
        self.has_command = False

    def apply_heading(self, commanded_heading: float, sample_time: float) -> float:
        """Take a heading command; returns the heading actually set (turn-rate limited)."""
        if not math.isfinite(commanded_heading):
            raise ValueError(f"commanded heading must be finite, got {commanded_heading!r}")
        check_sample_time(sample_time)
        heading = float(
            turn_limited_heading(
                self.state.heading,
                commanded_heading,
                self.max_turn_rate,
                sample_time,
                self.has_command,
            )
        )
        self.has_command = True
        self.state = RobotState(self.state.x, self.state.y, heading, self.commanded_speed)
        return heading

    def stop(self) -> None:
        """Stand still (speed 0) until the next ``apply_heading``, which turns instantly."""
        s = self.state
        self.state = RobotState(s.x, s.y, s.heading, 0.0)
        self.has_command = False

    def step(self, sample_time: float) -> RobotState:
        """Advance one sample step with the current heading; returns the new state."""
        check_sample_time(sample_time)
        s = self.state
        if self.has_command:
            x, y = advance((s.x, s.y), s.heading, s.speed, sample_time)
            self.state = RobotState(float(x), float(y), s.heading, s.speed)
        return self.state
