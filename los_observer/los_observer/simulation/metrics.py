"""Run metrics shared by the offline simulator and the graph's launcher (pure)."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from los_interfaces_py.measurement import X, Y


def closest_approach_batch(
    d0: ArrayLike, d1: ArrayLike
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Minimum of |d0 + s (d1 - d0)| over s in [0, 1] for relative positions (..., 2), and the
    s where it occurs: the closest robot-target distance within one sample step when both move
    in straight lines."""
    d0, d1 = np.asarray(d0, dtype=float), np.asarray(d1, dtype=float)
    delta = d1 - d0
    denom = np.einsum("...i,...i->...", delta, delta)
    with np.errstate(divide="ignore", invalid="ignore"):
        s = np.where(
            denom == 0.0, 0.0, np.clip(-np.einsum("...i,...i->...", d0, delta) / denom, 0.0, 1.0)
        )
    return np.linalg.norm(d0 + s[..., None] * delta, axis=-1), s


def closest_approach(d0: ArrayLike, d1: ArrayLike) -> tuple[float, float]:
    """``closest_approach_batch`` of one pair of relative positions."""
    closest, s = closest_approach_batch(d0, d1)
    return float(closest), float(s)


def line_distance_batch(
    observer: ArrayLike, target: ArrayLike, points: ArrayLike
) -> NDArray[np.float64]:
    """Distance of points (..., 2) from the line through observer and target (..., 2): the
    LOS deviation (the distance from the observer where the two coincide)."""
    observer = np.asarray(observer, dtype=float)[..., :2]
    direction = np.asarray(target, dtype=float)[..., :2] - observer
    offset = np.asarray(points, dtype=float)[..., :2] - observer
    norm = np.linalg.norm(direction, axis=-1)
    cross = np.abs(direction[..., 0] * offset[..., 1] - direction[..., 1] * offset[..., 0])
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(norm == 0.0, np.linalg.norm(offset, axis=-1), cross / norm)


def line_distance(observer: ArrayLike, target: ArrayLike, point: ArrayLike) -> float:
    """``line_distance_batch`` of one point."""
    return float(line_distance_batch(observer, target, point))


def position_rmse(estimates: NDArray[np.float64], truth: NDArray[np.float64]) -> float:
    """RMSE of the (x, y) position of [x, vx, y, vy] rows; NaN rows (no estimate yet) skipped."""
    errors = np.hypot(estimates[..., X] - truth[..., X], estimates[..., Y] - truth[..., Y])
    return float(np.sqrt(np.nanmean(errors**2))) if np.any(np.isfinite(errors)) else float("nan")
