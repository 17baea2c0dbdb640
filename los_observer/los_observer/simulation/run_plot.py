"""Figures of a run: trajectories like the paper's Figures 2-7, and estimation errors.

The drawing works on plain arrays (state rows [x, vx, y, vy], one per sample), so the offline
simulator (``plot_trajectories``) and the bag report (``los_observer.evaluation.bag_report``) draw
the same figure: ``draw_trajectory_axes`` and ``draw_error_axes`` fill one axes each, and
``plot_run`` puts both side by side in one PNG.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402  (the backend must be chosen first)
import numpy as np  # noqa: E402
from matplotlib.axes import Axes  # noqa: E402
from numpy.typing import ArrayLike, NDArray  # noqa: E402

from los_interfaces_py.measurement import X, Y  # noqa: E402
from los_interfaces_py.scenario import Scenario  # noqa: E402
from los_observer.simulation.offline import SimulationResult  # noqa: E402

LOS_LINES = 8  # about this many observer-target lines of sight are drawn


def trajectory_title(scenario: Scenario, delay_steps: int, predictor: bool) -> str:
    """'Scenario 6.4: v_R = 8 m/s, delay n = 2 (predictor on)'."""
    delay = f", delay n = {delay_steps} ({'predictor on' if predictor else 'no compensation'})"
    return (
        f"Scenario {scenario.name}: v_R = {scenario.robot.speed:g} "
        f"m/s{delay if delay_steps else ''}"
    )


def draw_trajectory_axes(
    ax: Axes,
    observer: ArrayLike,
    sensors: Sequence[tuple[str, tuple[float, float]]],
    target_true: NDArray[np.float64],
    robot_true: NDArray[np.float64],
    target_fused: NDArray[np.float64] | None = None,
    capture: tuple[float, float, float] | None = None,
    title: str = "",
) -> None:
    """The map: observer, sensors (name, position), true target and robot paths, fused target
    estimate (NaN rows skipped), the capture star at ``capture = (x, y, t)`` and a few
    observer-target lines of sight. State arrays are (K, 4) rows [x, vx, y, vy]."""
    observer = np.asarray(observer, dtype=float)
    ax.plot(*observer, "ko", markersize=9, label="observer")
    for name, position in sensors:
        ax.plot(*position, "k^", markersize=7)
        ax.annotate(name, position, textcoords="offset points", xytext=(5, -12), fontsize=8)
    ax.plot(
        target_true[:, X], target_true[:, Y], "-", color="tab:red", lw=2, label="target (true)"
    )
    if target_fused is not None:
        ax.plot(
            target_fused[:, X],
            target_fused[:, Y],
            ".",
            color="tab:orange",
            ms=2,
            label="target (fused estimate)",
        )
    ax.plot(robot_true[:, X], robot_true[:, Y], "-", color="tab:blue", lw=2, label="robot (true)")
    if len(target_true):
        ax.plot(target_true[0, X], target_true[0, Y], "s", color="tab:red")
    if len(robot_true):
        ax.plot(robot_true[0, X], robot_true[0, Y], "s", color="tab:blue")
    if capture is not None:
        ax.plot(
            capture[0],
            capture[1],
            "*",
            color="gold",
            mec="k",
            ms=16,
            label=f"capture t = {capture[2]:.1f} s",
        )
    step = max(1, len(target_true) // LOS_LINES)
    for k in range(0, len(target_true), step):
        ax.plot(
            [observer[0], target_true[k, X]],
            [observer[1], target_true[k, Y]],
            ":",
            color="grey",
            lw=0.7,
        )
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best", fontsize=8)
    ax.set_title(title, fontsize=10)


def position_error(
    estimate: NDArray[np.float64], truth: NDArray[np.float64]
) -> NDArray[np.float64]:
    """Per-row position error |(x, y) - (x, y)_true| of state rows (NaN where no estimate)."""
    return np.hypot(estimate[..., X] - truth[..., X], estimate[..., Y] - truth[..., Y])


def draw_error_axes(
    ax: Axes,
    t: ArrayLike,
    target_true: NDArray[np.float64],
    target_local: Mapping[str, NDArray[np.float64]],
    target_fused: NDArray[np.float64],
    los_deviation: ArrayLike | None = None,
    target_centralised: NDArray[np.float64] | None = None,
    title: str = "Target position error of each estimate",
) -> None:
    """Errors over time like the paper's Figures 5-7: the target position error of each
    sensor's local EKF (name -> (K, 4) rows), of the fused (and, if given and not all NaN,
    the centralised) estimate, and the robot's LOS deviation [m], all against ``t`` [s]."""
    for name, local in target_local.items():
        ax.plot(t, position_error(local, target_true), lw=0.8, label=f"{name} local EKF")
    ax.plot(
        t, position_error(target_fused, target_true), "k", lw=1.3, label="scalar-weighted fusion"
    )
    if target_centralised is not None and not np.all(np.isnan(target_centralised)):
        ax.plot(
            t,
            position_error(target_centralised, target_true),
            "--",
            color="tab:green",
            lw=1,
            label="centralised EKF",
        )
    if los_deviation is not None:
        ax.plot(t, los_deviation, color="tab:purple", lw=1, label="robot LOS deviation")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("target position error / LOS deviation [m]")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="upper right", fontsize=8)
    ax.set_title(title, fontsize=10)


def plot_run(
    scenario: Scenario,
    path: str | Path,
    t: ArrayLike,
    target_true: NDArray[np.float64],
    robot_true: NDArray[np.float64],
    target_fused: NDArray[np.float64],
    target_local: Mapping[str, NDArray[np.float64]],
    los_deviation: ArrayLike | None = None,
    capture: tuple[float, float, float] | None = None,
    target_centralised: NDArray[np.float64] | None = None,
    delay_steps: int | None = None,
    predictor: bool | None = None,
) -> Path:
    """One PNG: the trajectory map (left) and the errors over time (right). ``delay_steps`` and
    ``predictor`` default to the scenario's. Returns the path written."""
    delay_steps = scenario.delay.steps if delay_steps is None else delay_steps
    predictor = scenario.delay.predictor if predictor is None else predictor
    fig, (ax, ax_err) = plt.subplots(1, 2, figsize=(13, 6), gridspec_kw={"width_ratios": [1.3, 1]})
    try:
        draw_trajectory_axes(
            ax,
            scenario.observer,
            [(s.name, s.position) for s in scenario.sensors],
            target_true,
            robot_true,
            target_fused,
            capture,
            trajectory_title(scenario, delay_steps, predictor),
        )
        draw_error_axes(
            ax_err, t, target_true, target_local, target_fused, los_deviation, target_centralised
        )
        fig.tight_layout()
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        fig.savefig(path, dpi=110)
    finally:
        plt.close(fig)
    return path


def plot_trajectories(scenario: Scenario, result: SimulationResult, path: str | Path) -> Path:
    """Observer, sensors, true target and robot paths, fused target estimate; saved as PNG."""
    h = result.history
    capture_time = result.capture_time  # None exactly when the run did not capture
    capture = (
        (h.robot_true[-1, X], h.robot_true[-1, Y], capture_time)
        if result.captured and capture_time is not None
        else None
    )
    return plot_run(
        scenario,
        path,
        h.t,
        h.target_true,
        h.robot_true,
        h.target.fused,
        {name: h.target.local[:, i] for i, name in enumerate(result.sensor_names)},
        h.los_deviation,
        capture,
        h.target.centralised,
        result.delay_steps,
        result.predictor,
    )
