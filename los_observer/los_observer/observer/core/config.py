"""What the observer knows of its setting: the observer's position, the robot's speed, the
sample time and delay, the filters' noise and each sensor's model (``ObserverConfig``), built
from the sensors' specs by one pure function (``ObserverConfig.from_sensors``), which the
scenario (``from_scenario``) and the observer node's parameters both go through: the noise
floors and the sensor period rule (``timebase.period_steps``) are applied there only."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from los_interfaces_py.scenario import DelaySpec, EstimationSpec, Scenario, SensorSpec
from los_interfaces_py.timebase import period_steps
from los_observer.observer.core.health import HealthSettings


@dataclass(frozen=True)
class SensorModel:
    """What the observer assumes about one sensor: where it is, its noise std and how often it
    reports."""

    position: tuple[float, float]
    sigma_range: float  # [m]
    sigma_bearing: float  # [rad]
    period_steps: int = 1  # reports at the scenario steps that are multiples of this


@dataclass(frozen=True)
class ObserverConfig:
    observer_position: tuple[float, float]
    robot_speed: float
    sample_time: float
    delay_steps: int
    predictor: bool
    correction_gain: float
    target_accel_std: float
    robot_accel_std: float
    initial_velocity_std: float
    sensors: tuple[SensorModel, ...]
    innovation_gate: float = 0.0  # chi-square threshold on each sensor's innovation; 0 = no gate
    fusion: str = "scalar"  # the fusion rule (fusion.FUSION_RULES)
    target_model: str = "ncv"  # "ncv" (29) or "imm" (NCV + coordinated turn)
    robot_model: str = "ncv"  # "ncv" or "commanded" (the commands sent as known input)
    turn_rate_std: float = 0.05  # [rad/s^2] the CT model's turn-rate random walk
    mode_sojourn: float = 10.0  # [s] mean time in one IMM model
    initial_turn_rate_std: float = 0.1  # [rad/s]
    imm_accel_std: float | None = (
        None  # [m/s^2] the IMM models' white acceleration (None: target_accel_std)
    )
    commanded_accel_std: float = 0.3  # [m/s^2] the commanded robot model's white acceleration
    delay_compensation: str = (
        "full"  # "full" (40)-(41) or "adaptive" (``commander.prediction_weight``)
    )
    health_window: int = 0  # reports per sensor health window; 0 = no health monitor
    health_probability: float = 0.9999  # left out above the chi2(2W)/W quantile at this
    health_recovery_probability: float = 0.99  # ... and taken back at or below this one's

    @classmethod
    def from_sensors(
        cls,
        sensors: Sequence[SensorSpec],
        estimation: EstimationSpec,
        *,
        observer_position: tuple[float, float],
        robot_speed: float,
        sample_time: float,
        delay: DelaySpec,
        correction_gain: float,
        target_accel_std: float,
        robot_accel_std: float,
    ) -> ObserverConfig:
        """The observer's view of its sensors: each one's noise floored by the estimation's
        minimum (noise-free sensors), its period 1 / (rate T_s) in samples
        (``timebase.period_steps``; TimeBaseError when it is not a whole number)."""
        models = tuple(
            SensorModel(
                (float(s.position[0]), float(s.position[1])),
                max(s.sigma_range, estimation.min_sigma_range),
                max(s.sigma_bearing, estimation.min_sigma_bearing),
                period_steps(s.rate, sample_time),
            )
            for s in sensors
        )
        return cls(
            (float(observer_position[0]), float(observer_position[1])),
            robot_speed,
            sample_time,
            delay.steps,
            delay.predictor,
            correction_gain,
            target_accel_std,
            robot_accel_std,
            estimation.initial_velocity_std,
            models,
            estimation.innovation_gate,
            estimation.fusion,
            estimation.target_model,
            estimation.robot_model,
            estimation.turn_rate_std,
            estimation.mode_sojourn,
            estimation.initial_turn_rate_std,
            estimation.imm_accel_std,
            estimation.commanded_accel_std,
            estimation.delay_compensation,
            estimation.health_window,
            estimation.health_probability,
            estimation.health_recovery_probability,
        )

    @classmethod
    def from_scenario(cls, scenario: Scenario) -> ObserverConfig:
        """The observer's view of a scenario (``from_sensors`` of its sensors)."""
        return cls.from_sensors(
            scenario.sensors,
            scenario.estimation,
            observer_position=scenario.observer,
            robot_speed=scenario.robot.speed,
            sample_time=scenario.sample_time,
            delay=scenario.delay,
            correction_gain=scenario.guidance.correction_gain,
            target_accel_std=scenario.target.process_noise_std,
            robot_accel_std=scenario.robot.process_noise_std,
        )

    @property
    def health(self) -> HealthSettings:
        """The sensors' health monitor (``health``; off with a window of 0)."""
        return HealthSettings(
            self.health_window, self.health_probability, self.health_recovery_probability
        )

    @property
    def prediction_steps(self) -> int:
        """n of the predictor: the delay when the predictor is on, else 0."""
        return self.delay_steps if self.predictor else 0
