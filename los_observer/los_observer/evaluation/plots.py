"""Figures of a Monte Carlo evaluation (``los_observer.evaluation.estimation``): position RMSE
against the PCRB, average NEES with its 95 % band, and the LOS deviation against the command delay.
Each function saves one PNG and returns its path.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402  (the backend must be chosen first)
import numpy as np  # noqa: E402

from los_observer.evaluation.estimation import STATE_DOF, EstimationMetrics, nees_interval  # noqa: E402
from los_observer.evaluation.summaries import GuidanceRow, GuidanceSummary  # noqa: E402

COLOURS = {"fused": "tab:red", "centralised": "k"}
LOCAL_COLOURS = ["tab:blue", "tab:green", "tab:purple", "tab:brown", "tab:olive", "tab:cyan"]


def _colour(name: str, local_names: Sequence[str]) -> str:
    if name in COLOURS:
        return COLOURS[name]
    return LOCAL_COLOURS[list(local_names).index(name) % len(LOCAL_COLOURS)]


def _positive(values: np.ndarray) -> np.ndarray:
    """NaN where a log axis cannot show the value."""
    values = np.asarray(values, dtype=float)
    return np.where(values > 0, values, np.nan)


def _save(fig: Any, path: str | Path) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_position_rmse(metrics: EstimationMetrics, path: str | Path, title: str = "") -> Path:
    """Position RMSE over time of every estimator with sqrt(tr PCRB) (all sensors: dashed black;
    each local EKF's own-sensor bound: dotted in its colour), target and robot panels, log y."""
    fig, axes = plt.subplots(2, 1, figsize=(9, 7.5), sharex=True)
    for ax, name in zip(axes, ("target", "robot")):
        track = metrics.tracks[name]
        for est_name, est in track.estimators.items():
            colour = _colour(est_name, track.local_names)
            ax.plot(
                metrics.t,
                _positive(est.position_rmse_t),
                color=colour,
                lw=1.6 if est_name in COLOURS else 1.0,
                label=f"{est_name} ({est.position_rmse:.3g} m)",
            )
            if est_name in track.local_names:
                ax.plot(metrics.t, _positive(est.pcrb_position_t), ":", color=colour, lw=1.0)
        ax.plot(
            metrics.t,
            _positive(track.pcrb_position_t),
            "--",
            color="0.4",
            lw=1.4,
            label=f"sqrt PCRB, all sensors ({track.pcrb_position:.3g} m)",
        )
        ax.set_yscale("log")
        ax.set_ylabel("position RMSE [m]")
        ax.set_title(f"{name} (dotted: each sensor's own bound)", fontsize=10)
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=8, loc="upper right")
    axes[-1].set_xlabel("t [s]")
    fig.suptitle(title or f"Position RMSE over {metrics.runs} runs against the PCRB")
    fig.tight_layout()
    return _save(fig, path)


def plot_nees(
    metrics: EstimationMetrics,
    path: str | Path,
    estimators: Sequence[str] = ("fused", "centralised"),
    title: str = "",
) -> Path:
    """Average 4-dof NEES over the runs at each step for ``estimators`` with the 95 % interval of
    an average over that step's runs (grey band), target and robot panels, log y."""
    fig, axes = plt.subplots(2, 1, figsize=(9, 7.5), sharex=True)
    for ax, name in zip(axes, ("target", "robot")):
        track = metrics.tracks[name]
        shown = [e for e in estimators if e in track.estimators]
        if shown:
            low, high = nees_interval(
                STATE_DOF, track.estimators[shown[0]].samples_t, metrics.confidence
            )
            ax.fill_between(
                metrics.t,
                low,
                high,
                color="0.8",
                step="mid",
                label=f"{metrics.confidence:.0%} interval ({metrics.runs} runs)",
            )
        ax.axhline(STATE_DOF, color="0.4", lw=0.8, ls="--")
        for est_name in shown:
            est = track.estimators[est_name]
            ax.plot(
                metrics.t,
                _positive(est.nees_t),
                color=_colour(est_name, track.local_names),
                lw=1.2,
                label=f"{est_name} (mean {est.nees:.3g}, "
                f"{est.nees_in_interval:.0%} of steps inside)",
            )
        ax.set_yscale("log")
        ax.set_ylabel("average NEES (4 dof)")
        ax.set_title(name, fontsize=10)
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=8, loc="upper right")
    axes[-1].set_xlabel("t [s]")
    fig.suptitle(title or "Filter consistency: average NEES over the runs")
    fig.tight_layout()
    return _save(fig, path)


def predictor_stops_helping(rows: Sequence[GuidanceRow]) -> int | None:
    """The smallest delay n > 0 at which the predictor's LOS deviation rms is no longer below the
    uncompensated one (None: it helps at every n measured with both)."""
    on = {int(r.n): r.guidance.los_deviation_rms for r in rows if r.predictor}
    off = {int(r.n): r.guidance.los_deviation_rms for r in rows if not r.predictor}
    for n in sorted(set(on) & set(off)):
        if n > 0 and on[n] is not None and off[n] is not None and on[n] >= off[n]:
            return n
    return None


def plot_delay_sweep(rows: Sequence[GuidanceRow], path: str | Path, title: str = "") -> Path:
    """LOS deviation rms, capture rate and mean capture time against the delay n, predictor on
    and off (the rows' n, predictor and guidance summary). A
    vertical line marks the smallest n where the predictor stops lowering the LOS deviation."""
    fig, axes = plt.subplots(
        3, 1, figsize=(8, 8.5), sharex=True, gridspec_kw={"height_ratios": [2, 1, 1]}
    )
    keys: list[tuple[Callable[[GuidanceSummary], float | None], str]] = [
        (lambda g: g.los_deviation_rms, "LOS deviation rms [m]"),
        (lambda g: g.capture_rate, "capture rate"),
        (lambda g: g.capture_time_mean, "capture time mean [s]"),
    ]
    for predictor, colour, marker, label in (
        (True, "tab:red", "o", "predictor on"),
        (False, "tab:blue", "s", "no compensation"),
    ):
        chosen = sorted((r for r in rows if bool(r.predictor) == predictor), key=lambda r: r.n)
        n = [r.n for r in chosen]
        for ax, (key, _) in zip(axes, keys):
            values = [np.nan if (v := key(r.guidance)) is None else v for r in chosen]
            ax.plot(n, values, marker=marker, color=colour, label=label)
    stop = predictor_stops_helping(rows)
    for ax, (_, ylabel) in zip(axes, keys):
        ax.set_ylabel(ylabel)
        ax.grid(True, alpha=0.3)
        if stop is not None:
            ax.axvline(stop, color="0.3", ls="--", lw=1.0)
    axes[0].set_yscale("log")
    axes[1].set_ylim(-0.05, 1.05)
    if stop is not None:
        axes[0].axvline(
            stop, color="0.3", ls="--", lw=1.0, label=f"predictor stops helping (n = {stop})"
        )
    else:
        axes[0].plot([], [], " ", label="predictor helps at every n > 0")
    axes[0].legend(fontsize=8)
    axes[-1].set_xlabel("delay n [samples]")
    all_n = sorted({int(r.n) for r in rows})
    axes[-1].set_xticks(all_n)
    fig.suptitle(title or "Command delay: LOS deviation and capture, predictor on and off")
    fig.tight_layout()
    return _save(fig, path)
