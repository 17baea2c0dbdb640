"""One generated scenario: file ``index`` of a family under a seed (pure, numpy).

The draws come from ``np.random.default_rng([seed, index])`` in a fixed order: the geometry,
robot, sensors' kinds, noise and rates, the delay and ``mixed``'s choice of family first (the
same for every family at one seed and index), then the target motion, and last the sensors'
places (they keep clear of the target's path) and the process noise. So a file depends only on
(family, seed, index), and file i of ``mixed`` is file i of the family it chose but for its
name and description.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import yaml

from los_interfaces_py import scenario as scenarios
from los_interfaces_py import timebase
from los_interfaces_py.family import ranges
from los_interfaces_py.family.motions import Geometry, Motion, Point, draw_motion, segment_distance
from los_interfaces_py.family.ranges import COMMON, MOTION_FAMILIES

FAMILIES = (*MOTION_FAMILIES, "mixed")
KINDS = ("radar", "camera", "beacon")
CORRECTION_GAIN = 0.5  # 1/s: the files' guidance.correction_gain (as the bundled hard cases)
PLACE_TRIES = 50


class FamilyError(ValueError):
    """A family, seed or index that cannot be generated; the message says which."""


@dataclass(frozen=True)
class GeneratedScenario:
    """One generated scenario file: its name (the file's stem), family (``motion_family``:
    the one ``mixed`` chose), seed, index and YAML text."""

    name: str
    family: str
    motion_family: str
    seed: int
    index: int
    text: str

    @property
    def file_name(self) -> str:
        return f"{self.name}.yaml"


@dataclass(frozen=True)
class SensorDraw:
    """A sensor's kind, noise and rate, drawn before its place."""

    kind: str
    sigma_range: float
    sigma_bearing: float
    rate: float


@dataclass(frozen=True)
class Layout:
    """The draws every family shares (at one seed and index)."""

    sample_time: float
    observer: Point
    target_start: Point
    target_distance: float
    robot_start: Point
    speed_ratio: float
    reverse: bool
    capture_radius: float
    sensors: tuple[SensorDraw, ...]
    at_observer: bool
    delay: int
    mixed_pick: str  # the motion family ``mixed`` takes (drawn for every family)


def round_sig(value: float, digits: int = 3) -> float:
    """``value`` to ``digits`` significant digits."""
    if value == 0.0:
        return 0.0
    return round(value, digits - 1 - int(math.floor(math.log10(abs(value)))))


def _polar(origin: Point, distance: float, bearing: float) -> Point:
    return (
        round(origin[0] + distance * math.cos(bearing), 2),
        round(origin[1] + distance * math.sin(bearing), 2),
    )


def _rates(rng: np.random.Generator, count: int, sample_time: float) -> list[float]:
    """``count`` rates whose period is a whole number of samples, unequal while they last."""
    allowed = []
    for rate in COMMON.rate.values:
        try:
            timebase.period_steps(rate, sample_time)
        except timebase.TimeBaseError:
            continue
        allowed.append(rate)
    order = [allowed[int(k)] for k in rng.permutation(len(allowed))]
    return [
        order[j] if j < len(order) else allowed[int(rng.integers(len(allowed)))]
        for j in range(count)
    ]


def _sensor_draws(rng: np.random.Generator, sample_time: float) -> tuple[SensorDraw, ...]:
    """One to five sensors' kinds (a radar and a camera among any two), noise and rates."""
    count = int(COMMON.sensors.draw(rng))
    kinds = (
        [KINDS[int(rng.integers(len(KINDS)))]]
        if count == 1
        else [
            "radar",
            "camera",
            *(KINDS[int(k)] for k in rng.integers(len(KINDS), size=count - 2)),
        ]
    )
    kinds = [kinds[int(k)] for k in rng.permutation(count)]
    rates = _rates(rng, count, sample_time)
    draws = []
    for kind, rate in zip(kinds, rates):
        sigma_range = getattr(COMMON, f"{kind}_range").draw(rng)
        sigma_bearing = getattr(COMMON, f"{kind}_bearing").draw(rng)
        draws.append(SensorDraw(kind, round_sig(sigma_range), round_sig(sigma_bearing), rate))
    return tuple(draws)


def draw_layout(rng: np.random.Generator) -> Layout:
    """The shared draws, in their fixed order."""
    sample_time = COMMON.sample_time.draw(rng)
    observer = (round(COMMON.observer.draw(rng), 2), round(COMMON.observer.draw(rng), 2))
    distance = COMMON.target_distance.draw(rng)
    bearing = math.radians(COMMON.target_bearing.draw(rng))
    along = min(COMMON.robot_along.draw(rng), ranges.ROBOT_ALONG_FRACTION * distance)
    across = COMMON.robot_across.draw(rng) * distance
    speed_ratio = COMMON.speed_ratio.draw(rng)
    reverse = COMMON.reverse.draw(rng)
    capture_radius = round(COMMON.capture_radius.draw(rng), 1)
    sensors = _sensor_draws(rng, sample_time)
    at_observer = COMMON.at_observer.draw(rng)
    max_delay = min(int(COMMON.delay.high), int(ranges.MAX_DELAY_SECONDS / sample_time + 1e-9))
    delay = int(rng.integers(int(COMMON.delay.low), max_delay + 1))
    mixed_pick = MOTION_FAMILIES[int(rng.integers(len(MOTION_FAMILIES)))]
    return Layout(
        sample_time=sample_time,
        observer=observer,
        target_start=_polar(observer, distance, bearing),
        target_distance=distance,
        robot_start=_polar(_polar(observer, along, bearing), across, bearing + 0.5 * math.pi),
        speed_ratio=speed_ratio,
        reverse=reverse,
        capture_radius=capture_radius,
        sensors=sensors,
        at_observer=at_observer,
        delay=delay,
        mixed_pick=mixed_pick,
    )


def robot_speed(layout: Layout, top_speed: float) -> float:
    """v_R: the ratio times the target's top speed, signed, above it after rounding."""
    speed = max(round(layout.speed_ratio * top_speed, 2), round(top_speed + 0.01, 2))
    return -speed if layout.reverse else speed


def duration(layout: Layout, top_speed: float) -> float:
    """Long enough for the law on the true states to capture: the robot closes on the target
    along the line of sight at abs(v_R) - v_T at the least (the target running straight away at
    its top speed), after the delay's wait; DURATION_MARGIN times that plus DURATION_SLACK,
    rounded up to DURATION_ROUNDING."""
    gap = math.dist(layout.target_start, layout.observer) - math.dist(
        layout.robot_start, layout.observer
    )
    closing = abs(robot_speed(layout, top_speed)) - top_speed
    worst = gap / closing + layout.delay * layout.sample_time
    total = ranges.DURATION_MARGIN * worst + ranges.DURATION_SLACK
    return ranges.DURATION_ROUNDING * math.ceil(total / ranges.DURATION_ROUNDING)


def capture_radius(layout: Layout, top_speed: float) -> float:
    """The drawn radius, but at least v_T (n + LATENCY_SAMPLES) T_s, rounded up to 0.1 m: the
    law's one-sample hold and the delay leave the robot about the target's travel in that time
    off a manoeuvring target's line of sight, and below it even the law on the true states can
    pass the target by."""
    latency = (layout.delay + ranges.LATENCY_SAMPLES) * layout.sample_time
    floor = math.ceil(10.0 * top_speed * latency - 1e-9) / 10.0
    return max(layout.capture_radius, floor)


def geometry_for(layout: Layout, top_speed: float) -> Geometry:
    clearance = max(
        ranges.TARGET_CLEARANCE, ranges.TARGET_CLEARANCE_FRACTION * layout.target_distance
    )
    return Geometry(layout.observer, layout.target_start, duration(layout, top_speed), clearance)


def _clearance(place: Point, layout: Layout, motion: Motion) -> float:
    """How far a sensor place is from the target's path and the robot's start, each over its
    required clearance (>= 1 where both are kept)."""
    return min(
        segment_distance(place, motion.path) / ranges.SENSOR_CLEARANCE,
        math.dist(place, layout.robot_start) / ranges.ROBOT_CLEARANCE,
    )


def sensor_places(rng: np.random.Generator, layout: Layout, motion: Motion) -> list[Point]:
    """Each sensor's place: the first at the observer when so drawn, the others around it
    clear of the target's path and the robot's start (after PLACE_TRIES: the clearest)."""
    places: list[Point] = []
    for j in range(len(layout.sensors)):
        if j == 0 and layout.at_observer:
            places.append(layout.observer)
            continue
        best: tuple[float, Point] | None = None
        for _ in range(PLACE_TRIES):
            distance = COMMON.sensor_distance.draw(rng) * layout.target_distance
            place = _polar(layout.observer, distance, float(rng.uniform(-math.pi, math.pi)))
            score = _clearance(place, layout, motion)
            if best is None or score > best[0]:
                best = (score, place)
            if score >= 1.0:
                break
        assert best is not None
        places.append(best[1])
    return places


def sensor_mappings(layout: Layout, places: list[Point]) -> list[dict[str, Any]]:
    return [
        {
            "name": f"{draw.kind}_{j + 1}",
            "position": list(place),
            "sigma_range": draw.sigma_range,
            "sigma_bearing": draw.sigma_bearing,
            "rate": draw.rate,
            "seed": j + 1,
        }
        for j, (draw, place) in enumerate(zip(layout.sensors, places))
    ]


def _target(rng: np.random.Generator, motion: Motion) -> dict[str, Any]:
    """target: the motion, and in some files a user's guess of the process noise."""
    target: dict[str, Any] = {"motion": motion.mapping}
    if COMMON.noise_guess.draw(rng):
        guess = motion.typical_accel * COMMON.guess_factor.draw(rng)
        target["process_noise_std"] = max(round_sig(guess, 2), 0.01)
    return target


def _description(family: str, seed: int, index: int, chosen: str, motion: Motion) -> str:
    of = f" ({chosen})" if family != chosen else ""
    return (
        f"generated by los_scenario: family {family}{of}, seed {seed}, file {index}; "
        f"{motion.label}"
    )


def scenario_mapping(family: str, seed: int, index: int) -> tuple[dict[str, Any], str]:
    """The scenario file's mapping (no estimation section) and the motion family it has."""
    rng = np.random.default_rng([seed, index])
    layout = draw_layout(rng)
    chosen = layout.mixed_pick if family == "mixed" else family
    motion = draw_motion(rng, chosen, lambda top: geometry_for(layout, top))
    places = sensor_places(rng, layout, motion)
    mapping: dict[str, Any] = {
        "name": file_stem(family, seed, index),
        "description": _description(family, seed, index, chosen, motion),
        "sample_time": layout.sample_time,
        "duration": duration(layout, motion.top_speed),
        "capture_radius": capture_radius(layout, motion.top_speed),
        "observer": {"position": list(layout.observer)},
        "target": _target(rng, motion),
        "robot": {
            "start": list(layout.robot_start),
            "speed": robot_speed(layout, motion.top_speed),
        },
        "sensors": sensor_mappings(layout, places),
        "guidance": {"source": "fused", "correction_gain": CORRECTION_GAIN},
        "delay": {"steps": layout.delay, "predictor": True},
    }
    return mapping, chosen


def file_stem(family: str, seed: int, index: int) -> str:
    """``<family>_<seed>_<index>``: the file's stem and the scenario's name."""
    return f"{family}_{seed}_{index}"


def check(family: str, seed: int, index: int) -> None:
    """FamilyError for an unknown family or a negative seed or index."""
    if family not in FAMILIES:
        raise FamilyError(f"unknown family {family!r} (families: {', '.join(FAMILIES)})")
    for what, value in (("seed", seed), ("index", index)):
        if isinstance(value, bool) or not isinstance(value, int) or value < 0:
            raise FamilyError(f"{what} must be a whole number >= 0, got {value!r}")


def generate(family: str, seed: int, index: int) -> GeneratedScenario:
    """File ``index`` of ``family`` under ``seed``, checked by the scenario loader (a file it
    refused would be a bug here: ScenarioError)."""
    check(family, seed, index)
    mapping, chosen = scenario_mapping(family, seed, index)
    scenarios.from_mapping(mapping, source=file_stem(family, seed, index))
    header = (
        f"# Generated by `los_scenario generate {family} --seed {seed}`: file {index},\n"
        f"# drawn from numpy's default_rng([{seed}, {index}]). No estimation section.\n"
    )
    body = yaml.safe_dump(mapping, sort_keys=False, default_flow_style=None, width=100)
    return GeneratedScenario(mapping["name"], family, chosen, seed, index, header + body)


def generate_family(family: str, seed: int, count: int) -> list[GeneratedScenario]:
    """Files 0 .. count - 1 of ``family`` under ``seed`` (FamilyError for count < 1)."""
    if isinstance(count, bool) or not isinstance(count, int) or count < 1:
        raise FamilyError(f"count must be a whole number >= 1, got {count!r}")
    return [generate(family, seed, index) for index in range(count)]
