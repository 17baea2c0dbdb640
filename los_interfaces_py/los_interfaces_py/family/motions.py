"""The target motions of the families (pure, numpy): each drawn from its rows of ``ranges``,
as a scenario file's ``target.motion`` mapping with the path it traces (a polyline, for the
clearance checks), its top speed v_T and its typical acceleration (a user's guess of the
process noise starts from it).

A path keeps ``clearance`` from the observer: a corner that would take it nearer turns the
other way, and failing that as near outward as its range of turns allows; a weaving heading
that comes too near is drawn again, and after ``TRIES`` falls back to weaving about the
outward bearing with no turn rate (its heading then stays within 0.5 rad of outward).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from los_interfaces_py.family.ranges import SHARP, SMOOTH, STOPS, Range

Point = tuple[float, float]
TRIES = 20
MAX_POINTS = 5000
WEAVE_STEP = 0.5  # s: the sampling of a weaving path for its checks
POSITION_DECIMALS = 2  # m
SPEED_DECIMALS = 2  # m/s


@dataclass(frozen=True)
class Geometry:
    """What a motion needs of the geometry: the observer, the target's start, how long the
    path must last (s) and how near the observer it may come (m)."""

    observer: Point
    start: Point
    duration: float
    clearance: float


@dataclass(frozen=True)
class Motion:
    """A drawn target motion."""

    mapping: dict[str, Any]  # target.motion of the file
    path: NDArray[np.float64]  # (N, 2) the path it traces within the duration
    top_speed: float  # v_T [m/s]
    typical_accel: float  # [m/s^2]
    label: str  # a few words for the description


def wrap(angle: float) -> float:
    """An angle in [-pi, pi)."""
    return (angle + math.pi) % (2.0 * math.pi) - math.pi


def segment_distance(point: Point, path: NDArray[np.float64]) -> float:
    """The least distance from ``point`` to the polyline ``path`` (N >= 1 points)."""
    p = np.asarray(point, dtype=float)
    if len(path) == 1:
        return float(np.linalg.norm(path[0] - p))
    a, b = path[:-1], path[1:]
    ab = b - a
    length2 = np.einsum("ij,ij->i", ab, ab)
    s = np.clip(np.einsum("ij,ij->i", p - a, ab) / np.where(length2 > 0, length2, 1.0), 0, 1)
    nearest = a + s[:, None] * ab
    return float(np.min(np.linalg.norm(nearest - p, axis=1)))


def _round_point(p: NDArray[np.float64]) -> list[float]:
    return [round(float(p[0]), POSITION_DECIMALS), round(float(p[1]), POSITION_DECIMALS)]


# ------------------------------------------------------------------------------ waypoints
def _next_heading(
    rng: np.random.Generator,
    heading: float,
    here: NDArray[np.float64],
    leg: float,
    turn: Range,
    geometry: Geometry,
) -> float:
    """The next leg's heading: a turn of the drawn size either way (random), the other way if
    the first comes too near the observer, else as near outward as the turn range allows."""
    size = math.radians(turn.draw(rng))
    sign = 1.0 if rng.uniform() < 0.5 else -1.0
    for candidate in (heading + sign * size, heading - sign * size):
        end = here + leg * np.array([math.cos(candidate), math.sin(candidate)])
        if segment_distance(geometry.observer, np.stack([here, end])) >= geometry.clearance:
            return wrap(candidate)
    outward = math.atan2(here[1] - geometry.observer[1], here[0] - geometry.observer[0])
    relative = wrap(outward - heading)
    low, high = math.radians(turn.low), math.radians(turn.high)
    return wrap(heading + math.copysign(min(max(abs(relative), low), high), relative))


def _first_heading(rng: np.random.Generator, leg: float, geometry: Geometry) -> float:
    """A random first heading whose leg keeps the clearance (after TRIES: outward)."""
    start = np.asarray(geometry.start, dtype=float)
    for _ in range(TRIES):
        heading = float(rng.uniform(-math.pi, math.pi))
        end = start + leg * np.array([math.cos(heading), math.sin(heading)])
        if segment_distance(geometry.observer, np.stack([start, end])) >= geometry.clearance:
            return heading
    return math.atan2(start[1] - geometry.observer[1], start[0] - geometry.observer[0])


@dataclass(frozen=True)
class Legs:
    """The waypoints drawn: points, each leg's speed, the stop at each leg's end."""

    points: NDArray[np.float64]
    speeds: list[float]
    stops: list[float]


def draw_legs(
    rng: np.random.Generator,
    geometry: Geometry,
    leg: Range,
    turn: Range,
    speed_stop: Callable[[np.random.Generator], tuple[float, float]],
) -> Legs:
    """Waypoints from the start until the legs (at their speeds, with their stops) last the
    duration; ``speed_stop`` draws one leg's speed and the stop at its end."""
    here = np.asarray(geometry.start, dtype=float)
    points, speeds, stops, elapsed = [here], [], [], 0.0
    heading = None
    while elapsed < geometry.duration and len(points) < MAX_POINTS:
        length = leg.draw(rng)
        heading = (
            _first_heading(rng, length, geometry)
            if heading is None
            else _next_heading(rng, heading, here, length, turn, geometry)
        )
        here = here + length * np.array([math.cos(heading), math.sin(heading)])
        speed, stop = speed_stop(rng)
        points.append(here)
        speeds.append(speed)
        stops.append(stop)
        elapsed += length / speed + stop
    return Legs(np.array([_round_point(p) for p in points]), speeds, stops)


def smooth_waypoints(rng: np.random.Generator, geometry: Geometry, speed: float) -> Motion:
    """``smooth``: long legs, obtuse corners, leg speeds a little below v_T, max_accel."""
    max_accel = round(SMOOTH.max_accel.draw(rng), 2)

    def speed_stop(r: np.random.Generator) -> tuple[float, float]:
        return round(speed * SMOOTH.leg_speed.draw(r), SPEED_DECIMALS), 0.0

    legs = draw_legs(rng, geometry, SMOOTH.leg, SMOOTH.turn, speed_stop)
    mapping = {
        "type": "waypoints",
        "points": legs.points.tolist(),
        "speeds": legs.speeds,
        "max_accel": max_accel,
    }
    return Motion(mapping, legs.points, max(legs.speeds), max_accel, "waypoints, obtuse corners")


def sharp_waypoints(rng: np.random.Generator, geometry: Geometry, speed: float) -> Motion:
    """``sharp``: short legs, a 60-150 degree corner at each waypoint, one speed."""
    legs = draw_legs(rng, geometry, SHARP.leg, SHARP.turn, lambda r: (speed, 0.0))
    lengths = np.linalg.norm(np.diff(legs.points, axis=0), axis=1)
    middle = math.radians(0.5 * (SHARP.turn.low + SHARP.turn.high))
    # the velocity change of a typical corner, spread over a typical leg
    accel = 2.0 * speed * math.sin(0.5 * middle) * speed / float(np.mean(lengths))
    mapping = {"type": "waypoints", "points": legs.points.tolist(), "speed": speed}
    return Motion(mapping, legs.points, speed, accel, "waypoints, sharp corners")


def stop_waypoints(rng: np.random.Generator, geometry: Geometry, top: float) -> Motion:
    """``stops``: a speed per leg (at most ``top``), stops at some waypoints, max_accel."""
    max_accel = round(STOPS.max_accel.draw(rng), 2)

    def speed_stop(r: np.random.Generator) -> tuple[float, float]:
        speed = max(round(top * STOPS.leg_speed.draw(r), SPEED_DECIMALS), 0.1)
        stop = round(STOPS.stop_time.draw(r), 1) if STOPS.stop.draw(r) else 0.0
        return speed, stop

    legs = draw_legs(rng, geometry, STOPS.leg, STOPS.turn, speed_stop)
    mapping = {
        "type": "waypoints",
        "points": legs.points.tolist(),
        "speeds": legs.speeds,
        "stops": legs.stops,
        "max_accel": max_accel,
    }
    return Motion(mapping, legs.points, max(legs.speeds), max_accel, "waypoints, stops")


# ------------------------------------------------------------------------------- weaving
def weave_path(
    start: Point,
    speed: float,
    heading0: float,
    amplitude: float,
    frequency: float,
    rate: float,
    duration: float,
) -> NDArray[np.float64]:
    """The path of a time_varying_heading target, sampled every WEAVE_STEP s (midpoint rule)."""
    t = np.arange(0.0, duration + WEAVE_STEP, WEAVE_STEP)
    mid = t[:-1] + 0.5 * WEAVE_STEP
    theta = heading0 + amplitude * np.sin(frequency * mid) + rate * mid
    steps = speed * WEAVE_STEP * np.stack([np.cos(theta), np.sin(theta)], axis=1)
    return np.vstack([np.asarray(start, dtype=float), start + np.cumsum(steps, axis=0)])


def smooth_weave(rng: np.random.Generator, geometry: Geometry, speed: float) -> Motion:
    """``smooth``: a heading weaving about a slow turn (time_varying_heading)."""
    amplitude = round(SMOOTH.amplitude.draw(rng), 3)
    frequency = round(SMOOTH.frequency.draw(rng), 3)
    rate = round(SMOOTH.heading_rate.draw(rng), 4)
    for _ in range(TRIES):
        heading0 = round(float(rng.uniform(-math.pi, math.pi)), 4)
        path = weave_path(
            geometry.start, speed, heading0, amplitude, frequency, rate, geometry.duration
        )
        if segment_distance(geometry.observer, path) >= geometry.clearance:
            break
    else:
        sx, sy = geometry.start
        heading0 = round(math.atan2(sy - geometry.observer[1], sx - geometry.observer[0]), 4)
        rate = 0.0
        path = weave_path(
            geometry.start, speed, heading0, amplitude, frequency, rate, geometry.duration
        )
    mapping = {
        "type": "time_varying_heading",
        "start": list(geometry.start),
        "speed": speed,
        "heading0": heading0,
        "amplitude": amplitude,
        "angular_frequency": frequency,
        "heading_rate": rate,
    }
    accel = speed * (amplitude * frequency + abs(rate))
    return Motion(mapping, path, speed, accel, "weaving heading")


def draw_motion(
    rng: np.random.Generator, family: str, geometry_for: Callable[[float], Geometry]
) -> Motion:
    """The target motion of one of the three motion families: its top speed first, then the
    path, for the geometry ``geometry_for(top speed)`` (the duration depends on it)."""
    if family == "smooth":
        weaving = SMOOTH.weaving.draw(rng)
        speed = round(SMOOTH.speed.draw(rng), SPEED_DECIMALS)
        if weaving:
            return smooth_weave(rng, geometry_for(speed), speed)
        return smooth_waypoints(rng, geometry_for(speed), speed)
    if family == "sharp":
        speed = round(SHARP.speed.draw(rng), SPEED_DECIMALS)
        return sharp_waypoints(rng, geometry_for(speed), speed)
    if family == "stops":
        top = round(STOPS.top_speed.draw(rng), SPEED_DECIMALS)
        return stop_waypoints(rng, geometry_for(top), top)
    raise ValueError(f"unknown motion family {family!r}")
