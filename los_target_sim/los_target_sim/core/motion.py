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

from los_interfaces_py import trajectory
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


#: One piece of a waypoint profile: (start time [s], leg, distance along the leg from its
#: first waypoint [m], speed [m/s] and constant acceleration [m/s^2] from the start time on).
_Piece = tuple[float, int, float, float, float]


class WaypointMotion(TargetMotion):
    """Straight legs through the waypoints; past the last one it keeps going straight with the
    last leg's heading and speed.

    Leg i runs from ``points[i]`` to ``points[i + 1]`` at ``speeds[i]`` (default: every leg at
    ``speed``; ``speeds``, when given, wins). ``stops[i]`` [s]: the target stands still at
    ``points[i + 1]`` (the end of leg i) for that long, 0 for no stop; the stop at the last
    waypoint ends and it goes on straight. The heading changes at once at a waypoint (corners
    are not rounded); a standing target keeps the heading of the leg it arrived on and turns
    when it leaves.

    ``max_accel`` None: every speed change is instantaneous, at the waypoint (as the constant
    speed model always did). With ``max_accel`` the speed follows a trapezoidal profile,
    |dv/dt| = max_accel or 0, continuous. The rule at a corner: the target passes a waypoint
    at the slower of its two legs' speeds, or 0 where it stops; so it slows down on the end of
    the faster leg before a slower leg or a stop, speeds up on the start of a faster leg, and
    keeps its speed through a corner between legs of one speed. It never exceeds a leg's speed
    on that leg. It starts at t = 0 at the first leg's speed and, past the last waypoint,
    speeds up to the last leg's speed if it is not there yet. A leg too short to reach its
    speed gets the profile that fits (a triangle, its peak below the leg's speed); where a leg
    is too short to change the speed as much as its ends ask, the speeds at the waypoints
    (the start's too) are lowered until it is (a backward and a forward pass over them).

    Position, velocity and heading are exact: closed form on each piece of constant
    acceleration (``_pieces``).
    """

    def __init__(
        self,
        points: Sequence[Sequence[float]],
        speed: float | None = None,
        speeds: Sequence[float] | None = None,
        stops: Sequence[float] | None = None,
        max_accel: float | None = None,
    ) -> None:
        pts = np.asarray(points, dtype=float)
        if pts.ndim != 2 or pts.shape[0] < 2 or pts.shape[1] != 2:
            raise ValueError("waypoints need at least two [x, y] points")
        if not np.all(np.isfinite(pts)):
            raise ValueError("waypoints must be finite")
        legs = np.diff(pts, axis=0)
        lengths = np.hypot(legs[:, 0], legs[:, 1])
        if np.any(lengths <= 0):
            raise ValueError("consecutive waypoints must differ")
        self.points = pts
        self.leg_speeds = _leg_values(speeds, speed, len(lengths), "speed", positive=True)
        self.stops = _leg_values(stops, 0.0, len(lengths), "stop", positive=False)
        if max_accel is not None and not (math.isfinite(max_accel) and max_accel > 0.0):
            raise ValueError(f"max_accel must be > 0 (or None), got {max_accel!r}")
        self.max_accel = None if max_accel is None else float(max_accel)
        self.speed = float(np.max(self.leg_speeds))  # v_T: the fastest leg
        self._headings = np.arctan2(legs[:, 1], legs[:, 0])
        pieces, self.arrival_times, self.departure_times = _pieces(
            lengths, self.leg_speeds, self.stops, self.max_accel
        )
        columns = [np.array(column) for column in zip(*pieces, strict=True)]
        self._t0, self._s0, self._v0, self._a = columns[0], columns[2], columns[3], columns[4]
        self._leg = columns[1].astype(int)

    def state(self, t: float) -> MotionState:
        t = self._check_time(t)
        i = int(np.searchsorted(self._t0, t, side="right") - 1)
        leg, a = int(self._leg[i]), float(self._a[i])
        tau = t - self._t0[i]
        travelled = self._s0[i] + tau * (self._v0[i] + 0.5 * a * tau)
        speed = float(max(self._v0[i] + a * tau, 0.0) if a else self._v0[i])
        heading = float(self._headings[leg])
        x = self.points[leg, 0] + travelled * math.cos(heading)
        y = self.points[leg, 1] + travelled * math.sin(heading)
        return _constant_speed_state(t, x, y, speed, heading)


def _leg_values(
    values: Sequence[float] | None, default: float | None, legs: int, what: str, positive: bool
) -> NDArray[np.float64]:
    """One value per leg: ``values``, or ``default`` on every leg; ValueError when invalid."""
    if values is None:
        if default is None:
            raise ValueError("waypoints need a speed or one speed per leg (speeds)")
        out = np.full(legs, float(default))
    else:
        out = np.asarray(values, dtype=float).reshape(-1)
        if len(out) != legs:
            raise ValueError(f"expected one {what} per leg ({legs} legs), got {len(out)}")
    if not np.all(np.isfinite(out)) or np.any(out <= 0.0 if positive else out < 0.0):
        raise ValueError(f"{what} must be finite and {'> 0' if positive else '>= 0'}")
    return out


def _pieces(
    lengths: NDArray[np.float64],
    speeds: NDArray[np.float64],
    stops: NDArray[np.float64],
    accel: float | None,
) -> tuple[list[_Piece], NDArray[np.float64], NDArray[np.float64]]:
    """The profile of a waypoint motion as pieces of constant acceleration, the last one
    without end; and the times of arrival at and departure from each waypoint after the
    first."""
    if accel is None and not np.any(stops) and np.all(speeds == speeds[0]):
        # One speed: the leg times the constant-speed model always had, to the last bit.
        ends = np.cumsum(lengths) / speeds[0]
        starts = np.concatenate([[0.0], ends[:-1]])
        return (
            [(float(t0), k, 0.0, float(speeds[0]), 0.0) for k, t0 in enumerate(starts)],
            ends,
            ends,
        )
    corners = speeds if accel is None else _corner_speeds(lengths, speeds, stops, accel)
    t, pieces, arrivals, departures = 0.0, [], [], []
    for k, length in enumerate(lengths):
        exit_speed = corners[k + 1] if accel is not None else speeds[k]
        for duration, s0, v0, a in _leg_pieces(length, corners[k], speeds[k], exit_speed, accel):
            pieces.append((t, k, s0, v0, a))
            t += duration
        arrivals.append(t)
        if stops[k] > 0.0:
            pieces.append((t, k, float(length), 0.0, 0.0))
            t += float(stops[k])
        departures.append(t)
    last = pieces[-1]
    if not (last[3] == speeds[-1] and last[4] == 0.0):  # not on at the last leg's speed yet
        entry = 0.0 if stops[-1] > 0.0 else float(exit_speed)
        pieces += _tail(t, len(lengths) - 1, float(lengths[-1]), entry, float(speeds[-1]), accel)
    return pieces, np.array(arrivals), np.array(departures)


def _corner_speeds(
    lengths: NDArray[np.float64],
    speeds: NDArray[np.float64],
    stops: NDArray[np.float64],
    accel: float,
) -> NDArray[np.float64]:
    """The speed at each waypoint: the first leg's at the start, the slower leg's at a corner,
    0 at a stop, the last leg's at the end; then lowered where a leg is too short to change
    between its two ends within ``accel`` (a backward and a forward pass)."""
    corners = np.concatenate([speeds[:1], np.minimum(speeds[:-1], speeds[1:]), speeds[-1:]])
    corners[1:][stops > 0.0] = 0.0
    for k in range(len(lengths) - 1, -1, -1):
        corners[k] = min(corners[k], math.sqrt(corners[k + 1] ** 2 + 2.0 * accel * lengths[k]))
    for k in range(1, len(corners)):
        corners[k] = min(corners[k], math.sqrt(corners[k - 1] ** 2 + 2.0 * accel * lengths[k - 1]))
    return corners


def _leg_pieces(
    length: float, entry: float, speed: float, exit_speed: float, accel: float | None
) -> list[tuple[float, float, float, float]]:
    """One leg's pieces (duration, distance along the leg, speed, acceleration): up from
    ``entry`` to ``speed`` (or the peak that fits), on at it, down to ``exit_speed``."""
    if accel is None:
        return [(length / speed, 0.0, speed, 0.0)]
    peak = min(speed, math.sqrt((2.0 * accel * length + entry**2 + exit_speed**2) / 2.0))
    peak = max(peak, entry, exit_speed)
    up, down = (peak**2 - entry**2) / (2.0 * accel), (peak**2 - exit_speed**2) / (2.0 * accel)
    pieces = []
    if peak > entry:
        pieces.append(((peak - entry) / accel, 0.0, entry, accel))
    if length - up - down > 0.0:
        pieces.append(((length - up - down) / peak, up, peak, 0.0))
    if peak > exit_speed:
        pieces.append(((peak - exit_speed) / accel, length - down, peak, -accel))
    return pieces


def _tail(
    t: float, leg: int, length: float, entry: float, speed: float, accel: float | None
) -> list[_Piece]:
    """Past the last waypoint (and its stop): up from ``entry`` to the last leg's speed, then
    straight on at it."""
    if accel is None or entry >= speed:
        return [(t, leg, length, speed, 0.0)]
    up = (speed**2 - entry**2) / (2.0 * accel)
    return [
        (t, leg, length, entry, accel),
        (t + (speed - entry) / accel, leg, length + up, speed, 0.0),
    ]


class TrajectoryMotion(TargetMotion):
    """A recorded trajectory: the rows ``t,x,y`` of a CSV file, interpolated ``cubic`` (scipy
    CubicSpline, not-a-knot; velocity its derivative) or ``linear`` (each segment's
    velocity); past the last row straight on with the velocity there. The file format, the
    checks and the heading where the target stands: ``los_interfaces_py.trajectory``.

    ``speed`` is the interpolant's top speed (v_T of the scenario checks). A relative ``file``
    is relative to the working directory (the scenario loader makes it absolute)."""

    def __init__(self, file: str, interpolation: str = "cubic") -> None:
        self.file, self.interpolation = str(file), str(interpolation)
        self.trajectory = trajectory.load(self.file, self.interpolation)
        self.speed = self.trajectory.max_speed

    def state(self, t: float) -> MotionState:
        t = self._check_time(t)
        x, y, vx, vy, heading = self.trajectory.evaluate(t)
        return MotionState(t, x, y, vx, vy, wrap_angle(heading))


MOTION_MODELS: dict[str, type[TargetMotion]] = {
    "circle": CircleMotion,
    "time_varying_heading": TimeVaryingHeadingMotion,
    "straight": StraightMotion,
    "waypoints": WaypointMotion,
    "trajectory": TrajectoryMotion,
}


def make_motion(spec: MotionSpec) -> TargetMotion:
    """Build the motion model that a scenario's ``target.motion`` describes."""
    return MOTION_MODELS[spec.type](**spec.params)
