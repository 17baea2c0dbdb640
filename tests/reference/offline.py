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
from los_observer.simulation.batch import TrackHistory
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
    rows: dict[str, list] = {
        name: [] for name in History.__dataclass_fields__ if name not in ("target", "robot")
    }
    tracks: dict[str, dict[str, list]] = {"target": {}, "robot": {}}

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

        rows["t"].append(t)
        rows["target_true"].append(target_true)
        rows["robot_true"].append(robot_true)
        _record(tracks["target"], step.target, n_sensors)
        _record(tracks["robot"], step.robot, n_sensors)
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

    history = History(
        **{name: np.asarray(values) for name, values in rows.items()},
        target=_track_history(tracks["target"]),
        robot=_track_history(tracks["robot"]),
    )
    names = [s.name for s in scenario.sensors]

    def rmse_table(track: TrackHistory, truth) -> dict[str, float]:
        table = {"fused": position_rmse(track.fused, truth)}
        if with_centralised:
            table["centralised"] = position_rmse(track.centralised, truth)
        for i, name in enumerate(names):
            table[name] = position_rmse(track.local[:, i], truth)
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
        target_rmse=rmse_table(history.target, history.target_true),
        robot_rmse=rmse_table(history.robot, history.robot_true),
        history=history,
    )


def _record(rows: dict[str, list], estimate, n_sensors: int) -> None:
    """One step of one track's estimates (NaN before its filters start)."""
    nan4, nan44 = np.full(4, np.nan), np.full((4, 4), np.nan)
    central = estimate.centralised_state if estimate else None
    central_cov = estimate.centralised_covariance if estimate else None
    values = {
        "local": estimate.local_states if estimate else np.full((n_sensors, 4), np.nan),
        "local_cov": (
            estimate.local_covariances if estimate else np.full((n_sensors, 4, 4), np.nan)
        ),
        "fused": estimate.fused.state if estimate else nan4,
        "fused_cov": estimate.fused.covariance if estimate else nan44,
        "centralised": nan4 if central is None else central,
        "centralised_cov": nan44 if central_cov is None else central_cov,
        "weights": estimate.fused.weights if estimate else np.full(n_sensors, np.nan),
    }
    for name, value in values.items():
        rows.setdefault(name, []).append(value)


def _track_history(rows: dict[str, list]) -> TrackHistory:
    return TrackHistory(**{name: np.asarray(values) for name, values in rows.items()})
