"""Scenario files: one YAML file per experiment, loaded into frozen dataclasses.

A scenario holds everything one run needs: sample time, geometry, target motion, robot,
sensors, estimation settings, guidance settings and the command delay. Every key is
checked: an unknown key, a missing required key or an invalid value raises
:class:`ScenarioError` whose message names the dotted key (``sensors[1].sigma_range``). A
file a scenario names (a trajectory's ``target.motion.file``) is resolved against the scenario
file's folder and held as an absolute path, and read and checked at load.

The paper's examples ship with the package (``list_bundled()``, ``load("6.2a")``), and so do
the project's own hard cases, named by their file (``list_own()``, ``load("hard_zigzag")``).
Each file has a ``provenance`` mapping that marks every value as ``paper`` (given in Feng et
al. 2018, Section 6) or ``chosen`` (left open by the paper and chosen here).
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from importlib import resources
from pathlib import Path
from typing import Any

import yaml

from los_interfaces_py import timebase, trajectory
from los_interfaces_py.settings import (
    EXPONENT_FLOAT,
    REQUIRED,
    Setting,
    SettingError,
    row,
    rows,
    setting,
)

BUNDLED_PACKAGE = "los_interfaces_py"
BUNDLED_FOLDER = "scenarios"
DEFAULT_SCENARIO = "6.2a"
OWN_PREFIX = "hard_"  # the project's own bundled cases: scenarios/hard_<name>.yaml
#: The chi-square gate on each [range, bearing] innovation y^T S^-1 y (2 dof) is on by default
#: at the GATE_PROBABILITY quantile of chi2(2): a consistent filter rejects 1 measurement in
#: 10,000 of a sensor that is right. ``RECOMMENDED_INNOVATION_GATE`` is a looser gate, for
#: filters that are not consistent: it rejects a 50-sigma outlier (y^T S^-1 y ~ 2500).
GATE_PROBABILITY = 0.9999
DEFAULT_INNOVATION_GATE = 18.420680743952367  # scipy.stats.chi2.ppf(GATE_PROBABILITY, 2)
RECOMMENDED_INNOVATION_GATE = 100.0
PROVENANCE_VALUES = ("paper", "chosen")


class ScenarioError(SettingError):
    """A scenario file or mapping is invalid; the message names the offending key."""


def _non_zero(value: float) -> str | None:
    return None if value != 0.0 else "must be non-zero (negative allowed), got 0.0"


# --------------------------------------------------------------------------- target motion
#: Target motion models and the rows of their parameters (``target.motion.*``);
#: los_target_sim.core.motion builds each, the target_sim node declares their union.
_START = Setting("position [x, y] at t = 0", kind="point", unit="m", node_default=[0.0, 0.0])
_SPEED = Setting("target speed v_T", unit="m/s", low=0.0, low_open=True, node_default=1.0)
MOTION_SETTINGS: dict[str, tuple[Setting, ...]] = {
    "circle": (
        Setting("centre [x, y]", kind="point", unit="m", node_default=[0.0, 0.0], name="centre"),
        Setting("radius", unit="m", low=0.0, low_open=True, node_default=10.0, name="radius"),
        Setting(
            "angle of the start point seen from the centre",
            unit="rad",
            node_default=0.0,
            name="initial_phase",
        ),
        Setting(
            "move clockwise (else counter-clockwise)",
            kind="bool",
            node_default=False,
            name="clockwise",
        ),
        replace(_SPEED, name="speed"),
    ),
    "time_varying_heading": (
        replace(_START, name="start"),
        replace(_SPEED, name="speed"),
        Setting(
            "theta(t) = heading0 + amplitude sin(angular_frequency t) + heading_rate t",
            unit="rad",
            node_default=0.0,
            name="heading0",
        ),
        Setting("amplitude of the heading's sine term", unit="rad", name="amplitude", default=0.0),
        Setting(
            "angular frequency of the heading's sine term",
            unit="rad/s",
            name="angular_frequency",
            default=0.0,
        ),
        Setting("constant turn rate", unit="rad/s", name="heading_rate", default=0.0),
    ),
    "straight": (
        replace(_START, name="start"),
        Setting(
            "heading, counter-clockwise from +x of map",
            unit="rad",
            node_default=0.0,
            name="heading",
        ),
        replace(_SPEED, name="speed"),
    ),
    "waypoints": (
        Setting(
            "the points, at least two (a node takes them flattened, [x0, y0, x1, y1, ...])",
            kind="points",
            unit="m",
            node_default=[0.0, 0.0, 1.0, 0.0],
            name="points",
        ),
        replace(
            _SPEED,
            description="every leg's speed (give speed or speeds)",
            name="speed",
            optional=True,
            default=None,
        ),
        Setting(
            "one speed per leg; none: every leg at speed (a node: [] is none, and speeds given "
            "win over speed)",
            kind="floats",
            unit="m/s",
            low=0.0,
            low_open=True,
            optional=True,
            name="speeds",
            default=None,
        ),
        Setting(
            "time standing still at each waypoint after the first, one per leg end, 0 for no "
            "stop; none: no stops (a node: [])",
            kind="floats",
            unit="s",
            low=0.0,
            optional=True,
            name="stops",
            default=None,
        ),
        Setting(
            "limit of the speed changes between legs and to and from stops (a trapezoidal "
            "profile, docs/usage.md); none (0 as a node parameter): instantaneous",
            unit="m/s^2",
            low=0.0,
            low_open=True,
            optional=True,
            none_as=0.0,
            name="max_accel",
            default=None,
        ),
    ),
    "trajectory": (
        Setting(
            "CSV file of the recorded trajectory, header t,x,y (docs/usage.md); a relative path: "
            "to the scenario file's folder (a node: to its working directory)",
            kind="path",
            node_default="",
            name="file",
        ),
        Setting(
            "between the rows: cubic (scipy CubicSpline, not-a-knot) or linear",
            kind="str",
            choices=trajectory.INTERPOLATIONS,
            name="interpolation",
            default="cubic",
        ),
    ),
}


@dataclass(frozen=True)
class MotionSpec:
    """A target motion model: ``type`` is a key of MOTION_SETTINGS, ``params`` its values."""

    type: str
    params: Mapping[str, Any]

    @property
    def speed(self) -> float:
        """v_T, the target's top speed (Assumption 3.1): ``speed``; the fastest leg of
        ``waypoints`` with ``speeds``; the top speed of a ``trajectory``'s interpolant."""
        if self.type == "waypoints" and self.params.get("speeds"):
            return float(max(self.params["speeds"]))
        if self.type == "trajectory":
            return self.recorded().max_speed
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
        if self.type == "trajectory":
            return self.recorded().start
        return self.params["start"]

    def recorded(self) -> trajectory.Trajectory:
        """A ``trajectory``'s interpolant, read from its file (once per file version)."""
        return trajectory.load(self.params["file"], self.params.get("interpolation", "cubic"))


def motion_problem(spec: MotionSpec) -> str | None:
    """The rules across a motion's rows, or None: a waypoints target needs ``speed`` or
    ``speeds``, and ``speeds`` and ``stops`` one value per leg. The problem names the key
    (``speeds: ...``); the loader and the target_sim node both apply it."""
    if spec.type != "waypoints":
        return None
    legs = len(spec.params["points"]) - 1
    speeds, stops = spec.params.get("speeds"), spec.params.get("stops")
    if spec.params.get("speed") is None and speeds is None:
        return "speed: required key is missing (or give speeds, one per leg)"
    if speeds is not None and len(speeds) != legs:
        return f"speeds: expected one speed per leg ({legs} legs), got {len(speeds)}"
    if stops is not None and len(stops) != legs:
        return (
            f"stops: expected one stop per leg end ({legs}: the waypoints after the first), "
            f"got {len(stops)}"
        )
    return None


# --------------------------------------------------------------------------- the families
@dataclass(frozen=True)
class TargetSpec:
    motion: MotionSpec
    process_noise_std: float = setting(
        0.1, "the filters' white-acceleration std q of the target track", unit="m/s^2", low=0.0
    )


@dataclass(frozen=True)
class RobotSpec:
    start: tuple[float, float] = setting(
        REQUIRED, "start position [x, y] in map", unit="m", node_default=[0.0, 0.0]
    )
    speed: float = setting(
        REQUIRED,
        "signed robot speed v_R (negative: law (26), moving opposite to the heading)",
        unit="m/s",
        check=_non_zero,
        node_default=8.0,
    )
    initial_heading: float | None = setting(
        None,
        "heading before the first command; none: along the initial LOS",
        unit="rad",
        kind="float",
        optional=True,
    )
    max_turn_rate: float | None = setting(
        None,
        "turn-rate limit; none (0 as a node parameter): unlimited, the paper's robot",
        unit="rad/s",
        kind="float",
        low=0.0,
        low_open=True,
        optional=True,
        none_as=0.0,
    )
    process_noise_std: float = setting(
        0.5, "the filters' white-acceleration std q of the robot track", unit="m/s^2", low=0.0
    )


@dataclass(frozen=True)
class SensorSpec:
    name: str = setting(
        REQUIRED,
        "the sensor's name (its node, topic and parameter subtree)",
        kind="str",
        default_text="`sensor_<i + 1>`",
    )
    position: tuple[float, float] = setting(
        REQUIRED, "sensor position [x, y] in map", unit="m", node_default=[0.0, 0.0]
    )
    sigma_range: float = setting(
        REQUIRED, "range noise standard deviation", unit="m", low=0.0, node_default=0.0
    )
    sigma_bearing: float = setting(
        REQUIRED, "bearing noise standard deviation", unit="rad", low=0.0, node_default=0.0
    )
    rate: float = setting(
        REQUIRED,
        "report rate; 1 / rate must be a whole number of sample times (a node parameter of 0: "
        "every sample)",
        unit="Hz",
        low=0.0,
        low_open=True,
        node_default=0.0,
        none_as=0.0,
        optional=True,
        default_text="every sample",
    )
    seed: int = setting(
        REQUIRED,
        "seed of the sensor's noise generator (the range_sensor's draws)",
        kind="int",
        low=0,
        node_default=0,
        default_text="`<i + 1>`",
    )


FUSION_RULES = ("scalar", "diagonal", "matrix")
TARGET_MODELS = ("ncv", "imm")  # the paper's NCV model (29), or an IMM of NCV and coordinated turn
ROBOT_MODELS = ("ncv", "commanded")  # NCV, or the robot's kinematics under the commands sent
COMPENSATIONS = ("full", "adaptive")  # the target's n-step prediction (40)-(41) whole, or weighted


@dataclass(frozen=True)
class EstimationSpec:
    """The estimator. Its defaults are the project's (consistent filters, then gated); the
    paper's estimator is the preset ``paper`` (``PRESETS``)."""

    initial_velocity_std: float = setting(
        10.0, "prior std of each velocity component at track start", unit="m/s", low=1e-6
    )
    min_sigma_range: float = setting(
        0.01, "floor on the filters' range std (noise-free sensors)", unit="m", low=1e-9
    )
    min_sigma_bearing: float = setting(
        1e-4, "floor on the filters' bearing std", unit="rad", low=1e-12
    )
    innovation_gate: float = setting(
        DEFAULT_INNOVATION_GATE,
        "reject a measurement whose innovation y^T S^-1 y (chi-square, 2 dof) exceeds this; "
        "0 = no gate (the default: chi2(2) at GATE_PROBABILITY)",
        low=0.0,
    )
    track_reset_after: int = setting(
        3,
        "track loss: a filter whose measurements the gate rejected this many reports in a row "
        "(the centralised reference: every detection of a report) starts again from the "
        "current detection; 0 = never (no gate: never)",
        unit="reports",
        low=0,
        high=1000,
    )
    noise_window: int = setting(
        10,
        "adaptive process noise: the scale of every filter's Q estimated from the innovations "
        "of this many last steps with reports (covariance matching, moved only when its "
        "interval excludes the scale in force); 0 = the file's process noise as it is",
        unit="steps",
        low=0,
        high=1000,
    )
    noise_max_scale: float = setting(
        1e4,
        "adaptive process noise: the largest scale of the file's Q",
        low=1.0,
        high=1e6,
    )
    converted_within: float = setting(
        5.0,
        "close to a sensor: a detection whose range is below this many times "
        "sqrt(sigma_range^2 + tr P_pos) of the prediction updates the filter as a position "
        "(the unbiased converted measurement), where the EKF's linearisation fails; 0 = never",
        low=0.0,
        high=1e3,
    )
    fusion: str = setting("matrix", "the fusion rule of the local estimates", choices=FUSION_RULES)
    target_model: str = setting(
        "imm",
        "the target's motion model: ncv (29), or imm (NCV and coordinated turn)",
        choices=TARGET_MODELS,
    )
    robot_model: str = setting(
        "commanded",
        "the robot's motion model: ncv, or commanded (the commands sent as a known input)",
        choices=ROBOT_MODELS,
    )
    turn_rate_std: float = setting(
        0.05,
        "the coordinated-turn model's turn-rate random walk",
        unit="rad/s^2",
        low=0.0,
        low_open=True,
    )
    mode_sojourn: float = setting(
        10.0, "mean time the IMM's target stays in one model", unit="s", low=0.0, low_open=True
    )
    initial_turn_rate_std: float = setting(
        0.1, "the turn-rate prior of a new track", unit="rad/s", low=0.0, low_open=True
    )
    imm_accel_std: float | None = setting(
        None,
        "the IMM models' white acceleration; none (0 as a node parameter): the target's "
        "process_noise_std",
        unit="m/s^2",
        kind="float",
        low=0.0,
        low_open=True,
        optional=True,
        none_as=0.0,
    )
    commanded_accel_std: float = setting(
        0.3,
        "the commanded robot model's white acceleration",
        unit="m/s^2",
        low=0.0,
        low_open=True,
    )
    delay_compensation: str = setting(
        "adaptive",
        "full: the target's n-step prediction (40)-(41) as it is (the paper's); adaptive: "
        "weighted by how far the target moves against how well its position is known",
        choices=COMPENSATIONS,
    )
    health_window: int = setting(
        20,
        "sensor health: reports per window of normalised innovations; 0 = no health monitor "
        "(every sensor always fused)",
        unit="reports",
        low=0,
        high=1000,
    )
    health_probability: float = setting(
        0.9999,
        "sensor health: a sensor is left out of the fusion when its window's mean exceeds the "
        "chi2(2 W) / W quantile at this probability",
        low=0.0,
        high=1.0,
        low_open=True,
        high_open=True,
    )
    health_recovery_probability: float = setting(
        0.99,
        "sensor health: a sensor left out is taken back when its last W innovations against the "
        "fusion average at most the quantile at this probability (below health_probability)",
        low=0.0,
        high=1.0,
        low_open=True,
        high_open=True,
    )


#: The estimator choices a preset sets (the rest of the estimation keys keep their values).
PRESETS: dict[str, dict[str, Any]] = {
    #: Feng et al. 2018: scalar-weighted fusion, NCV models, no gate, no health monitor, the
    #: full n-step prediction.
    "paper": {
        "fusion": "scalar",
        "target_model": "ncv",
        "robot_model": "ncv",
        "innovation_gate": 0.0,
        "health_window": 0,
        "delay_compensation": "full",
        "noise_window": 0,
        "converted_within": 0.0,
    },
}


def preset(name: str) -> dict[str, Any]:
    """The estimation values of a preset: ``paper``, or ``default`` (the schema's defaults of
    the keys the presets set)."""
    if name == "default":
        return {key: row(EstimationSpec, key).default for key in PRESETS["paper"]}
    if name not in PRESETS:
        raise ScenarioError(
            f"estimation.preset: expected one of default, {', '.join(PRESETS)}, got {name!r}"
        )
    return dict(PRESETS[name])


@dataclass(frozen=True)
class GuidanceSpec:
    source: str = setting(
        "fused",
        "fused: the law on the estimates (38)-(39); truth: ideal state feedback",
        choices=("fused", "truth"),
    )
    correction_gain: float = setting(
        0.0, "k steering back onto the LOS; 0 = the paper's law", unit="1/s", low=0.0
    )


@dataclass(frozen=True)
class DelaySpec:
    steps: int = setting(
        0,
        "command delay n between observer and robot: a command computed at t_k takes effect at "
        "t_k+n",
        unit="samples",
        low=0,
        high=1000,
    )
    predictor: bool = setting(
        True, "evaluate the law at t_k + n T_s with the n-step predictor (40)-(43)"
    )


#: The observer's position, ``observer.position`` of a scenario file.
OBSERVER_POSITION = Setting(
    "observer position [x, y] in map",
    kind="point",
    unit="m",
    node_default=[0.0, 0.0],
    name="position",
)


@dataclass(frozen=True, kw_only=True)
class Scenario:
    name: str = setting(REQUIRED, "the scenario's name", kind="str")
    description: str = setting("", "one line on what it shows", kind="str")
    sample_time: float = setting(
        REQUIRED,
        "sample time T_s; stamps lie on t_k = k T_s of ROS time (at least 1 ns)",
        unit="s",
        low=0.0,
        low_open=True,
        node_default=0.1,
        check=timebase.sample_time_problem,
    )
    duration: float = setting(REQUIRED, "simulated time", unit="s", low=0.0, low_open=True)
    capture_radius: float = setting(
        REQUIRED,
        "the robot captures the target within this distance",
        unit="m",
        low=0.0,
        low_open=True,
    )
    observer: tuple[float, float]  # observer.position (OBSERVER_POSITION)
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
        """A copy with estimation settings replaced, each checked as the loader checks it
        (ScenarioError naming the key); ``preset=NAME`` first applies a preset."""
        values = preset(changes.pop("preset")) if "preset" in changes else {}
        values.update(changes)
        estimation = replace(
            self.estimation, **_section("estimation", values, rows(EstimationSpec), partial=True)
        )
        _check_health(estimation)
        return replace(self, estimation=estimation)

    def with_default_estimator(self) -> Scenario:
        """This scenario with the project's default estimator choices (the preset
        ``default``) in place of its own: how the paper's scenarios are evaluated beyond the
        paper."""
        return self.with_estimation(preset="default")


#: The sensors' health monitor (observer/core/health.py), on by default: a sensor is left out of
#: the fusion when the mean normalised innovation of its last HEALTH_WINDOW reports exceeds the
#: chi2(2 W) / W quantile at HEALTH_PROBABILITY, and taken back at or below the quantile at
#: HEALTH_RECOVERY_PROBABILITY. A window of 0 turns it off (the paper's scenario files).
HEALTH_WINDOW: int = row(EstimationSpec, "health_window").default
HEALTH_PROBABILITY: float = row(EstimationSpec, "health_probability").default
HEALTH_RECOVERY_PROBABILITY: float = row(EstimationSpec, "health_recovery_probability").default
MAX_HEALTH_WINDOW: int = row(EstimationSpec, "health_window").high  # type: ignore[assignment]
#: The default estimator's delay compensation: the one that measures best over the bundled
#: noisy scenarios at n in {1, 2, 3, 5, 10} (docs/evaluation.md); the paper's files pin full.
DEFAULT_COMPENSATION: str = row(EstimationSpec, "delay_compensation").default


def health_problem(estimation: EstimationSpec) -> str | None:
    """The rule across two rows: the recovery quantile must lie below the exclusion one (the
    hysteresis); the problem, naming the key, or None. The loader and the observer node both
    apply it."""
    if estimation.health_recovery_probability < estimation.health_probability:
        return None
    return (
        f"health_recovery_probability: must be below health_probability = "
        f"{estimation.health_probability!r}, got {estimation.health_recovery_probability!r}"
    )


def _check_health(estimation: EstimationSpec) -> None:
    problem = health_problem(estimation)
    if problem:
        raise ScenarioError(f"estimation.{problem}")


# --------------------------------------------------------------------------- loading
def _section(
    key: str,
    raw: Any,
    settings: Sequence[Setting],
    sections: Sequence[str] = (),
    partial: bool = False,
) -> dict[str, Any]:
    """Convert one mapping by its rows: reject unknown keys, fill defaults (``partial``: only
    the keys given), convert every value; ``sections`` are nested keys passed through as
    they are. ScenarioError naming the dotted key."""
    if raw is None:
        raw = {}
    if not isinstance(raw, Mapping):
        raise ScenarioError(f"{key or 'scenario'}: expected a mapping, got {type(raw).__name__}")
    prefix = f"{key}." if key else ""
    allowed = [s.name for s in settings] + list(sections)
    unknown = sorted(set(map(str, raw)) - set(allowed))
    if unknown:
        raise ScenarioError(
            f"{prefix}{unknown[0]}: unknown key (allowed: {', '.join(sorted(allowed))})"
        )
    out: dict[str, Any] = {name: raw.get(name) for name in sections}
    for s in settings:
        if s.name in raw:
            try:
                out[s.name] = s.convert(prefix + s.name, raw[s.name])
            except SettingError as error:
                raise ScenarioError(str(error)) from None
        elif partial:
            continue
        elif s.required:
            raise ScenarioError(f"{prefix}{s.name}: required key is missing")
        else:
            out[s.name] = s.default
    return out


def _motion(raw: Any, base: Path) -> MotionSpec:
    """``target.motion``: its type's rows, a file name made absolute (relative to ``base``),
    the rules across rows, and a trajectory's file read and checked."""
    if not isinstance(raw, Mapping) or "type" not in raw:
        raise ScenarioError(
            f"target.motion.type: required key is missing (one of {', '.join(MOTION_SETTINGS)})"
        )
    kind = raw["type"]
    if not isinstance(kind, str) or kind not in MOTION_SETTINGS:
        raise ScenarioError(
            f"target.motion.type: expected one of {', '.join(MOTION_SETTINGS)}, got {kind!r}"
        )
    params = {k: v for k, v in raw.items() if k != "type"}
    values = _section("target.motion", params, MOTION_SETTINGS[kind])
    for s in MOTION_SETTINGS[kind]:
        if s.kind == "path":
            values[s.name] = os.path.abspath(base / Path(values[s.name]).expanduser())
    spec = MotionSpec(kind, values)
    if kind == "waypoints" and values["speed"] is not None and values["speeds"] is not None:
        raise ScenarioError(
            "target.motion.speeds: give speed (every leg) or speeds (one per leg), not both"
        )
    problem = motion_problem(spec)
    if problem:
        raise ScenarioError(f"target.motion.{problem}")
    if kind == "trajectory":
        try:
            spec.recorded()
        except trajectory.TrajectoryError as error:
            raise ScenarioError(f"target.motion.file: {error}") from None
    return spec


def _target(raw: Any, base: Path) -> TargetSpec:
    values = _section("target", raw, rows(TargetSpec), sections=("motion",))
    if values["motion"] is None:
        raise ScenarioError("target.motion: required key is missing")
    return TargetSpec(**{**values, "motion": _motion(values["motion"], base)})


def _sensors(raw: Any, sample_time: float) -> tuple[SensorSpec, ...]:
    """Each sensor, with the defaults the loader computes: name ``sensor_<i + 1>``, seed
    ``i + 1``, a report every sample."""
    if not isinstance(raw, list) or not raw:
        raise ScenarioError("sensors: expected a non-empty list of sensors")
    sensors = []
    for i, sensor_raw in enumerate(raw):
        if isinstance(sensor_raw, Mapping):
            sensor_raw = {"name": f"sensor_{i + 1}", "seed": i + 1, "rate": None, **sensor_raw}
        values = _section(f"sensors[{i}]", sensor_raw, rows(SensorSpec))
        if values["rate"] is None:
            values["rate"] = 1.0 / sample_time
        sensors.append(SensorSpec(**values))
    return tuple(sensors)


def _estimation(raw: Any) -> EstimationSpec:
    """The estimation section; ``preset: NAME`` first sets the preset's values."""
    if isinstance(raw, Mapping) and "preset" in raw:
        raw = {**preset(raw["preset"]), **{k: v for k, v in raw.items() if k != "preset"}}
    estimation = EstimationSpec(**_section("estimation", raw, rows(EstimationSpec)))
    _check_health(estimation)
    return estimation


def _provenance(raw: Any) -> dict[str, str]:
    raw = raw or {}
    if not isinstance(raw, Mapping):
        raise ScenarioError("provenance: expected a mapping of dotted key -> paper | chosen")
    provenance = {}
    for key, origin in raw.items():
        if origin not in PROVENANCE_VALUES:
            raise ScenarioError(f"provenance.{key}: expected paper or chosen, got {origin!r}")
        provenance[str(key)] = origin
    return provenance


_SECTIONS = ("observer", "target", "robot", "sensors", "estimation", "guidance", "delay")


def _scenario_from_mapping(raw: Any, base: Path) -> Scenario:
    top = _section("", raw, rows(Scenario), sections=(*_SECTIONS, "provenance"))
    for name in ("observer", "target", "robot", "sensors"):
        if top[name] is None:
            raise ScenarioError(f"{name}: required key is missing")
    observer = _section("observer", top["observer"], (OBSERVER_POSITION,))
    scenario = Scenario(
        **{s.name: top[s.name] for s in rows(Scenario)},
        observer=observer["position"],
        target=_target(top["target"], base),
        robot=RobotSpec(**_section("robot", top["robot"], rows(RobotSpec))),
        sensors=_sensors(top["sensors"], top["sample_time"]),
        estimation=_estimation(top["estimation"]),
        guidance=GuidanceSpec(**_section("guidance", top["guidance"], rows(GuidanceSpec))),
        delay=DelaySpec(**_section("delay", top["delay"], rows(DelaySpec))),
        provenance=_provenance(top["provenance"]),
    )
    validate(scenario)
    stray_marks = [key for key in scenario.provenance if key not in leaf_keys(raw)]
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


def from_mapping(raw: Any, source: str = "<mapping>", base: str | Path | None = None) -> Scenario:
    """Build a Scenario from an already-parsed mapping; a relative file name in it (a
    trajectory's ``file``) is resolved against ``base`` (default: the working directory)."""
    try:
        return _scenario_from_mapping(raw, Path.cwd() if base is None else Path(base))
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


class _YamlLoader(yaml.SafeLoader):
    """YAML as a user writes numbers: an unquoted ``2e-3`` or ``1e12`` is a float (YAML 1.2),
    not the string PyYAML's YAML 1.1 makes of it; a quoted one stays a string."""


_YamlLoader.add_implicit_resolver("tag:yaml.org,2002:float", EXPONENT_FLOAT, list("-+0123456789."))


def read_yaml(text: str) -> Any:
    """Parse YAML text with the scenario files' number rules (``_YamlLoader``)."""
    return yaml.load(text, Loader=_YamlLoader)  # noqa: S506  (a SafeLoader subclass)


def load(name_or_path: str | Path) -> Scenario:
    """Load a scenario from a YAML file path or by bundled name (``6.2a``)."""
    path = Path(name_or_path)
    if not path.is_file():
        path = bundled_path(str(name_or_path))
    try:
        raw = read_yaml(path.read_text())
    except yaml.YAMLError as error:
        raise ScenarioError(f"scenario {path}: not valid YAML: {_yaml_problem(error)}") from None
    except (OSError, UnicodeDecodeError) as error:
        raise ScenarioError(f"scenario {path}: cannot be read: {error}") from None
    return from_mapping(raw, str(path), base=path.parent)
