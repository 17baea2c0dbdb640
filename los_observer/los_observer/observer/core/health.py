"""Per-sensor health from the normalised innovations, for M runs at once (the node runs one):
a sensor whose stream stops being consistent (broken, biased, spoofed) is left out of the
fusion, with the reason as data, and taken back once it is consistent again.

Each report of sensor i gives two normalised innovations y^T S^-1 y, chi-square with 2
degrees of freedom when the sensor and the filters are right:
- ``own``: against its own filter's prediction (the tracker's ``nis``, before the gate);
- ``reference``: against the fused prediction of the other sensors still in (leave-one-out),
  whose errors are independent of this report's noise (the tracker fuses them by covariance
  intersection, compares in x, y, and gives a sensor in a reference only where it is much more
  precise than the sensor's detection: ``sensor_check.REFERENCE_RULE``, ``REFERENCE_PRECISION``).
The monitor keeps the last W of each per sensor and run. The mean of n of them, times n, is
chi-square with 2n degrees of freedom, so the mean is compared with
threshold(n) = chi2.ppf(p, 2n) / n (``window_thresholds``).

The rule (``HealthMonitor.observe``), per run:
- a sensor in the fusion fails when the mean of its own window exceeds threshold(n) at
  ``probability`` (n the reports in it, up to W), or, when the fusion of the others holds at
  least two sensors (so that a majority exists), the mean of its reference window does;
- a failing sensor is left out when it is the odd one out: at least as many of the sensors
  in pass as fail (when most fail together the motion model is wrong, e.g. the robot did not
  move as commanded, and no sensor is to blame); at most one per run and step (the worst,
  by mean / threshold), and never the last sensor in;
- a sensor left out is taken back when its last W reference innovations (against the fusion
  of the sensors in, all gathered since it was left out) average at most the threshold at
  ``recovery_probability`` < ``probability`` (the hysteresis). Its own filter is not used for
  that: while it is out it is not updated, so its covariance grows and its own innovations
  would look consistent whatever it reports.
With two sensors a disagreement between them says that one is wrong but not which; the own
test says which, when the wrong stream moves its filter's innovations (a jump, drift or noise
that the filter cannot follow, which the gate then rejects). A constant bias small enough for
the filter to follow is not found with two sensors; with three or more the reference test
finds it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]
OWN, REFERENCE = 1, 2  # which test left a sensor out (``HealthMonitor.reason_test``)
TEST_NAMES = {OWN: "inconsistent", REFERENCE: "inconsistent with the others"}
LEAVE_ONE_OUT_MIN = 2  # the reference test leaves a sensor out only against this many others


class HealthError(ValueError):
    """Invalid health monitor settings."""


def chi2_even_cdf(x: float, half_dof: int) -> float:
    """P(X <= x) for X chi-square with 2 k degrees of freedom (k = ``half_dof``): the Poisson
    sum 1 - exp(-x/2) sum_{j<k} (x/2)^j / j!, in logs (exact, no special functions)."""
    if x <= 0.0:
        return 0.0
    half = 0.5 * x
    terms = [j * math.log(half) - math.lgamma(j + 1) - half for j in range(half_dof)]
    top = max(terms)
    return 1.0 - math.exp(top) * sum(math.exp(t - top) for t in terms)


def chi2_even_quantile(probability: float, half_dof: int) -> float:
    """x with P(X <= x) = probability, X chi-square with 2 k degrees of freedom (bisection to
    1e-12 relative; chi2.ppf(p, 2 k) of scipy)."""
    if not 0.0 < probability < 1.0 or half_dof < 1:
        raise HealthError(
            f"need 0 < probability < 1 and k >= 1, got {probability!r}, {half_dof!r}"
        )
    low, high = 0.0, 2.0 * half_dof + 10.0
    while chi2_even_cdf(high, half_dof) < probability:
        high *= 2.0
    while high - low > 1e-12 * high:
        mid = 0.5 * (low + high)
        low, high = (mid, high) if chi2_even_cdf(mid, half_dof) < probability else (low, mid)
    return 0.5 * (low + high)


def window_thresholds(window: int, probability: float) -> Array:
    """(W + 1,): entry n is chi2.ppf(p, 2 n) / n, the largest mean of n consistent 2-dof
    normalised innovations at probability p (entry 0 is inf: no reports, no verdict)."""
    return np.array(_window_thresholds(window, probability))


@lru_cache(maxsize=64)
def _window_thresholds(window: int, probability: float) -> tuple[float, ...]:
    # every monitor of a batch, a sweep or a test asks for the same few (about 10 ms each)
    return (math.inf, *(chi2_even_quantile(probability, n) / n for n in range(1, window + 1)))


@dataclass(frozen=True)
class HealthSettings:
    """W reports per window (0: no monitor), the exclusion and the recovery probabilities."""

    window: int = 20
    probability: float = 0.999
    recovery_probability: float = 0.99

    def __post_init__(self) -> None:
        if self.window < 0:
            raise HealthError(f"health window must be >= 0 reports, got {self.window!r}")
        if not 0.0 < self.recovery_probability < self.probability < 1.0:
            raise HealthError(
                "health probabilities need 0 < recovery_probability < probability "
                f"< 1, got {self.recovery_probability!r} and {self.probability!r}"
            )

    @property
    def enabled(self) -> bool:
        return self.window > 0


@dataclass(frozen=True)
class Reason:
    """Why a sensor was left out: the test, the window's mean, its reports and the threshold."""

    test: int
    mean: float
    count: int
    threshold: float

    @property
    def text(self) -> str:
        """e.g. ``inconsistent: mean NIS 37.2 over 20 reports > 3.67``."""
        return (
            f"{TEST_NAMES[self.test]}: mean NIS {self.mean:.1f} over {self.count} report"
            f"{'s' if self.count != 1 else ''} > {self.threshold:.2f}"
        )


class NisWindows:
    """The last W values per (run, sensor), NaN where none; each sensor's slot advances with
    its reports (the same in every run), a clear empties one run's window."""

    STATE = ("values", "slot")  # its state arrays

    def __init__(self, runs: int, n_sensors: int, window: int) -> None:
        self.values = np.full((runs, n_sensors, window), np.nan)
        self.slot = np.zeros(n_sensors, dtype=np.int64)

    def push(self, reported: NDArray[np.bool_], values: Array) -> None:
        """Append ``values`` (M, N) of the sensors that reported (non-finite: nothing)."""
        for i in np.flatnonzero(reported):
            column = values[:, i]
            self.values[:, i, self.slot[i]] = np.where(np.isfinite(column), column, np.nan)
            self.slot[i] = (self.slot[i] + 1) % self.values.shape[2]

    def clear(self, mask: NDArray[np.bool_]) -> None:
        """Empty the windows where ``mask`` (M, N)."""
        self.values[mask] = np.nan

    def mean_count(self) -> tuple[Array, NDArray[np.int64]]:
        """(mean (M, N), reports (M, N)) of each window; the mean is NaN for an empty one."""
        count = np.sum(np.isfinite(self.values), axis=2)
        total = np.nansum(self.values, axis=2)
        with np.errstate(invalid="ignore", divide="ignore"):
            return np.where(count > 0, total / np.maximum(count, 1), np.nan), count

    def keep(self, mask: NDArray[np.bool_]) -> None:
        self.values = self.values[mask]


class HealthMonitor:
    #: The arrays of its state over the runs axis (with ``own`` and ``reference``'s).
    STATE = (
        "healthy",
        "exclusions",
        "recoveries",
        "reason_test",
        "reason_mean",
        "reason_count",
        "changed_at",
    )

    """Which sensors are in the fusion, per run (``healthy`` (M, N)), from their windows of
    own and reference normalised innovations; counters and the last reason per sensor."""

    def __init__(self, n_sensors: int, runs: int, settings: HealthSettings) -> None:
        if not settings.enabled:
            raise HealthError("a health monitor needs a window of at least one report")
        self.settings = settings
        w = settings.window
        self.exclude_above = window_thresholds(w, settings.probability)
        self.recover_at_most = float(window_thresholds(w, settings.recovery_probability)[w])
        self.own = NisWindows(runs, n_sensors, w)
        self.reference = NisWindows(runs, n_sensors, w)
        self.healthy = np.ones((runs, n_sensors), dtype=bool)
        self.exclusions = np.zeros((runs, n_sensors), dtype=np.int64)
        self.recoveries = np.zeros((runs, n_sensors), dtype=np.int64)
        self.reason_test = np.zeros((runs, n_sensors), dtype=np.int64)  # OWN, REFERENCE; 0: none
        self.reason_mean = np.full((runs, n_sensors), np.nan)
        self.reason_count = np.zeros((runs, n_sensors), dtype=np.int64)
        self.changed_at = np.full((runs, n_sensors), np.nan)  # time of the last change [s]

    def observe(
        self,
        t: float,
        reported: NDArray[np.bool_],
        own: Array,
        reference: Array,
        reference_size: NDArray[np.int64],
        available: NDArray[np.bool_],
    ) -> None:
        """Take one step's normalised innovations (M, N) of the sensors that ``reported`` (N,)
        (``reference_size`` (M, N): how many sensors the reference fusion held) and update
        who is in. ``available`` (N,): sensors with an estimate (started filters); the last
        healthy one of them is never left out."""
        self.own.push(reported, own)
        self.reference.push(reported, reference)
        self._recover(t)
        self._exclude(t, reported, reference_size, available)

    def _exclude(
        self,
        t: float,
        reported: NDArray[np.bool_],
        reference_size: NDArray[np.int64],
        available: NDArray[np.bool_],
    ) -> None:
        """Leave out at most one failing sensor per run, the worst, when it is the odd one out
        (at least as many of the sensors in pass as fail: when most fail together, the motion
        model is wrong, not a sensor) and not the last one in."""
        own_mean, own_count = self.own.mean_count()
        ref_mean, ref_count = self.reference.mean_count()
        own_ratio = own_mean / self.exclude_above[own_count]
        ref_ratio = np.where(
            reference_size >= LEAVE_ONE_OUT_MIN, ref_mean / self.exclude_above[ref_count], np.nan
        )
        ratio = np.fmax(np.nan_to_num(own_ratio, nan=0.0), np.nan_to_num(ref_ratio, nan=0.0))
        judged = self.healthy & available[None, :] & (own_count > 0)
        failing = judged & (ratio > 1.0)
        odd_one_out = np.sum(judged & ~failing, axis=1) >= np.sum(failing, axis=1)
        spare = np.sum(self.healthy & available[None, :], axis=1) > 1
        score = np.where(failing & reported[None, :], ratio, -np.inf)
        worst = np.argmax(score, axis=1)
        found = np.isfinite(score[np.arange(len(worst)), worst])
        own_ratio, ref_ratio = np.nan_to_num(own_ratio, nan=0.0), np.nan_to_num(ref_ratio, nan=0.0)
        for m in np.flatnonzero(spare & odd_one_out & found):
            i = worst[m]
            by_own = own_ratio[m, i] >= ref_ratio[m, i]
            mean, count = (
                (own_mean[m, i], own_count[m, i]) if by_own else (ref_mean[m, i], ref_count[m, i])
            )
            self.healthy[m, i] = False
            self.exclusions[m, i] += 1
            self.reason_test[m, i] = OWN if by_own else REFERENCE
            self.reason_mean[m, i], self.reason_count[m, i] = mean, count
            self.changed_at[m, i] = t
            # Its reference test starts afresh; the others' references held it until now.
            self.reference.clear(_run_mask(self.healthy.shape, int(m)))

    def _recover(self, t: float) -> None:
        """Take back every sensor left out whose last W reference innovations, all since it
        was left out, are consistent."""
        ref_mean, ref_count = self.reference.mean_count()
        full = ref_count >= self.settings.window
        back = ~self.healthy & full & (ref_mean <= self.recover_at_most)
        if not back.any():
            return
        self.healthy |= back
        self.recoveries += back
        self.changed_at = np.where(back, t, self.changed_at)
        self.own.clear(back)  # its own filter coasted while out: start its test afresh
        self.reference.clear(back)
        for m in np.flatnonzero(back.any(axis=1)):  # the others' references now hold it
            self.reference.clear(_run_mask(self.healthy.shape, int(m)) & self.healthy & ~back)

    def disagreeing(self) -> NDArray[np.bool_]:
        """(M, N): sensors in whose reference window fails, whatever the reference's size: with
        two sensors left a disagreement that says that one is wrong, not which (reported, no
        one left out)."""
        mean, count = self.reference.mean_count()
        with np.errstate(invalid="ignore"):
            return self.healthy & (mean > self.exclude_above[count])

    def reason(self, m: int, i: int) -> Reason | None:
        """Why sensor i of run m was last left out (None: never)."""
        if not self.reason_test[m, i]:
            return None
        test = int(self.reason_test[m, i])
        count = int(self.reason_count[m, i])
        return Reason(test, float(self.reason_mean[m, i]), count, float(self.exclude_above[count]))

    def keep(self, mask: NDArray[np.bool_]) -> None:
        """Drop the runs where ``mask`` is False."""
        self.own.keep(mask)
        self.reference.keep(mask)
        for name in self.STATE:
            setattr(self, name, getattr(self, name)[mask])


def _run_mask(shape: tuple[int, int], m: int) -> NDArray[np.bool_]:
    mask = np.zeros(shape, dtype=bool)
    mask[m] = True
    return mask
