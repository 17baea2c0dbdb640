"""What the observer knows of its setting: the observer's position, the robot's speed, the
sample time and delay, the filters' noise and each sensor's model (``ObserverConfig``), built
from a scenario by one pure function."""
from __future__ import annotations

from dataclasses import dataclass

from los_interfaces_py.scenario import Scenario


@dataclass(frozen=True)
class SensorModel:
    """What the observer assumes about one sensor: where it is and its noise std."""
    position: tuple[float, float]
    sigma_range: float    # [m]
    sigma_bearing: float  # [rad]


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
    innovation_gate: float = 0.0   # chi-square threshold on each sensor's innovation; 0 = no gate

    @classmethod
    def from_scenario(cls, scenario: Scenario) -> "ObserverConfig":
        """The observer's view of a scenario; filter noise is floored for noise-free sensors."""
        est = scenario.estimation
        sensors = tuple(SensorModel(s.position, max(s.sigma_range, est.min_sigma_range),
                                    max(s.sigma_bearing, est.min_sigma_bearing)) for s in scenario.sensors)
        return cls(scenario.observer, scenario.robot.speed, scenario.sample_time, scenario.delay.steps,
                   scenario.delay.predictor, scenario.guidance.correction_gain, scenario.target.process_noise_std,
                   scenario.robot.process_noise_std, est.initial_velocity_std, sensors, est.innovation_gate)

    @property
    def prediction_steps(self) -> int:
        """n of the predictor: the delay when the predictor is on, else 0."""
        return self.delay_steps if self.predictor else 0
