"""Reference: the per-run offline simulator as it was (scalar loop; History, SimulationResult
shared)."""

from __future__ import annotations

import math
from collections import deque
from dataclasses import replace

import numpy as np

from los_interfaces_py.measurement import X, Y
from los_interfaces_py.scenario import Scenario
from los_observer.observer.core.config import ObserverConfig
from los_observer.simulation.capture import CaptureMonitor
from los_observer.simulation.metrics import line_distance, position_rmse
from los_observer.simulation.offline import History, SimulationResult
from los_robot_sim.core.kinematics import RobotKinematics
from los_target_sim.core.motion import make_motion
from los_target_sim.core.sensor import RangeBearingSensor
from reference.observer import Command, Observer


def simulate(
    scenario: Scenario,
    run_seed: int | None = None,
    delay_steps: int | None = None,
    predictor: bool | None = None,
    with_centralised: bool = True,
) -> SimulationResult:
    """Run one scenario; ``run_seed`` varies the sensor noise per Monte Carlo run, and
    ``delay_steps``/``predictor`` override the scenario's delay settings."""
    if delay_steps is not None or predictor is not None:
        scenario = replace(
            scenario,
            delay=replace(
                scenario.delay,
                steps=scenario.delay.steps if delay_steps is None else int(delay_steps),
                predictor=scenario.delay.predictor if predictor is None else bool(predictor),
            ),
        )
    ts = scenario.sample_time
    observer_position = np.asarray(scenario.observer, dtype=float)
    motion = make_motion(scenario.target.motion)
    sensors = [
        RangeBearingSensor.from_spec(s, scenario.sensor_period_steps(s), run_seed)
        for s in scenario.sensors
    ]
    observer = Observer(ObserverConfig.from_scenario(scenario), with_centralised)
    robot_spec = scenario.robot
    robot = RobotKinematics(
        robot_spec.start,
        robot_spec.speed,
        scenario.robot_initial_heading,
        robot_spec.max_turn_rate,
    )
    pending: deque[tuple[int, Command]] = deque()
    n_sensors = len(sensors)
    rows: dict[str, list] = {name: [] for name in History.__dataclass_fields__}
    nan4, nan44 = np.full(4, np.nan), np.full((4, 4), np.nan)

    capture = CaptureMonitor(scenario.observer, scenario.capture_radius)
    for k in range(scenario.steps):
        t = k * ts
        target_true = motion.state(t).as_state_vector()
        robot_true = robot.state.as_state_vector()
        target_position, robot_position = target_true[[X, Y]], robot_true[[X, Y]]
        target_meas, robot_meas = {}, {}
        for i, sensor in enumerate(sensors):
            if sensor.reports_at(k):
                target_meas[i] = sensor.measure(target_position)
                robot_meas[i] = sensor.measure(robot_position)
        step = observer.step(t, target_meas, robot_meas)
        command = step.command
        if scenario.guidance.source == "truth":
            command = observer.command(t, target_true, np.zeros((4, 4)), robot_true)
        if command is not None:
            pending.append((k + scenario.delay.steps, command))
        while pending and pending[0][0] <= k:
            robot.apply_heading(pending.popleft()[1].heading, ts)

        target_est, robot_est = step.target, step.robot
        rows["t"].append(t)
        rows["target_true"].append(target_true)
        rows["robot_true"].append(robot_true)
        rows["target_fused"].append(target_est.fused.state if target_est else nan4)
        rows["target_fused_cov"].append(target_est.fused.covariance if target_est else nan44)
        rows["target_local"].append(
            target_est.local_states if target_est else np.full((n_sensors, 4), np.nan)
        )
        rows["target_local_cov"].append(
            target_est.local_covariances if target_est else np.full((n_sensors, 4, 4), np.nan)
        )
        central = target_est.centralised_state if target_est else None
        rows["target_centralised"].append(nan4 if central is None else central)
        central_cov = target_est.centralised_covariance if target_est else None
        rows["target_centralised_cov"].append(nan44 if central_cov is None else central_cov)
        rows["target_weights"].append(
            target_est.fused.weights if target_est else np.full(n_sensors, np.nan)
        )
        rows["robot_fused"].append(robot_est.fused.state if robot_est else nan4)
        rows["robot_local"].append(
            robot_est.local_states if robot_est else np.full((n_sensors, 4), np.nan)
        )
        robot_central = robot_est.centralised_state if robot_est else None
        rows["robot_centralised"].append(nan4 if robot_central is None else robot_central)
        rows["commanded_heading"].append(command.heading if command else math.nan)
        rows["applied_heading"].append(robot.state.heading if robot.has_command else math.nan)
        rows["saturated"].append(bool(command and command.guidance.saturated))
        rows["los_deviation"].append(
            line_distance(observer_position, target_position, robot_position)
        )
        rows["distance"].append(float(np.linalg.norm(target_position - robot_position)))

        if k == 0:
            capture.add(t, target_position, robot_position)
        robot.step(ts)
        if capture.add(
            t + ts, motion.state(t + ts).as_state_vector()[[X, Y]], robot.state.position
        ):
            break

    history = History(**{name: np.asarray(values) for name, values in rows.items()})
    names = [s.name for s in scenario.sensors]

    def rmse_table(fused, local, central, truth) -> dict[str, float]:
        table = {"fused": position_rmse(fused, truth)}
        if with_centralised:
            table["centralised"] = position_rmse(central, truth)
        for i, name in enumerate(names):
            table[name] = position_rmse(local[:, i], truth)
        return table

    return SimulationResult(
        scenario=scenario.name,
        sensor_names=names,
        delay_steps=scenario.delay.steps,
        predictor=scenario.delay.predictor,
        run_seed=run_seed,
        captured=capture.captured,
        capture_time=capture.capture_time,
        miss_distance=capture.miss_distance,
        los_deviation_rms=capture.los_deviation_rms,
        los_deviation_max=capture.los_deviation_max,
        saturated_steps=int(np.sum(history.saturated)),
        target_rmse=rmse_table(
            history.target_fused,
            history.target_local,
            history.target_centralised,
            history.target_true,
        ),
        robot_rmse=rmse_table(
            history.robot_fused, history.robot_local, history.robot_centralised, history.robot_true
        ),
        history=history,
    )
