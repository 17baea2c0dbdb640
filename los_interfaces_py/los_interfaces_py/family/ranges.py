"""The one table of what a scenario family draws: every range, choice and chance, by family.

Each value is a ``Range`` (uniform, or log-uniform, or whole numbers), a ``Choice`` (one of a
few values) or a ``Chance`` (a yes/no with its probability). ``TABLE`` groups them by the
family that draws them; ``markdown_table()`` is the table of docs/usage.md (a test checks the
page holds it). Pure: numpy only.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np


def _number(value: float) -> str:
    return f"{value:g}"


@dataclass(frozen=True)
class Range:
    """A number drawn uniformly in [low, high] (``log``: log-uniformly; ``integer``: a whole
    number)."""

    low: float
    high: float
    unit: str
    what: str
    log: bool = False
    integer: bool = False

    def draw(self, rng: np.random.Generator) -> float:
        if self.integer:
            return float(rng.integers(int(self.low), int(self.high) + 1))
        if self.log:
            return float(math.exp(rng.uniform(math.log(self.low), math.log(self.high))))
        return float(rng.uniform(self.low, self.high))

    def text(self) -> str:
        kind = ", log-uniform" if self.log else (", whole" if self.integer else "")
        return f"{_number(self.low)} to {_number(self.high)}{kind}"


@dataclass(frozen=True)
class Choice:
    """One of ``values``, with ``weights`` (default: equal)."""

    values: tuple[float, ...]
    unit: str
    what: str
    weights: tuple[float, ...] | None = None

    def draw(self, rng: np.random.Generator) -> float:
        p = None if self.weights is None else np.asarray(self.weights) / sum(self.weights)
        return float(self.values[int(rng.choice(len(self.values), p=p))])

    def text(self) -> str:
        values = ", ".join(_number(v) for v in self.values)
        if self.weights is None:
            return f"one of {values}"
        chances = ", ".join(_number(w) for w in self.weights)
        return f"one of {values} (chances {chances})"


@dataclass(frozen=True)
class Chance:
    """Yes with probability ``p``."""

    p: float
    what: str
    unit: str = ""

    def draw(self, rng: np.random.Generator) -> bool:
        return bool(rng.uniform() < self.p)

    def text(self) -> str:
        return f"chance {_number(self.p)}"


@dataclass(frozen=True)
class Common:
    """What every family draws (geometry, robot, sensors, delay, the user's process noise)."""

    sample_time: Choice = Choice((0.05, 0.1, 0.2), "s", "sample time T_s", (0.2, 0.5, 0.3))
    observer: Range = Range(-50.0, 50.0, "m", "each coordinate of the observer")
    target_distance: Range = Range(30.0, 300.0, "m", "target start from the observer", log=True)
    target_bearing: Range = Range(-180.0, 180.0, "deg", "target start's bearing from the observer")
    robot_along: Range = Range(
        5.0, 15.0, "m", "robot start: along the initial line of sight, at most r_T / 4"
    )
    robot_across: Range = Range(
        -0.05, 0.05, "x r_T", "robot start: sideways off the initial line of sight"
    )
    speed_ratio: Range = Range(
        1.5, 3.0, "", "robot speed over the target's top speed, abs(v_R)/v_T"
    )
    reverse: Chance = Chance(0.2, "the robot speed is negative (law (26))")
    capture_radius: Range = Range(
        1.0,
        3.0,
        "m",
        "capture radius, at least v_T (n + 3) T_s (the target's travel in the latency)",
    )
    sensors: Range = Range(1, 5, "", "number of sensors", integer=True)
    at_observer: Chance = Chance(0.5, "the first sensor stands at the observer")
    sensor_distance: Range = Range(
        0.2,
        1.2,
        "x target distance",
        "the other sensors' distance from the observer, any bearing, clear of the target's path",
    )
    rate: Choice = Choice(
        (20.0, 10.0, 5.0, 4.0, 2.5, 2.0, 1.0),
        "Hz",
        "sensor rate: those whose period is a whole number of samples, unequal while they last",
    )
    radar_range: Range = Range(
        0.1, 1.0, "m", "radar (range-precise, bearing-poor): sigma_range", log=True
    )
    radar_bearing: Range = Range(0.01, 0.05, "rad", "radar: sigma_bearing", log=True)
    camera_range: Range = Range(
        2.0, 10.0, "m", "camera (range-poor, bearing-precise): sigma_range", log=True
    )
    camera_bearing: Range = Range(0.0005, 0.003, "rad", "camera: sigma_bearing", log=True)
    beacon_range: Range = Range(0.3, 2.0, "m", "beacon (middling in both): sigma_range", log=True)
    beacon_bearing: Range = Range(0.003, 0.015, "rad", "beacon: sigma_bearing", log=True)
    delay: Range = Range(
        0,
        10,
        "samples",
        "command delay n, predictor on, at most 0.5 s (n T_s <= 0.5)",
        integer=True,
    )
    noise_guess: Chance = Chance(
        0.3, "target.process_noise_std set (else left out: the default 0.1 m/s^2)"
    )
    guess_factor: Range = Range(
        0.5, 2.0, "", "that guess: the motion's typical acceleration times this"
    )


@dataclass(frozen=True)
class Smooth:
    """``smooth``: gentle manoeuvres, a weaving heading or waypoints with obtuse corners."""

    weaving: Chance = Chance(0.5, "time_varying_heading (else waypoints)")
    speed: Range = Range(1.0, 4.0, "m/s", "target speed (waypoints: the legs' top)")
    amplitude: Range = Range(0.1, 0.5, "rad", "weaving: amplitude of the heading's sine")
    frequency: Range = Range(0.03, 0.15, "rad/s", "weaving: its angular frequency")
    heading_rate: Range = Range(-0.02, 0.02, "rad/s", "weaving: constant turn rate")
    leg: Range = Range(20.0, 60.0, "m", "waypoints: leg length")
    turn: Range = Range(10.0, 40.0, "deg", "waypoints: heading change at a corner, either sign")
    leg_speed: Range = Range(0.7, 1.0, "x v_T", "waypoints: each leg's speed")
    max_accel: Range = Range(0.2, 0.5, "m/s^2", "waypoints: max_accel")


@dataclass(frozen=True)
class Sharp:
    """``sharp``: a dodging target, sharp corners every few metres at one speed."""

    speed: Range = Range(1.5, 3.5, "m/s", "target speed v_T")
    leg: Range = Range(3.0, 8.0, "m", "leg length")
    turn: Range = Range(60.0, 150.0, "deg", "heading change at a corner, either sign")


@dataclass(frozen=True)
class Stops:
    """``stops``: speed changes and stops, waypoints with speeds, stops and max_accel."""

    leg: Range = Range(15.0, 50.0, "m", "leg length")
    turn: Range = Range(0.0, 90.0, "deg", "heading change at a corner, either sign")
    top_speed: Range = Range(1.5, 5.0, "m/s", "top speed (v_T is the fastest leg's, at most it)")
    leg_speed: Range = Range(0.1, 1.0, "x top speed", "each leg's speed")
    stop: Chance = Chance(0.4, "the target stops at a waypoint")
    stop_time: Range = Range(2.0, 10.0, "s", "how long it stands")
    max_accel: Range = Range(0.3, 2.0, "m/s^2", "max_accel")


COMMON, SMOOTH, SHARP, STOPS = Common(), Smooth(), Sharp(), Stops()
MOTION_FAMILIES = ("smooth", "sharp", "stops")
#: The table, by family (``mixed`` draws one of the three per file, then as it does).
TABLE: tuple[tuple[str, object], ...] = (
    ("every family", COMMON),
    ("smooth", SMOOTH),
    ("sharp", SHARP),
    ("stops", STOPS),
)
#: The duration: DURATION_MARGIN x the worst-case capture time plus DURATION_SLACK, rounded up
#: to DURATION_ROUNDING (docs/usage.md "Scenario families").
DURATION_MARGIN = 1.25
DURATION_SLACK = 15.0  # s
DURATION_ROUNDING = 10.0  # s
LATENCY_SAMPLES = 3  # the capture radius is at least v_T (n + LATENCY_SAMPLES) T_s
MAX_DELAY_SECONDS = 0.5  # n T_s at most this
TARGET_CLEARANCE = 15.0  # m: the target's path keeps this far from the observer ...
TARGET_CLEARANCE_FRACTION = 0.3  # ... and this fraction of its start distance
SENSOR_CLEARANCE = 10.0  # m: a sensor (but one at the observer) this far from the target's path
ROBOT_CLEARANCE = 5.0  # m: and this far from the robot's start
ROBOT_ALONG_FRACTION = 0.25  # the robot starts at most this fraction of r_T along the LOS


def markdown_table() -> str:
    """Every row of ``TABLE`` as markdown: family, value, range, unit, what."""
    lines = ["| family | value | range | unit | what |", "|---|---|---|---|---|"]
    for family, group in TABLE:
        for f in fields(group):  # type: ignore[arg-type]
            row = getattr(group, f.name)
            lines.append(f"| {family} | `{f.name}` | {row.text()} | {row.unit} | {row.what} |")
    lines.append(
        f"| mixed | `family` | one of {', '.join(MOTION_FAMILIES)} |  | drawn in every family's "
        "stream, so file i of mixed is file i of the family drawn |"
    )
    return "\n".join(lines)
