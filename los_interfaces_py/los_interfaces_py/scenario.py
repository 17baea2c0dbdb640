"""Scenario files: one YAML file per experiment, loaded into frozen dataclasses.

A scenario holds everything one run needs: sample time, geometry, target motion, robot,
sensors, estimation settings, guidance settings and the command delay. Every key is
checked: an unknown key, a missing required key or an invalid value raises
:class:`ScenarioError` whose message names the dotted key (``sensors[1].sigma_range``).

The paper's examples ship with the package (``list_bundled()``, ``load("6.2a")``), and so do
the project's own hard cases, named by their file (``list_own()``, ``load("hard_zigzag")``).
Each file has a ``provenance`` mapping that marks every value as ``paper`` (given in Feng et
al. 2018, Section 6) or ``chosen`` (left open by the paper and chosen here).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field, replace
from importlib import resources
from pathlib import Path
from typing import Any

import yaml

from los_interfaces_py import timebase

BUNDLED_PACKAGE = "los_interfaces_py"
BUNDLED_FOLDER = "scenarios"
DEFAULT_SCENARIO = "6.2a"
OWN_PREFIX = "hard_"  # the project's own bundled cases: scenarios/hard_<name>.yaml
#: The chi-square gate on each [range, bearing] innovation y^T S^-1 y (2 dof) is off by default
#: (0). The NCV filters are too confident for a gate where the model does not follow the motion:
#: at 18.4 (chi2(2) at 99.99 %) 6.4 captured in 27 of 50 runs; at 100 (about 10 sigma) 6.2a
#: with its noise floors (0.01 m, 1e-4 rad) and a one-sample command hold gated 6011
#: measurements and missed. ``RECOMMENDED_INNOVATION_GATE`` rejects a 50-sigma outlier
#: (y^T S^-1 y ~ 2500) and gated nothing in 50 runs each of 6.3a and 6.4 (noisy sensors).
#: The chi-square gate is on by default at the GATE_PROBABILITY quantile of chi2(2): a
#: consistent filter rejects 1 measurement in 10,000 of a sensor that is right.
GATE_PROBABILITY = 0.9999
DEFAULT_INNOVATION_GATE = 18.420680743952367  # scipy.stats.chi2.ppf(GATE_PROBABILITY, 2)
RECOMMENDED_INNOVATION_GATE = 100.0  # a looser gate, for filters that are not consistent
#: The sensors' health monitor (observer/core/health.py) is on by default: a sensor is left out
#: of the fusion when the mean normalised innovation of its last HEALTH_WINDOW reports exceeds
#: the chi2(2 W) / W quantile at HEALTH_PROBABILITY, and taken back at or below the quantile at
#: HEALTH_RECOVERY_PROBABILITY. A window of 0 turns it off (the paper's scenario files).
HEALTH_WINDOW = 20
HEALTH_PROBABILITY = 0.9999
HEALTH_RECOVERY_PROBABILITY = 0.99
MAX_HEALTH_WINDOW = 1000
FUSION_RULES = ("scalar", "diagonal", "matrix")
TARGET_MODELS = ("ncv", "imm")  # the paper's NCV model (29), or an IMM of NCV and coordinated turn
ROBOT_MODELS = (
    "ncv",
    "commanded",
)  # NCV, or the robot's kinematics under the commands sent (known input)
COMPENSATIONS = ("full", "adaptive")  # the target's n-step prediction (40)-(41) whole, or weighted
#: The default estimator's delay compensation: the one that measures best over the bundled
#: noisy scenarios at n in {1, 2, 3, 5, 10} (docs/evaluation.md); the paper's files pin full.
DEFAULT_COMPENSATION = "adaptive"
PROVENANCE_VALUES = ("paper", "chosen")


class ScenarioError(ValueError):
    """A scenario file or mapping is invalid; the message names the offending key."""


# --------------------------------------------------------------------------- converters
_REQUIRED = object()


def _float(key: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ScenarioError(f"{key}: expected a number, got {value!r}")
    try:
        value = float(value)
    except OverflowError:
        raise ScenarioError(f"{key}: number out of range") from None
    if not math.isfinite(value):
        raise ScenarioError(f"{key}: must be finite, got {value!r}")
    return value


def _positive(key: str, value: Any) -> float:
    value = _float(key, value)
    if value <= 0.0:
        raise ScenarioError(f"{key}: must be > 0, got {value!r}")
    return value


def _non_negative(key: str, value: Any) -> float:
    value = _float(key, value)
    if value < 0.0:
        raise ScenarioError(f"{key}: must be >= 0, got {value!r}")
    return value


def _optional_positive(key: str, value: Any) -> float | None:
    return None if value is None else _positive(key, value)


def _int_non_negative(key: str, value: Any) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value < 0:
        raise ScenarioError(f"{key}: expected an integer >= 0, got {value!r}")
    return int(value)


def _health_window(key: str, value: Any) -> int:
    value = _int_non_negative(key, value)
    if value > MAX_HEALTH_WINDOW:
        raise ScenarioError(f"{key}: at most {MAX_HEALTH_WINDOW} reports, got {value!r}")
    return value


def _open_probability(key: str, value: Any) -> float:
    value = _float(key, value)
    if not 0.0 < value < 1.0:
        raise ScenarioError(f"{key}: must be in (0, 1), got {value!r}")
    return value


def _check_health(estimation: EstimationSpec) -> None:
    """The recovery quantile must lie below the exclusion one (the hysteresis)."""
    if not estimation.health_recovery_probability < estimation.health_probability:
        raise ScenarioError(
            f"estimation.health_recovery_probability: must be below "
            f"health_probability = {estimation.health_probability!r}, got "
            f"{estimation.health_recovery_probability!r}"
        )


def _bool(key: str, value: Any) -> bool:
    if not isinstance(value, bool):
        raise ScenarioError(f"{key}: expected true or false, got {value!r}")
    return value


def _str(key: str, value: Any) -> str:
    if not isinstance(value, str) or not value:
        raise ScenarioError(f"{key}: expected a non-empty string, got {value!r}")
    return value


def _point(key: str, value: Any) -> tuple[float, float]:
    if not isinstance(value, (list, tuple)) or len(value) != 2:
        raise ScenarioError(f"{key}: expected [x, y], got {value!r}")
    return (_float(f"{key}[0]", value[0]), _float(f"{key}[1]", value[1]))


def _points(key: str, value: Any) -> tuple[tuple[float, float], ...]:
    if not isinstance(value, (list, tuple)) or len(value) < 2:
        raise ScenarioError(f"{key}: expected a list of at least two [x, y] points, got {value!r}")
    return tuple(_point(f"{key}[{i}]", p) for i, p in enumerate(value))


def _choice(*options: str) -> Callable[[str, Any], str]:
    def convert(key: str, value: Any) -> str:
        if value not in options:
            raise ScenarioError(f"{key}: expected one of {', '.join(options)}, got {value!r}")
        return value

    return convert


def _section(key: str, raw: Any, fields: Mapping[str, tuple[Callable, Any]]) -> dict[str, Any]:
    """Convert one mapping: reject unknown keys, fill defaults, convert every value."""
    if raw is None:
        raw = {}
    if not isinstance(raw, Mapping):
        raise ScenarioError(f"{key or 'scenario'}: expected a mapping, got {type(raw).__name__}")
    prefix = f"{key}." if key else ""
    unknown = sorted(set(map(str, raw)) - set(fields))
    if unknown:
        raise ScenarioError(
            f"{prefix}{unknown[0]}: unknown key (allowed: {', '.join(sorted(fields))})"
        )
    out = {}
    for name, (convert, default) in fields.items():
        if name in raw:
            out[name] = convert(prefix + name, raw[name])
        elif default is _REQUIRED:
            raise ScenarioError(f"{prefix}{name}: required key is missing")
        else:
            out[name] = default
    return out


# --------------------------------------------------------------------------- dataclasses
#: Target motion models and their parameters; los_target_sim.core.motion builds each.
MOTION_FIELDS: dict[str, dict[str, tuple[Callable, Any]]] = {
    "circle": {
        "centre": (_point, _REQUIRED),
        "radius": (_positive, _REQUIRED),
        "initial_phase": (_float, _REQUIRED),
        "clockwise": (_bool, _REQUIRED),
        "speed": (_positive, _REQUIRED),
    },
    "time_varying_heading": {
        "start": (_point, _REQUIRED),
        "speed": (_positive, _REQUIRED),
        "heading0": (_float, _REQUIRED),
        "amplitude": (_float, 0.0),
        "angular_frequency": (_float, 0.0),
        "heading_rate": (_float, 0.0),
    },
    "straight": {
        "start": (_point, _REQUIRED),
        "heading": (_float, _REQUIRED),
        "speed": (_positive, _REQUIRED),
    },
    "waypoints": {
        "points": (_points, _REQUIRED),
        "speed": (_positive, _REQUIRED),
    },
}


@dataclass(frozen=True)
class MotionSpec:
    """A target motion model: ``type`` is a key of MOTION_FIELDS, ``params`` its values."""

    type: str
    params: Mapping[str, Any]

    @property
    def speed(self) -> float:
        return float(self.params["speed"])

    @property
    def start_position(self) -> tuple[float, float]:
        """Target position at t = 0."""
        if self.type == "circle":
            cx, cy = self.params["centre"]
            phase, radius = self.params["initial_phase"], self.params["radius"]
            return (cx + radius * math.cos(phase), cy + radius * math.sin(phase))
        if self.type == "waypoints":
            return self.params["points"][0]
        return self.params["start"]


@dataclass(frozen=True)
class TargetSpec:
    motion: MotionSpec
    process_noise_std: float  # filter's white-acceleration std for the target track [m/s^2]


@dataclass(frozen=True)
class RobotSpec:
    start: tuple[float, float]
    speed: float  # v_R [m/s], negative allowed (law (26))
    initial_heading: float | None  # [rad]; None: along the initial LOS (law's own choice)
    max_turn_rate: float | None  # [rad/s]; None: no limit (the paper's robot)
    process_noise_std: float  # filter's white-acceleration std for the robot track


@dataclass(frozen=True)
class SensorSpec:
    name: str
    position: tuple[float, float]
    sigma_range: float  # [m]
    sigma_bearing: float  # [rad]
    rate: float  # [Hz]; its period must be a whole number of sample times
    seed: int


@dataclass(frozen=True)
class EstimationSpec:
    initial_velocity_std: float  # prior std of each velocity component at track start [m/s]
    min_sigma_range: float  # floor on the filter's range std (noise-free sensors) [m]
    min_sigma_bearing: float  # floor on the filter's bearing std [rad]
    innovation_gate: float = (
        DEFAULT_INNOVATION_GATE  # chi-square gate on each [range, bearing] innovation; 0 = off
    )
    fusion: str = "matrix"  # one of FUSION_RULES (the paper's is "scalar")
    target_model: str = "imm"  # one of TARGET_MODELS (the paper's is "ncv")
    robot_model: str = "commanded"  # one of ROBOT_MODELS (the paper's is "ncv")
    turn_rate_std: float = 0.05  # the CT model's turn-rate random walk [rad/s^2]
    mode_sojourn: float = 10.0  # mean time the IMM's target stays in one model [s]
    initial_turn_rate_std: float = 0.1  # the turn-rate prior of a new track [rad/s]
    imm_accel_std: float | None = (
        None  # the IMM models' white acceleration [m/s^2]; None: target's
    )
    commanded_accel_std: float = 0.3  # the commanded robot model's white acceleration [m/s^2]
    delay_compensation: str = DEFAULT_COMPENSATION  # one of COMPENSATIONS (the paper's: full)
    health_window: int = HEALTH_WINDOW  # reports per health window; 0 = no health monitor
    health_probability: float = HEALTH_PROBABILITY  # left out above this quantile
    health_recovery_probability: float = HEALTH_RECOVERY_PROBABILITY  # back at or below this


#: The estimator of a scenario file that does not choose one: consistent filters, then gated.
DEFAULT_ESTIMATOR: dict[str, Any] = {
    "fusion": "matrix",
    "target_model": "imm",
    "robot_model": "commanded",
    "innovation_gate": DEFAULT_INNOVATION_GATE,
    "health_window": HEALTH_WINDOW,
    "delay_compensation": DEFAULT_COMPENSATION,
}


@dataclass(frozen=True)
class GuidanceSpec:
    source: str  # "fused": estimates (38)-(39); "truth": ideal state feedback
    correction_gain: float  # k in sigma_R' = sigma_T' + k (sigma_T - sigma_R); 0 = paper


@dataclass(frozen=True)
class DelaySpec:
    steps: int  # n: a command computed at t_k takes effect at t_{k+n}
    predictor: bool  # evaluate the law at t_{k+n} with the n-step predictor (40)-(43)


@dataclass(frozen=True)
class Scenario:
    name: str
    description: str
    sample_time: float
    duration: float
    capture_radius: float
    observer: tuple[float, float]
    target: TargetSpec
    robot: RobotSpec
    sensors: tuple[SensorSpec, ...]
    estimation: EstimationSpec
    guidance: GuidanceSpec
    delay: DelaySpec
    provenance: Mapping[str, str] = field(default_factory=dict)

    @property
    def steps(self) -> int:
        """Number of sample steps within ``duration``."""
        return int(math.floor(self.duration / self.sample_time + 1e-9))

    def sensor_period_steps(self, sensor: SensorSpec) -> int:
        """A sensor reports every this many sample steps (``timebase.period_steps``)."""
        return timebase.period_steps(sensor.rate, self.sample_time)

    @property
    def robot_initial_heading(self) -> float:
        """robot.initial_heading, or by default along the initial LOS (outward for either sign
        of v_R)."""
        if self.robot.initial_heading is not None:
            return self.robot.initial_heading
        tx, ty = self.target.motion.start_position
        sigma0 = math.atan2(ty - self.observer[1], tx - self.observer[0])
        return sigma0 if self.robot.speed > 0 else sigma0 + math.pi

    def with_overrides(self, **changes: Any) -> Scenario:
        """A copy with top-level fields replaced (nested specs via dataclasses.replace)."""
        return replace(self, **changes)

    def with_estimation(self, **changes: Any) -> Scenario:
        """A copy with estimation settings replaced, checked as the loader checks them
        (ScenarioError naming the key)."""
        for key, choices in (
            ("fusion", FUSION_RULES),
            ("target_model", TARGET_MODELS),
            ("robot_model", ROBOT_MODELS),
            ("delay_compensation", COMPENSATIONS),
        ):
            if key in changes and changes[key] not in choices:
                raise ScenarioError(
                    f"estimation.{key}: expected one of {', '.join(choices)}, got {changes[key]!r}"
                )
        unknown = sorted(set(changes) - set(EstimationSpec.__dataclass_fields__))
        if unknown:
            raise ScenarioError(f"estimation.{unknown[0]}: unknown key")
        estimation = replace(self.estimation, **changes)
        for key, check in (
            ("health_window", _health_window),
            ("health_probability", _open_probability),
            ("health_recovery_probability", _open_probability),
        ):
            if key in changes:
                check(f"estimation.{key}", changes[key])
        _check_health(estimation)
        return replace(self, estimation=estimation)

    def with_default_estimator(self) -> Scenario:
        """This scenario with the project's default estimator (``DEFAULT_ESTIMATOR``) in place
        of its own: how the paper's scenarios are evaluated beyond the paper."""
        return self.with_estimation(**DEFAULT_ESTIMATOR)


# --------------------------------------------------------------------------- loading
def _scenario_from_mapping(raw: Any) -> Scenario:
    top = _section(
        "",
        raw,
        {
            "name": (_str, _REQUIRED),
            "description": (_str, ""),
            "sample_time": (_positive, _REQUIRED),
            "duration": (_positive, _REQUIRED),
            "capture_radius": (_positive, _REQUIRED),
            "observer": (lambda k, v: v, _REQUIRED),
            "target": (lambda k, v: v, _REQUIRED),
            "robot": (lambda k, v: v, _REQUIRED),
            "sensors": (lambda k, v: v, _REQUIRED),
            "estimation": (lambda k, v: v, None),
            "guidance": (lambda k, v: v, None),
            "delay": (lambda k, v: v, None),
            "provenance": (lambda k, v: v, None),
        },
    )
    observer = _section("observer", top["observer"], {"position": (_point, _REQUIRED)})

    target_raw = _section(
        "target",
        top["target"],
        {
            "motion": (lambda k, v: v, _REQUIRED),
            "process_noise_std": (_non_negative, 0.1),
        },
    )
    motion_raw = target_raw["motion"]
    if not isinstance(motion_raw, Mapping) or "type" not in motion_raw:
        raise ScenarioError(
            f"target.motion.type: required key is missing (one of {', '.join(MOTION_FIELDS)})"
        )
    motion_type = _choice(*MOTION_FIELDS)("target.motion.type", motion_raw["type"])
    motion_params = _section(
        "target.motion",
        {k: v for k, v in motion_raw.items() if k != "type"},
        MOTION_FIELDS[motion_type],
    )
    target = TargetSpec(MotionSpec(motion_type, motion_params), target_raw["process_noise_std"])

    robot_raw = _section(
        "robot",
        top["robot"],
        {
            "start": (_point, _REQUIRED),
            "speed": (_float, _REQUIRED),
            "initial_heading": (lambda k, v: None if v is None else _float(k, v), None),
            "max_turn_rate": (_optional_positive, None),
            "process_noise_std": (_non_negative, 0.5),
        },
    )
    robot = RobotSpec(**robot_raw)

    sensors_raw = top["sensors"]
    if not isinstance(sensors_raw, list) or not sensors_raw:
        raise ScenarioError("sensors: expected a non-empty list of sensors")
    sensors = []
    for i, sensor_raw in enumerate(sensors_raw):
        values = _section(
            f"sensors[{i}]",
            sensor_raw,
            {
                "name": (_str, f"sensor_{i + 1}"),
                "position": (_point, _REQUIRED),
                "sigma_range": (_non_negative, _REQUIRED),
                "sigma_bearing": (_non_negative, _REQUIRED),
                "rate": (_positive, None),
                "seed": (_int_non_negative, i + 1),
            },
        )
        if values["rate"] is None:
            values["rate"] = 1.0 / top["sample_time"]
        sensors.append(SensorSpec(**values))

    estimation = EstimationSpec(
        **_section(
            "estimation",
            top["estimation"],
            {
                "initial_velocity_std": (_positive, 10.0),
                "min_sigma_range": (_positive, 0.01),
                "min_sigma_bearing": (_positive, 1e-4),
                "innovation_gate": (_non_negative, DEFAULT_INNOVATION_GATE),
                "fusion": (_choice(*FUSION_RULES), "matrix"),
                "target_model": (_choice(*TARGET_MODELS), "imm"),
                "robot_model": (_choice(*ROBOT_MODELS), "commanded"),
                "turn_rate_std": (_positive, 0.05),
                "mode_sojourn": (_positive, 10.0),
                "initial_turn_rate_std": (_positive, 0.1),
                "imm_accel_std": (_optional_positive, None),
                "commanded_accel_std": (_positive, 0.3),
                "delay_compensation": (_choice(*COMPENSATIONS), DEFAULT_COMPENSATION),
                "health_window": (_health_window, HEALTH_WINDOW),
                "health_probability": (_open_probability, HEALTH_PROBABILITY),
                "health_recovery_probability": (_open_probability, HEALTH_RECOVERY_PROBABILITY),
            },
        )
    )
    _check_health(estimation)
    guidance = GuidanceSpec(
        **_section(
            "guidance",
            top["guidance"],
            {
                "source": (_choice("fused", "truth"), "fused"),
                "correction_gain": (_non_negative, 0.0),
            },
        )
    )
    delay = DelaySpec(
        **_section(
            "delay",
            top["delay"],
            {
                "steps": (_int_non_negative, 0),
                "predictor": (_bool, True),
            },
        )
    )

    provenance_raw = top["provenance"] or {}
    if not isinstance(provenance_raw, Mapping):
        raise ScenarioError("provenance: expected a mapping of dotted key -> paper | chosen")
    provenance = {}
    for key, origin in provenance_raw.items():
        if origin not in PROVENANCE_VALUES:
            raise ScenarioError(f"provenance.{key}: expected paper or chosen, got {origin!r}")
        provenance[str(key)] = origin

    scenario = Scenario(
        name=top["name"],
        description=top["description"],
        sample_time=top["sample_time"],
        duration=top["duration"],
        capture_radius=top["capture_radius"],
        observer=observer["position"],
        target=target,
        robot=robot,
        sensors=tuple(sensors),
        estimation=estimation,
        guidance=guidance,
        delay=delay,
        provenance=provenance,
    )
    validate(scenario)
    stray_marks = [key for key in provenance if key not in leaf_keys(raw)]
    if stray_marks:
        raise ScenarioError(f"provenance.{stray_marks[0]}: names no key of this scenario")
    return scenario


def validate(scenario: Scenario) -> None:
    """Cross-field checks (the paper's assumptions); raises ScenarioError naming the key."""
    names = [s.name for s in scenario.sensors]
    if len(set(names)) != len(names):
        raise ScenarioError(f"sensors: names must be unique, got {names}")
    if scenario.robot.speed == 0.0:
        raise ScenarioError("robot.speed: must be non-zero (Assumption 3.1: |v_R| > v_T > 0)")
    v_target = scenario.target.motion.speed
    if abs(scenario.robot.speed) <= v_target:
        raise ScenarioError(
            f"robot.speed: |v_R| = {abs(scenario.robot.speed)} must exceed the target speed "
            f"v_T = {v_target} (Assumption 3.1)"
        )
    problem = timebase.sample_time_problem(scenario.sample_time)
    if problem:
        raise ScenarioError(f"sample_time: {problem}")
    if not math.isfinite(scenario.duration / scenario.sample_time):
        raise ScenarioError(
            f"duration: {scenario.duration} s is too many sample times of "
            f"{scenario.sample_time} s to count"
        )
    for i, sensor in enumerate(scenario.sensors):
        if not timebase.sensor_period(sensor.rate, scenario.sample_time) <= max(scenario.steps, 1):
            raise ScenarioError(
                f"sensors[{i}].rate: {sensor.rate} Hz reports less than once within duration"
            )
        try:
            timebase.period_steps(sensor.rate, scenario.sample_time)
        except timebase.TimeBaseError as error:
            raise ScenarioError(f"sensors[{i}].rate: {error}") from None
    r_robot = math.dist(scenario.robot.start, scenario.observer)
    r_target = math.dist(scenario.target.motion.start_position, scenario.observer)
    if r_robot >= r_target:
        raise ScenarioError(
            f"robot.start: the robot must start nearer the observer than the target "
            f"(r_R = {r_robot:.3f} m >= r_T = {r_target:.3f} m)"
        )


def leaf_keys(raw: Any, prefix: str = "") -> list[str]:
    """Dotted keys of every leaf of a raw scenario mapping (lists count as leaves)."""
    if not isinstance(raw, Mapping):
        return [prefix] if prefix else []
    keys = []
    for key, value in raw.items():
        if not prefix and key == "provenance":
            continue
        dotted = f"{prefix}.{key}" if prefix else str(key)
        keys.extend(leaf_keys(value, dotted) if isinstance(value, Mapping) else [dotted])
    return keys


def from_mapping(raw: Any, source: str = "<mapping>") -> Scenario:
    """Build a Scenario from an already-parsed mapping."""
    try:
        return _scenario_from_mapping(raw)
    except ScenarioError as error:
        raise ScenarioError(f"scenario {source}: {error}") from None


def bundled_path(name: str) -> Path:
    """Path of a bundled scenario: ``6.2a`` -> .../scenarios/paper_6_2a.yaml; one of the
    project's own cases by its file's stem: ``hard_zigzag`` -> .../scenarios/hard_zigzag.yaml."""
    own = name.startswith(OWN_PREFIX) and name.replace("_", "").isalnum()
    stem = name if own else "paper_" + name.replace(".", "_").replace("-", "_")
    path = Path(str(resources.files(BUNDLED_PACKAGE).joinpath(BUNDLED_FOLDER, f"{stem}.yaml")))
    if not path.is_file():
        raise ScenarioError(
            f"scenario {name!r}: not a file and not a bundled scenario "
            f"(bundled: {', '.join(list_bundled() + list_own())})"
        )
    return path


def list_bundled() -> list[str]:
    """Names of the bundled paper scenarios, sorted: ['6.1ccw', '6.1cw', '6.2a', ...]."""
    folder = resources.files(BUNDLED_PACKAGE).joinpath(BUNDLED_FOLDER)
    names = []
    for entry in sorted(folder.iterdir(), key=lambda e: e.name):
        if entry.name.startswith("paper_") and entry.name.endswith(".yaml"):
            names.append(entry.name[len("paper_") : -len(".yaml")].replace("_", ".", 1))
    return names


def list_own() -> list[str]:
    """Names of the project's own bundled cases (``scenarios/hard_*.yaml``, every value
    ``chosen``), sorted: ['hard_long_delay', 'hard_unequal_sensors', 'hard_zigzag']."""
    folder = resources.files(BUNDLED_PACKAGE).joinpath(BUNDLED_FOLDER)
    return sorted(
        entry.name[: -len(".yaml")]
        for entry in folder.iterdir()
        if entry.name.startswith(OWN_PREFIX) and entry.name.endswith(".yaml")
    )


def _yaml_problem(error: yaml.YAMLError) -> str:
    """A YAML parse error on one line: ``while parsing ... at line 2, column 14: expected ...``."""
    parts = []
    for text, mark in (
        (getattr(error, "context", None), getattr(error, "context_mark", None)),
        (getattr(error, "problem", None), getattr(error, "problem_mark", None)),
    ):
        if text:
            parts.append(
                f"{text} at line {mark.line + 1}, column {mark.column + 1}" if mark else text
            )
    return ": ".join(parts) if parts else " ".join(str(error).split())


def load(name_or_path: str | Path) -> Scenario:
    """Load a scenario from a YAML file path or by bundled name (``6.2a``)."""
    path = Path(name_or_path)
    if not path.is_file():
        path = bundled_path(str(name_or_path))
    try:
        raw = yaml.safe_load(path.read_text())
    except yaml.YAMLError as error:
        raise ScenarioError(f"scenario {path}: not valid YAML: {_yaml_problem(error)}") from None
    except (OSError, UnicodeDecodeError) as error:
        raise ScenarioError(f"scenario {path}: cannot be read: {error}") from None
    return from_mapping(raw, str(path))
