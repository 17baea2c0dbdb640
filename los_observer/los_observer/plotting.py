"""Figures of an offline run: trajectories like the paper's Figures 2-7, and estimation errors."""
from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402  (the backend must be chosen first)
import numpy as np  # noqa: E402

from los_interfaces_py.measurement import X, Y  # noqa: E402
from los_interfaces_py.scenario import Scenario  # noqa: E402
from los_observer.offline import SimulationResult  # noqa: E402


def plot_trajectories(scenario: Scenario, result: SimulationResult, path: str | Path) -> Path:
    """Observer, sensors, true target and robot paths, fused target estimate; saved as PNG."""
    h = result.history
    fig, (ax, ax_err) = plt.subplots(1, 2, figsize=(13, 6), gridspec_kw={"width_ratios": [1.3, 1]})
    ax.plot(*scenario.observer, "ko", markersize=9, label="observer")
    for sensor in scenario.sensors:
        ax.plot(*sensor.position, "k^", markersize=7)
        ax.annotate(sensor.name, sensor.position, textcoords="offset points", xytext=(5, -12), fontsize=8)
    ax.plot(h.target_true[:, X], h.target_true[:, Y], "-", color="tab:red", lw=2, label="target (true)")
    ax.plot(h.target_fused[:, X], h.target_fused[:, Y], ".", color="tab:orange", ms=2, label="target (fused estimate)")
    ax.plot(h.robot_true[:, X], h.robot_true[:, Y], "-", color="tab:blue", lw=2, label="robot (true)")
    ax.plot(h.target_true[0, X], h.target_true[0, Y], "s", color="tab:red")
    ax.plot(h.robot_true[0, X], h.robot_true[0, Y], "s", color="tab:blue")
    if result.captured:
        ax.plot(h.robot_true[-1, X], h.robot_true[-1, Y], "*", color="gold", mec="k", ms=16,
                label=f"capture t = {result.capture_time:.1f} s")
    step = max(1, len(h.t) // 8)
    for k in range(0, len(h.t), step):
        ax.plot([scenario.observer[0], h.target_true[k, X]], [scenario.observer[1], h.target_true[k, Y]],
                ":", color="grey", lw=0.7)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best", fontsize=8)
    delay = f", delay n = {result.delay_steps} ({'predictor on' if result.predictor else 'no compensation'})"
    ax.set_title(f"Scenario {scenario.name}: v_R = {scenario.robot.speed:g} m/s{delay if result.delay_steps else ''}",
                 fontsize=10)

    def position_error(estimate: np.ndarray) -> np.ndarray:
        return np.hypot(estimate[..., X] - h.target_true[:, X], estimate[..., Y] - h.target_true[:, Y])

    for i, name in enumerate(result.sensor_names):
        ax_err.plot(h.t, position_error(h.target_local[:, i]), lw=0.8, label=f"{name} local EKF")
    ax_err.plot(h.t, position_error(h.target_fused), "k", lw=1.3, label="scalar-weighted fusion")
    if not np.all(np.isnan(h.target_centralised)):
        ax_err.plot(h.t, position_error(h.target_centralised), "--", color="tab:green", lw=1, label="centralised EKF")
    ax_err.plot(h.t, h.los_deviation, color="tab:purple", lw=1, label="robot LOS deviation")
    ax_err.set_xlabel("t [s]")
    ax_err.set_ylabel("target position error / LOS deviation [m]")
    ax_err.grid(True, alpha=0.3)
    ax_err.legend(loc="upper right", fontsize=8)
    ax_err.set_title("Target position error of each estimate", fontsize=10)
    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
