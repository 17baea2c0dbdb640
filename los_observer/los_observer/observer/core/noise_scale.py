"""The process noise of one track estimated online (covariance matching, Mehra 1970): one
scale a (M,) of every filter's Q, shared by the track's N local filters, the health
monitor's reference and the centralised filter, so that the cross-covariance recursion (34)
still sees the Q that every filter used.

Each report of a sensor in the fusion gives its normalised innovation y^T S^-1 y against its
own filter's prediction, with S = H (F P F^T + a Q) H^T + R. Its expectation is
tr(S^-1 A) + (a_true / a) beta with beta = tr(S^-1 H a Q H^T) and A = S - H a Q H^T, so
tr(S^-1 A) = 2 - beta and

    a (y^T S^-1 y - 2 + beta)  has expectation  a_true beta.

Over the last W steps with reports, a_hat = sum of the first / sum of beta estimates the
scale (reports in which the process noise is a large share of S count most), with the
interval a_hat +- Z sd (the first's variance 4 a^2 per report, chi-square with 2 dof). The
scale in force is kept while the interval holds it, and otherwise moved to the interval's
nearer end, within [``MIN_SCALE``, ``max_scale``]: in smooth motion the process noise is a
small share of S, a_hat is mostly noise and its interval wide, and the scale stays; after a
corner the innovations leave no doubt and it moves at once. The scenario's process noise is
the least the filters assume (scale 1). Gated-out reports count too: a manoeuvre that the
gate rejects is exactly what the scale is for.

Measured against the alternatives (taking a_hat at every step; taking it only when the mean
normalised innovation leaves its 99 % interval): docs/design.md, "Adaptive process noise".
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from los_observer.observer.core.filter_bank import FilterBank

Array = NDArray[np.float64]

#: The least scale of the file's process noise (the filters never assume a target smoother
#: than the scenario says).
MIN_SCALE = 1.0
#: The half-width of the estimate's interval in standard deviations (chosen on dodging,
#: hard_unequal_sensors and 6.3a: 2 and 3 moved the scale in smooth motion, docs/design.md).
Z = 4.0


def process_share(jac: Array, s: Array, q: Array) -> Array:
    """beta = tr(S^-1 H Q H^T) (...,) of linearisations H (..., 2, d) with innovation
    covariances S (..., 2, 2) at predictions whose process noise was Q (..., d, d)."""
    return np.trace(np.linalg.solve(s, jac @ q @ jac.mT), axis1=-2, axis2=-1)


def record(bank: FilterBank, nis: Array, beta: Array, counted: NDArray[np.bool_]) -> None:
    """Push one step's evidence into the bank's windows (M, W), in place: over the reports
    ``counted`` (M, U), the sums of a (nis - 2 + beta), of beta and of the first's variance
    4 a^2 (chi-square, 2 dof). Runs without a counted report keep their windows."""
    ok = counted & np.isfinite(nis) & np.isfinite(beta)
    had = ok.any(axis=1)
    if not had.any() or not bank.adaptive:
        return
    rows = np.flatnonzero(had)
    a = bank.noise_scale
    step = (
        (bank.noise_evidence, a * np.sum(np.where(ok, nis - 2.0 + beta, 0.0), axis=1)),
        (bank.noise_weight, np.sum(np.where(ok, beta, 0.0), axis=1)),
        (bank.noise_variance, 4.0 * a**2 * np.sum(ok, axis=1)),
    )
    for window, value in step:
        window[rows, :-1] = window[rows, 1:]
        window[rows, -1] = value[rows]


def estimate(bank: FilterBank, max_scale: float) -> Array:
    """The next scale (M,): the window's estimate a_hat = sum(evidence) / sum(weight) with its
    interval a_hat +- Z sqrt(sum(variance)) / sum(weight); the scale in force where the
    interval holds it, else the interval's nearer end (so a noisy estimate moves it little),
    clipped to [MIN_SCALE, max_scale]."""
    total = np.sum(bank.noise_weight, axis=1)
    known = total > 0.0
    safe = np.where(known, total, 1.0)
    centre = np.sum(bank.noise_evidence, axis=1) / safe
    half = Z * np.sqrt(np.sum(bank.noise_variance, axis=1)) / safe
    a = bank.noise_scale
    low, high = centre - half, centre + half
    moved = np.where(low > a, low, np.where(high < a, high, a))
    return np.where(known, np.clip(moved, MIN_SCALE, max_scale), a)


def scaled(p: Array, q: Array, scale: Array) -> tuple[Array, Array]:
    """A prediction's covariance P = F P F^T + Q and its Q (M, ..., d, d) with Q scaled by
    ``scale`` (M,): (P + (a - 1) Q, a Q)."""
    a = scale.reshape(scale.shape + (1,) * (q.ndim - 1))
    return p + (a - 1.0) * q, a * q
