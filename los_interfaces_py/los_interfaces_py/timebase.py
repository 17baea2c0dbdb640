"""The one time base of the workspace (pure: no rclpy, no clock; every time is an argument).

Units. Stamps and instants are integer nanoseconds of ROS time; durations in parameters and
scenario files are float seconds, converted once, by ``seconds_to_ns`` (round half to even
of ``seconds * 1e9`` in double precision; an ``int`` converts exactly).

Sample grid. Sample stamps lie on the grid t_k = k * T_s of ROS time, in integer ns
k * sample_period_ns(T_s), the period round(T_s * 1e9) being at least 1 ns
(``sample_time_problem`` is the one check of a sample time). ``time_origin`` [s of ROS
time] is scenario time t = 0; a negative value means "the first grid point at or after my
start" (``resolve_origin``). Scenario step n of grid index k counts from the first grid
point at or after the origin, and its scenario time is n * T_s (the offline simulator's
t = k * T_s, bit for bit) when the origin is on the grid, t_k - origin otherwise
(``SampleGrid``).

Sensor period rule. A sensor of rate r [Hz] reports every 1 / (r T_s) samples, which must be
a whole number >= 1 within ``PERIOD_TOLERANCE`` (``period_steps``); it reports at the
scenario steps that are multiples of it.

Every error is a :class:`TimeBaseError` (a ValueError) whose message says what is wrong.
"""

from __future__ import annotations

import math
import operator
import sys
from dataclasses import dataclass
from typing import Any

NS_PER_S = 1_000_000_000
#: Tolerance on "a whole number of samples" for the sensor period 1 / (rate T_s).
PERIOD_TOLERANCE = 1e-6
#: The least sensor period, in samples, taken for one sample (a float's slack below 1).
_PERIOD_FLOOR = 1.0 - 1e-9


class TimeBaseError(ValueError):
    """A time, a sample time or a rate that the time base cannot use."""


# --------------------------------------------------------------------------- seconds <-> ns
def _as_float(seconds: Any) -> float:  # anything: float() itself is the check
    if isinstance(seconds, (str, bytes, bytearray)):
        raise TimeBaseError(f"time in seconds must be a number, got {seconds!r}")
    try:
        return float(seconds)
    except (TypeError, ValueError, OverflowError):
        raise TimeBaseError(f"time in seconds must be a number, got {seconds!r}") from None


def seconds_to_ns(seconds: float) -> int:
    """Seconds -> integer nanoseconds.

    An ``int`` (not a bool) converts exactly; anything else is taken as a float and rounded,
    half to even, from ``float(seconds) * 1e9``. Raises TimeBaseError for a non-number (a
    string, None, ...), a non-finite value, or one whose nanoseconds exceed the float range.
    """
    if isinstance(seconds, int) and not isinstance(seconds, bool):
        if abs(seconds) * NS_PER_S > sys.float_info.max:
            raise TimeBaseError(f"time {seconds!r} s out of range")
        return seconds * NS_PER_S
    value = _as_float(seconds)
    if not math.isfinite(value):
        raise TimeBaseError(f"non-finite time {seconds!r}")
    if not math.isfinite(value * NS_PER_S):
        raise TimeBaseError(f"time {seconds!r} s out of range")
    return int(round(value * NS_PER_S))


def seconds_problem(seconds: float) -> str | None:
    """Why ``seconds_to_ns(seconds)`` would refuse ``seconds``, or None."""
    try:
        seconds_to_ns(seconds)
    except TimeBaseError as error:
        return str(error)
    return None


def ns_to_seconds(ns: int) -> float:
    """Integer nanoseconds -> seconds (the correctly rounded quotient ns / 1e9)."""
    return operator.index(ns) / NS_PER_S


# --------------------------------------------------------------------------- sample time
def sample_time_problem(sample_time: float) -> str | None:
    """Why ``sample_time`` [s] cannot be a sample time (a finite number > 0, at least 1 ns
    once rounded to ns, its ns within the float range), or None. The message leaves the
    name out: callers prefix it."""
    if (
        isinstance(sample_time, bool)
        or not isinstance(sample_time, (int, float))
        or not math.isfinite(sample_time)
        or sample_time <= 0.0
    ):
        return f"must be finite and > 0, got {sample_time!r}"
    problem = seconds_problem(float(sample_time))  # its nanoseconds overflow a float
    if problem:
        return problem
    if seconds_to_ns(float(sample_time)) < 1:
        return f"{sample_time!r} s is shorter than 1 ns"
    return None


def check_sample_time(sample_time: float) -> float:
    """``sample_time`` as a float; TimeBaseError ("sample_time ...") if it is not one."""
    problem = sample_time_problem(sample_time)
    if problem:
        raise TimeBaseError(f"sample_time {problem}")
    return float(sample_time)


def sample_period_ns(sample_time: float) -> int:
    """The grid period round(sample_time * 1e9) [ns], at least 1; TimeBaseError otherwise."""
    return seconds_to_ns(check_sample_time(sample_time))


# --------------------------------------------------------------------------- the grid
def index_at_or_after(stamp_ns: int, sample_ns: int) -> int:
    """The first grid index k with k * sample_ns >= stamp_ns (a ceiling division)."""
    return -(-int(stamp_ns) // int(sample_ns))


def resolve_origin(time_origin: float, sample_ns: int, start_ns: int) -> int:
    """Scenario time 0 in ns of ROS time: ``time_origin`` [s] when >= 0, else the first grid
    point at or after ``start_ns``."""
    if time_origin >= 0.0:
        return seconds_to_ns(time_origin)
    return index_at_or_after(start_ns, sample_ns) * sample_ns


@dataclass(frozen=True)
class SampleGrid:
    """The grid t_k = k * sample_ns with the scenario's origin (see the module docstring)."""

    sample_time: float  # [s]
    origin_ns: int  # scenario time 0 [ns of ROS time]

    @classmethod
    def create(cls, sample_time: float, time_origin: float, start_ns: int) -> SampleGrid:
        """The grid of a node that starts at ``start_ns`` (used only when time_origin < 0)."""
        return cls(
            float(sample_time),
            resolve_origin(time_origin, sample_period_ns(sample_time), start_ns),
        )

    @property
    def sample_ns(self) -> int:
        return sample_period_ns(self.sample_time)

    @property
    def first_index(self) -> int:
        """The first grid index at or after the origin (scenario step 0)."""
        return index_at_or_after(self.origin_ns, self.sample_ns)

    @property
    def origin_on_grid(self) -> bool:
        return self.origin_ns % self.sample_ns == 0

    def stamp(self, index: int) -> int:
        """t_k [ns]."""
        return index * self.sample_ns

    def index(self, stamp_ns: int) -> int | None:
        """The grid index of a stamp, or None when the stamp is not on the grid."""
        k, rest = divmod(int(stamp_ns), self.sample_ns)
        return None if rest else k

    def scenario_step(self, index: int) -> int:
        """Scenario step n of grid index k (negative before the origin)."""
        return index - self.first_index

    def scenario_time(self, index: int) -> float:
        """Scenario time [s] of grid index k: n * T_s (origin on the grid) or t_k - origin."""
        if self.origin_on_grid:
            return self.scenario_step(index) * self.sample_time
        return (self.stamp(index) - self.origin_ns) / NS_PER_S

    def due(self, next_index: int, now_ns: int) -> range:
        """Grid indices k >= next_index, at or after the origin, with t_k <= now."""
        return range(max(next_index, self.first_index), now_ns // self.sample_ns + 1)

    def reports(self, index: int, period_steps: int) -> bool:
        """Does a sensor reporting every ``period_steps`` samples report at grid index k?"""
        step = self.scenario_step(index)
        return step >= 0 and step % period_steps == 0


# --------------------------------------------------------------------------- sensor period
def sensor_period(rate: float, sample_time: float) -> float:
    """The period 1 / (rate T_s) of a sensor, in samples, not rounded (inf: it never reports
    within a float's range). ``rate`` and ``sample_time`` must be > 0."""
    product = rate * sample_time
    return 1.0 / product if product > 0.0 else math.inf


def period_steps(rate: float, sample_time: float) -> int:
    """A sensor of ``rate`` Hz reports every this many samples of ``sample_time`` s.

    Raises TimeBaseError when ``rate`` is not finite and > 0, or when 1 / (rate T_s) is not a
    whole number >= 1 (within PERIOD_TOLERANCE)."""
    if (
        isinstance(rate, bool)
        or not isinstance(rate, (int, float))
        or not math.isfinite(rate)
        or rate <= 0.0
    ):
        raise TimeBaseError(f"must be finite and > 0, got {rate!r}")
    sample_time = check_sample_time(sample_time)
    period = sensor_period(rate, sample_time)
    if (
        not math.isfinite(period)
        or period < _PERIOD_FLOOR
        or abs(period - round(period)) > PERIOD_TOLERANCE
    ):
        raise TimeBaseError(
            f"the sensor period 1/rate = {1.0 / rate!r} s must be a whole "
            f"multiple (>= 1) of sample_time = {sample_time!r} s"
        )
    return int(round(period))
