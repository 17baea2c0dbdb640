"""Target motion models. Each gives position, velocity and heading at any time t >= 0.

To add your own model, subclass :class:`TargetMotion`, implement ``state(t)``, and register
it in ``MOTION_MODELS`` (and the rows of its parameters in
``los_interfaces_py.scenario.MOTION_SETTINGS``).
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from los_interfaces_py.measurement import wrap_angle
from los_interfaces_py.scenario import MotionSpec


@dataclass(frozen=True)
class MotionState:
    """Kinematic state at one instant: position (m), velocity (m/s), heading (rad, from +x, in
    (-pi, pi])."""

    t: float
    x: float
    y: float
    vx: float
    vy: float
    heading: float

    @property
    def position(self) -> NDArray[np.float64]:
        return np.array([self.x, self.y])

    @property
    def velocity(self) -> NDArray[np.float64]:
        return np.array([self.vx, self.vy])

    @property
    def speed(self) -> float:
        return math.hypot(self.vx, self.vy)

    def as_state_vector(self) -> NDArray[np.float64]:
        """[x, vx, y, vy], the paper's state order."""
        return np.array([self.x, self.vx, self.y, self.vy])


class TargetMotion(ABC):
    """A deterministic target trajectory."""

    speed: float

    @abstractmethod
    def state(self, t: float) -> MotionState:
        """The target's state at time t [s] (t >= 0)."""

    @staticmethod
    def _check_time(t: float) -> float:
        t = float(t)
        if not math.isfinite(t) or t < 0.0:
            raise ValueError(f"motion time must be finite and >= 0, got {t!r}")
        return t


def _constant_speed_state(
    t: float, x: float, y: float, speed: float, heading: float
) -> MotionState:
    return MotionState(
        t, x, y, speed * math.cos(heading), speed * math.sin(heading), wrap_angle(heading)
    )


class CircleMotion(TargetMotion):
    """Uniform motion on a circle; clockwise or counter-clockwise, starting at
    ``initial_phase``."""

    def __init__(
        self,
        centre: Sequence[float],
        radius: float,
        initial_phase: float,
        clockwise: bool,
        speed: float,
    ) -> None:
        if radius <= 0 or speed <= 0:
            raise ValueError("circle radius and speed must be > 0")
        self.centre = (float(centre[0]), float(centre[1]))
        self.radius, self.initial_phase = float(radius), float(initial_phase)
        self.clockwise, self.speed = bool(clockwise), float(speed)

    def state(self, t: float) -> MotionState:
        t = self._check_time(t)
        direction = -1.0 if self.clockwise else 1.0
        phase = self.initial_phase + direction * self.speed * t / self.radius
        x = self.centre[0] + self.radius * math.cos(phase)
        y = self.centre[1] + self.radius * math.sin(phase)
        heading = phase + direction * math.pi / 2.0
        return _constant_speed_state(t, x, y, self.speed, heading)


class StraightMotion(TargetMotion):
    """Constant velocity along a straight line."""

    def __init__(self, start: Sequence[float], heading: float, speed: float) -> None:
        if speed <= 0:
            raise ValueError("speed must be > 0")
        self.start = (float(start[0]), float(start[1]))
        self.heading, self.speed = float(heading), float(speed)

    def state(self, t: float) -> MotionState:
        t = self._check_time(t)
        c, s = math.cos(self.heading), math.sin(self.heading)
        return _constant_speed_state(
            t,
            self.start[0] + self.speed * c * t,
            self.start[1] + self.speed * s * t,
            self.speed,
            self.heading,
        )


class TimeVaryingHeadingMotion(TargetMotion):
    """Constant speed with heading
    theta(t) = heading0 + amplitude sin(angular_frequency t) + heading_rate t.

    The paper's "nonlinear time-varying theta_T" (Example 6.2). Position is the integral of
    the velocity, computed with scipy's adaptive quadrature on a fixed grid of knots, so a
    query gives the same answer whatever the order of earlier queries.
    """

    MAX_KNOT_SPACING = 1.0  # s
    MAX_TURN_PER_KNOT = (
        0.5  # rad: knots close enough that quad never sees a wildly oscillating integrand
    )

    def __init__(
        self,
        start: Sequence[float],
        speed: float,
        heading0: float,
        amplitude: float = 0.0,
        angular_frequency: float = 0.0,
        heading_rate: float = 0.0,
    ) -> None:
        if speed <= 0:
            raise ValueError("speed must be > 0")
        self.start = (float(start[0]), float(start[1]))
        self.speed, self.heading0 = float(speed), float(heading0)
        self.amplitude, self.angular_frequency = float(amplitude), float(angular_frequency)
        self.heading_rate = float(heading_rate)
        max_turn_rate = abs(self.amplitude * self.angular_frequency) + abs(self.heading_rate)
        self.knot_spacing = min(
            self.MAX_KNOT_SPACING, self.MAX_TURN_PER_KNOT / max(max_turn_rate, 1e-12)
        )
        self._knots: list[tuple[float, float]] = [self.start]
        # The last states asked for: a simulator asks for t_k and then t_k + T_s, and the next
        # step for t_k + T_s again (the same answer: quad over the same interval).
        self._recent: dict[float, MotionState] = {}

    def heading(self, t: float) -> float:
        return (
            self.heading0
            + self.amplitude * math.sin(self.angular_frequency * t)
            + self.heading_rate * t
        )

    def _displacement(self, t0: float, t1: float) -> tuple[float, float]:
        # Imported here, not at the top: scipy.integrate takes 0.6 s to import, and every
        # target_sim and range_sensor process (which import this module) paid it at start,
        # also for the motions that never integrate.
        from scipy.integrate import quad

        dx, _ = quad(
            lambda s: self.speed * math.cos(self.heading(s)), t0, t1, epsabs=1e-11, epsrel=1e-11
        )
        dy, _ = quad(
            lambda s: self.speed * math.sin(self.heading(s)), t0, t1, epsabs=1e-11, epsrel=1e-11
        )
        return dx, dy

    def state(self, t: float) -> MotionState:
        t = self._check_time(t)
        known = self._recent.get(t)
        if known is None:
            known = self._integrated_state(t)
            if len(self._recent) >= 4:
                self._recent.pop(next(iter(self._recent)))
            self._recent[t] = known
        return known

    def _integrated_state(self, t: float) -> MotionState:
        knot = int(t // self.knot_spacing)
        while len(self._knots) <= knot:
            i = len(self._knots) - 1
            dx, dy = self._displacement(i * self.knot_spacing, (i + 1) * self.knot_spacing)
            self._knots.append((self._knots[i][0] + dx, self._knots[i][1] + dy))
        dx, dy = self._displacement(knot * self.knot_spacing, t)
        x0, y0 = self._knots[knot]
        return _constant_speed_state(t, x0 + dx, y0 + dy, self.speed, self.heading(t))


class WaypointMotion(TargetMotion):
    """Constant speed along straight legs through the waypoints; past the last one it
    keeps going straight with the last leg's heading."""

    def __init__(self, points: Sequence[Sequence[float]], speed: float) -> None:
        if speed <= 0:
            raise ValueError("speed must be > 0")
        pts = np.asarray(points, dtype=float)
        if pts.ndim != 2 or pts.shape[0] < 2 or pts.shape[1] != 2:
            raise ValueError("waypoints need at least two [x, y] points")
        if not np.all(np.isfinite(pts)):
            raise ValueError("waypoints must be finite")
        legs = np.diff(pts, axis=0)
        lengths = np.hypot(legs[:, 0], legs[:, 1])
        if np.any(lengths <= 0):
            raise ValueError("consecutive waypoints must differ")
        self.points, self.speed = pts, float(speed)
        self._headings = np.arctan2(legs[:, 1], legs[:, 0])
        self._leg_start_times = np.concatenate([[0.0], np.cumsum(lengths) / self.speed])

    def state(self, t: float) -> MotionState:
        t = self._check_time(t)
        leg = int(np.searchsorted(self._leg_start_times, t, side="right") - 1)
        leg = min(leg, len(self._headings) - 1)
        heading = float(self._headings[leg])
        travelled = self.speed * (t - self._leg_start_times[leg])
        x = self.points[leg, 0] + travelled * math.cos(heading)
        y = self.points[leg, 1] + travelled * math.sin(heading)
        return _constant_speed_state(t, x, y, self.speed, heading)


MOTION_MODELS: dict[str, type[TargetMotion]] = {
    "circle": CircleMotion,
    "time_varying_heading": TimeVaryingHeadingMotion,
    "straight": StraightMotion,
    "waypoints": WaypointMotion,
}


def make_motion(spec: MotionSpec) -> TargetMotion:
    """Build the motion model that a scenario's ``target.motion`` describes."""
    return MOTION_MODELS[spec.type](**spec.params)
