"""Offline simulator: one scenario in one process, no ROS, with the same core as the graph.

One run is the batched simulator (``simulation.batch``) with a single seed: per sample step
k (t_k = k T_s) the target's true state from its motion model; each due sensor's noisy
[range, bearing] of target and robot; the observer's local EKFs, fusion and LOS command
(on the predicted states at t_{k+n} when the predictor is on); the command acts n steps
later; the robot moves by (27); capture is checked on the segment between t_k and t_{k+1}.

It is the reference that the ROS graph is checked against.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from los_interfaces_py.scenario import Scenario
from los_observer.simulation.batch import BatchResult, TrackHistory, simulate_batch
from los_observer.simulation.metrics import position_rmse
from los_target_sim.core.corruption import CorruptionSpec


@dataclass
class History:
    """Per-step truth and estimates of one run; arrays have one row per simulated step."""

    t: NDArray[np.float64]
    target_true: NDArray[np.float64]  # (K, 4) [x, vx, y, vy]
    robot_true: NDArray[np.float64]  # (K, 4)
    target: TrackHistory  # (K, ...) the target track's estimates
    robot: TrackHistory  # (K, ...)
    commanded_heading: NDArray[np.float64]  # (K,) command computed at t_k (NaN: none)
    applied_heading: NDArray[np.float64]  # (K,) heading the robot moved with (NaN: waiting)
    saturated: NDArray[np.bool_]  # (K,) the law's arcsin argument was clipped
    los_deviation: NDArray[np.float64]  # (K,) robot distance from the true line O-T [m]
    distance: NDArray[np.float64]  # (K,) robot-target distance [m]


@dataclass
class SimulationResult:
    scenario: str
    sensor_names: list[str]
    delay_steps: int
    predictor: bool
    run_seed: int | None
    captured: bool
    capture_time: float | None  # [s], interpolated within the capturing step
    miss_distance: float  # closest robot-target approach over the run [m]
    los_deviation_rms: float  # [m]
    los_deviation_max: float  # [m]
    saturated_steps: int
    target_rmse: dict[str, float]  # position RMSE [m] of 'fused', 'centralised' and each sensor
    robot_rmse: dict[str, float]
    history: History = field(repr=False)

    def summary(self) -> dict:
        """The scalar results, JSON-friendly."""
        return {k: v for k, v in self.__dict__.items() if k != "history"}


def simulate(
    scenario: Scenario,
    run_seed: int | None = None,
    delay_steps: int | None = None,
    predictor: bool | None = None,
    with_centralised: bool = True,
    corruptions: Mapping[str, CorruptionSpec] | None = None,
) -> SimulationResult:
    """Run one scenario; ``run_seed`` varies the sensor noise per Monte Carlo run,
    ``delay_steps``/``predictor`` override the scenario's delay settings, and ``corruptions``
    corrupts sensors' detections (``simulate_batch``)."""
    batch = simulate_batch(
        scenario, [run_seed], delay_steps, predictor, with_centralised, corruptions=corruptions
    )
    return run_result(batch, 0, with_centralised)


def run_result(batch: BatchResult, m: int, with_centralised: bool = True) -> SimulationResult:
    """Run m of a batched simulation as the offline simulator's result."""
    h = batch.history
    steps = int(h.active[m].sum())
    history = History(
        t=h.t[:steps],
        target_true=h.target_true[:steps],
        robot_true=h.robot_true[m, :steps],
        target=h.target.run(m, steps),
        robot=h.robot.run(m, steps),
        commanded_heading=h.commanded_heading[m, :steps],
        applied_heading=h.applied_heading[m, :steps],
        saturated=h.saturated[m, :steps],
        los_deviation=h.los_deviation[m, :steps],
        distance=h.distance[m, :steps],
    )
    names = list(batch.sensor_names)

    def rmse_table(track: TrackHistory, truth: NDArray[np.float64]) -> dict[str, float]:
        table = {"fused": position_rmse(track.fused, truth)}
        if with_centralised:
            table["centralised"] = position_rmse(track.centralised, truth)
        for i, name in enumerate(names):
            table[name] = position_rmse(track.local[:, i], truth)
        return table

    scenario = batch.scenario
    captured = bool(batch.captured[m])
    return SimulationResult(
        scenario=scenario.name,
        sensor_names=names,
        delay_steps=scenario.delay.steps,
        predictor=scenario.delay.predictor,
        run_seed=batch.run_seeds[m],
        captured=captured,
        capture_time=float(batch.capture_time[m]) if captured else None,
        miss_distance=float(batch.miss_distance[m]),
        los_deviation_rms=float(batch.los_deviation_rms[m]),
        los_deviation_max=float(batch.los_deviation_max[m]),
        saturated_steps=int(np.sum(history.saturated)),
        target_rmse=rmse_table(history.target, history.target_true),
        robot_rmse=rmse_table(history.robot, history.robot_true),
        history=history,
    )
