"""Run metrics shared by the offline simulator and the graph's launcher (pure)."""
from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from los_interfaces_py.measurement import X, Y


def closest_approach(d0: ArrayLike, d1: ArrayLike) -> tuple[float, float]:
    """Minimum of |d0 + s (d1 - d0)| over s in [0, 1], and the s where it occurs: the closest
    robot-target distance within one sample step when both move in straight lines."""
    d0, d1 = np.asarray(d0, dtype=float), np.asarray(d1, dtype=float)
    delta = d1 - d0
    denom = float(delta @ delta)
    s = 0.0 if denom == 0.0 else float(np.clip(-(d0 @ delta) / denom, 0.0, 1.0))
    return float(np.linalg.norm(d0 + s * delta)), s


def line_distance(observer: ArrayLike, target: ArrayLike, point: ArrayLike) -> float:
    """Distance of ``point`` from the line through observer and target (the LOS deviation)."""
    observer, target, point = (np.asarray(v, dtype=float)[:2] for v in (observer, target, point))
    direction = target - observer
    norm = float(np.linalg.norm(direction))
    offset = point - observer
    if norm == 0.0:
        return float(np.linalg.norm(offset))
    return abs(direction[0] * offset[1] - direction[1] * offset[0]) / norm


def position_rmse(estimates: NDArray[np.float64], truth: NDArray[np.float64]) -> float:
    """RMSE of the (x, y) position of [x, vx, y, vy] rows; NaN rows (no estimate yet) skipped."""
    errors = np.hypot(estimates[..., X] - truth[..., X], estimates[..., Y] - truth[..., Y])
    return float(np.sqrt(np.nanmean(errors**2))) if np.any(np.isfinite(errors)) else float("nan")
