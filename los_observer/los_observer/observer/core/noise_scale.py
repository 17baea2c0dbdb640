"""The process noise of one track estimated online (covariance matching, Mehra 1970): one
scale a (M,) of every filter's Q, shared by the track's N local filters, the health
monitor's reference and the centralised filter, so that the cross-covariance recursion (34)
still sees the Q that every filter used.

Each report of a sensor in the fusion gives its normalised innovation y^T S^-1 y against its
own filter's prediction, with S = H (F P F^T + a Q) H^T + R. Its expectation is
tr(S^-1 A) + (a_true / a) beta with beta = tr(S^-1 H a Q H^T) and A = S - H a Q H^T, so
tr(S^-1 A) = 2 - beta and

    a (y^T S^-1 y - 2 + beta)  has expectation  a_true beta.

Over the last W steps with reports the moment estimate of the scale is the ratio of the
sums of these two (reports in which the process noise is a large share of S count most),
clipped to [``MIN_SCALE``, ``max_scale``]. It is taken only when the window's mean normalised
innovation leaves its 99 % interval (``CONFIDENCE``: the scale in force does not explain the
innovations); inside it the scale is kept. In smooth motion the estimate is noise (the
process noise is a small share of S), and taking it at every step made the filters assume
too much noise (measured: fused RMSE 0.32 -> 0.51 m on hard_unequal_sensors with W = 4).
The scenario's process noise is the least the filters assume (scale 1). Gated-out reports
count too: a manoeuvre that the gate rejects is exactly what the scale is for.

Measured (docs/design.md, "Adaptive process noise"): experimental, off by default
(``estimation.noise_window`` 0).
"""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np
from numpy.typing import NDArray

from los_observer.observer.core.filter_bank import FilterBank
from los_observer.observer.core.health import chi2_even_quantile

Array = NDArray[np.float64]

#: The least scale of the file's process noise (the filters never assume a target smoother
#: than the scenario says).
MIN_SCALE = 1.0
#: The two-sided probability of the window's test of the scale in force.
CONFIDENCE = 0.99


def process_share(jac: Array, s: Array, q: Array) -> Array:
    """beta = tr(S^-1 H Q H^T) (...,) of linearisations H (..., 2, d) with innovation
    covariances S (..., 2, 2) at predictions whose process noise was Q (..., d, d)."""
    return np.trace(np.linalg.solve(s, jac @ q @ jac.mT), axis1=-2, axis2=-1)


def record(bank: FilterBank, nis: Array, beta: Array, counted: NDArray[np.bool_]) -> None:
    """Push one step's evidence into the bank's windows (M, W), in place: over the reports
    ``counted`` (M, U), the sums of a (nis - 2 + beta), of beta, of nis and their number. Runs
    without a counted report keep their windows."""
    ok = counted & np.isfinite(nis) & np.isfinite(beta)
    had = ok.any(axis=1)
    if not had.any() or not bank.adaptive:
        return
    rows = np.flatnonzero(had)
    step = (
        (bank.noise_evidence, bank.noise_scale * np.sum(np.where(ok, nis - 2.0 + beta, 0.0), 1)),
        (bank.noise_weight, np.sum(np.where(ok, beta, 0.0), axis=1)),
        (bank.noise_nis, np.sum(np.where(ok, nis, 0.0), axis=1)),
        (bank.noise_count, np.sum(ok, axis=1).astype(float)),
    )
    for window, value in step:
        window[rows, :-1] = window[rows, 1:]
        window[rows, -1] = value[rows]


def estimate(bank: FilterBank, max_scale: float) -> Array:
    """The next scale (M,): where the window's mean normalised innovation is outside its 99 %
    interval (chi-square of 2 n dof over n), the moment estimate (the ratio of the evidence's
    sums, clipped to [MIN_SCALE, max_scale]); inside it, the scale as it is (a scale that
    explains the innovations is kept, so that it neither drifts back nor chases noise)."""
    total = np.sum(bank.noise_weight, axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        ratio = np.clip(np.sum(bank.noise_evidence, axis=1) / total, MIN_SCALE, max_scale)
    count = np.sum(bank.noise_count, axis=1).astype(np.int64)
    low, high = _mean_interval(count)
    mean = np.sum(bank.noise_nis, axis=1) / np.maximum(count, 1)
    outside = (count > 0) & (total > 0.0) & ((mean < low) | (mean > high))
    return np.where(outside, ratio, bank.noise_scale)


def _mean_interval(count: NDArray[np.int64]) -> tuple[Array, Array]:
    """The 99 % interval of the mean of ``count`` (M,) chi-square 2-dof values."""
    bounds = np.array([_interval(int(k)) for k in count]).reshape(-1, 2)
    return bounds[:, 0], bounds[:, 1]


@lru_cache(maxsize=4096)
def _interval(k: int) -> tuple[float, float]:
    if k <= 0:
        return (0.0, math.inf)
    return (
        chi2_even_quantile(0.5 * (1.0 - CONFIDENCE), k) / k,
        chi2_even_quantile(0.5 * (1.0 + CONFIDENCE), k) / k,
    )


def scaled(p: Array, q: Array, scale: Array) -> tuple[Array, Array]:
    """A prediction's covariance P = F P F^T + Q and its Q (M, ..., d, d) with Q scaled by
    ``scale`` (M,): (P + (a - 1) Q, a Q)."""
    a = scale.reshape(scale.shape + (1,) * (q.ndim - 1))
    return p + (a - 1.0) * q, a * q
