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
    """The observer's setting and its estimator. No defaults here: the estimator's are its
    schema rows (``scenario.EstimationSpec``), read once by the loader or the node."""

    observer_position: tuple[float, float]
    robot_speed: float
    sample_time: float
    delay_steps: int
    predictor: bool
    correction_gain: float
    target_accel_std: float
    robot_accel_std: float
    sensors: tuple[SensorModel, ...]
    estimation: EstimationSpec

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
            observer_position=(float(observer_position[0]), float(observer_position[1])),
            robot_speed=robot_speed,
            sample_time=sample_time,
            delay_steps=delay.steps,
            predictor=delay.predictor,
            correction_gain=correction_gain,
            target_accel_std=target_accel_std,
            robot_accel_std=robot_accel_std,
            sensors=models,
            estimation=estimation,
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
        e = self.estimation
        return HealthSettings(e.health_window, e.health_probability, e.health_recovery_probability)

    @property
    def prediction_steps(self) -> int:
        """n of the predictor: the delay when the predictor is on, else 0."""
        return self.delay_steps if self.predictor else 0
