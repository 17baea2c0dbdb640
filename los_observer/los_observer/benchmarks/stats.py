"""Pure helpers of the benchmarks: percentiles, a log-log growth fit and the rate search.
No rclpy, no clock: every function takes its data as arguments."""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field


def percentile(values: Iterable[float], q: float) -> float:
    """The q-th percentile (0 <= q <= 100) with linear interpolation between order statistics
    (numpy's default, "linear"); NaN for no values."""
    data = sorted(float(v) for v in values)
    if not 0.0 <= q <= 100.0:
        raise ValueError(f"percentile must be in [0, 100], got {q}")
    if not data:
        return math.nan
    position = (len(data) - 1) * q / 100.0
    low = math.floor(position)
    high = min(low + 1, len(data) - 1)
    return data[low] + (data[high] - data[low]) * (position - low)


@dataclass(frozen=True)
class Summary:
    count: int
    p50: float
    p90: float
    p99: float
    max: float
    mean: float


def summarise(values: Sequence[float]) -> Summary:
    """Count, median, p90, p99, max and mean of a sample (NaN fields for an empty one)."""
    data = [float(v) for v in values]
    if not data:
        return Summary(0, math.nan, math.nan, math.nan, math.nan, math.nan)
    return Summary(
        len(data),
        percentile(data, 50),
        percentile(data, 90),
        percentile(data, 99),
        max(data),
        sum(data) / len(data),
    )


def growth_exponent(sizes: Sequence[float], times: Sequence[float]) -> float:
    """The exponent a of t ~ c N^a: the least-squares slope of log t against log N.

    Needs at least two distinct positive sizes and positive times."""
    if len(sizes) != len(times):
        raise ValueError("sizes and times differ in length")
    pairs = [(math.log(n), math.log(t)) for n, t in zip(sizes, times)]
    if any(not math.isfinite(x) or not math.isfinite(y) for x, y in pairs):
        raise ValueError("sizes and times must be positive and finite")
    if len({x for x, _ in pairs}) < 2:
        raise ValueError("need at least two distinct sizes")
    mean_x = sum(x for x, _ in pairs) / len(pairs)
    mean_y = sum(y for _, y in pairs) / len(pairs)
    sxx = sum((x - mean_x) ** 2 for x, _ in pairs)
    sxy = sum((x - mean_x) * (y - mean_y) for x, y in pairs)
    return sxy / sxx


@dataclass
class RateSearch:
    """The highest rate factor that passes a test: doubling from ``start`` until a rate fails
    (or ``max_rate`` passes), then bisection between the highest pass and the lowest fail
    until they are within ``rel_tol`` of each other or ``max_runs`` runs were made. When
    ``start`` fails, it halves down to ``min_rate`` first.

        search = RateSearch(start=2.0)
        while (rate := search.next_rate()) is not None:
            search.record(rate, run_at(rate))
        search.answer   # highest passing rate (None: none passed)
    """

    start: float = 2.0
    max_rate: float = 128.0
    min_rate: float = 0.25
    rel_tol: float = 0.1
    max_runs: int = 10
    tried: list[tuple[float, bool]] = field(default_factory=list)

    def __post_init__(self) -> None:
        if not 0 < self.min_rate <= self.start <= self.max_rate:
            raise ValueError("need 0 < min_rate <= start <= max_rate")
        if self.rel_tol <= 0 or self.max_runs < 1:
            raise ValueError("need rel_tol > 0 and max_runs >= 1")

    @property
    def highest_pass(self) -> float | None:
        passed = [rate for rate, ok in self.tried if ok]
        return max(passed) if passed else None

    @property
    def lowest_fail(self) -> float | None:
        failed = [rate for rate, ok in self.tried if not ok]
        return min(failed) if failed else None

    @property
    def answer(self) -> float | None:
        """The highest rate that passed below the lowest that failed (the search only tries
        rates between them, so that is its highest pass); None when none passed."""
        high = self.lowest_fail
        passed = [rate for rate, ok in self.tried if ok and (high is None or rate < high)]
        return max(passed) if passed else None

    def record(self, rate: float, passed: bool) -> None:
        self.tried.append((float(rate), bool(passed)))

    def next_rate(self) -> float | None:
        """The next rate to try, or None when the search is over."""
        if not self.tried:
            return self.start
        if len(self.tried) >= self.max_runs:
            return None
        low, high = self.answer, self.lowest_fail
        if high is None:  # everything passed so far: double
            if low >= self.max_rate:
                return None
            return min(low * 2.0, self.max_rate)
        if low is None:  # everything failed so far: halve
            if high <= self.min_rate:
                return None
            return max(high / 2.0, self.min_rate)
        if (high - low) <= self.rel_tol * low:
            return None
        return round((low + high) / 2.0, 3)
