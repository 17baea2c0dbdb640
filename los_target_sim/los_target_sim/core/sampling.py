"""The sample grid of the ROS graph and the pairing of true states by stamp (pure: no rclpy,
no clock; every time is an argument, in integer nanoseconds of ROS time).

Timing contract: sample stamps lie on the grid t_k = k * T_s of ROS time, in integer
nanoseconds k * round(T_s * 1e9). ``time_origin`` [s of ROS time] is scenario time t = 0; a
negative value means "the first grid point at or after my start". Scenario step n of grid
index k counts from the first grid point at or after the origin, and its scenario time is
n * T_s (the offline simulator's t = k * T_s, bit for bit) when the origin is on the grid,
t_k - origin otherwise.
"""
from __future__ import annotations

import math
from collections import Counter
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

NS_PER_S = 1_000_000_000
#: Tolerance on "a whole number of samples" (the scenario loader's).
PERIOD_TOLERANCE = 1e-6


def _ceil_div(a: int, b: int) -> int:
    return -(-a // b)


def seconds_to_ns(seconds: float) -> int:
    """Seconds -> integer nanoseconds (rounded); ValueError for a non-finite value."""
    if not math.isfinite(seconds):
        raise ValueError(f"non-finite time {seconds!r}")
    return int(round(seconds * NS_PER_S))


def sample_period_ns(sample_time: float) -> int:
    """round(sample_time * 1e9), which must be at least 1 ns."""
    if not math.isfinite(sample_time) or sample_time <= 0.0:
        raise ValueError(f"sample_time must be finite and > 0, got {sample_time!r}")
    period = seconds_to_ns(sample_time)
    if period < 1:
        raise ValueError(f"sample_time {sample_time!r} s is shorter than 1 ns")
    return period


def period_steps(rate: float, sample_time: float) -> int:
    """A sensor of ``rate`` Hz reports every this many samples; ValueError when 1/rate is not a
    whole number (>= 1) of sample times."""
    if not math.isfinite(rate) or rate <= 0.0:
        raise ValueError(f"must be finite and > 0, got {rate!r}")
    period = 1.0 / (rate * sample_time)
    if period < 1.0 - 1e-9 or abs(period - round(period)) > PERIOD_TOLERANCE:
        raise ValueError(f"the period 1/rate = {1.0 / rate!r} s must be a whole multiple (>= 1) of "
                         f"sample_time = {sample_time!r} s")
    return int(round(period))


def resolve_origin(time_origin: float, sample_ns: int, start_ns: int) -> int:
    """Scenario time 0 in ns of ROS time: ``time_origin`` when >= 0, else the first grid point at
    or after ``start_ns``."""
    if time_origin >= 0.0:
        return seconds_to_ns(time_origin)
    return _ceil_div(start_ns, sample_ns) * sample_ns


@dataclass(frozen=True)
class SampleGrid:
    """The grid t_k = k * sample_ns with the scenario's origin."""
    sample_time: float   # [s]
    origin_ns: int       # scenario time 0 [ns of ROS time]

    @classmethod
    def create(cls, sample_time: float, time_origin: float, start_ns: int) -> "SampleGrid":
        """The grid of a node that starts at ``start_ns`` (used only when time_origin < 0)."""
        return cls(float(sample_time), resolve_origin(time_origin, sample_period_ns(sample_time), start_ns))

    @property
    def sample_ns(self) -> int:
        return sample_period_ns(self.sample_time)

    @property
    def first_index(self) -> int:
        """The first grid index at or after the origin (scenario step 0)."""
        return _ceil_div(self.origin_ns, self.sample_ns)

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


# --------------------------------------------------------------------------- pairing
TARGET, ROBOT = "target", "robot"


@dataclass(frozen=True)
class TruthPair:
    """The target's and the robot's truth of one stamp; ``robot`` None: it did not arrive in time."""
    stamp_ns: int
    target: NDArray[np.float64]
    robot: NDArray[np.float64] | None


@dataclass
class _Entry:
    target: NDArray[np.float64] | None = None
    robot: NDArray[np.float64] | None = None


@dataclass
class TruthPairer:
    """Buffers target and robot truths by stamp and releases them in stamp order.

    Time here is data time: the newest truth stamp added (``newest``), never a clock. (A node's
    /clock, kept last-10, runs ahead of its queued input when the process falls behind; a wait
    measured on it would give up on robot truths that are merely queued.)

    ``pop_ready()`` walks the buffer from the oldest stamp: a complete pair is released; a
    target alone is released target-only once ``newest`` is ``robot_wait_ns`` past its stamp
    (never when ``robot_wait_ns`` is None); anything more than ``horizon_ns`` older than
    ``newest`` is dropped and counted as unmatched; otherwise the walk stops, so a later pair
    never overtakes an earlier stamp. Truths at or before the last released stamp, or more than
    the horizon older than ``newest``, are late. Counters (``counts``): paired, target_only,
    unmatched_target, unmatched_robot, late, duplicate, overflow.
    """
    horizon_ns: int
    robot_wait_ns: int | None = None
    max_pending: int = 1000
    counts: Counter = field(default_factory=Counter)
    _pending: dict[int, _Entry] = field(default_factory=dict, repr=False)
    _last_released: int | None = field(default=None, repr=False)
    _newest: int | None = field(default=None, repr=False)

    def __post_init__(self) -> None:
        if self.horizon_ns <= 0:
            raise ValueError(f"horizon must be > 0 ns, got {self.horizon_ns}")
        if self.robot_wait_ns is not None and not 0 <= self.robot_wait_ns < self.horizon_ns:
            raise ValueError(f"robot_wait ({self.robot_wait_ns} ns) must be >= 0 and shorter than the "
                             f"horizon ({self.horizon_ns} ns)")
        if self.max_pending < 1:
            raise ValueError("max_pending must be >= 1")

    @property
    def pending(self) -> int:
        """Stamps waiting in the buffer."""
        return len(self._pending)

    @property
    def last_released(self) -> int | None:
        return self._last_released

    @property
    def newest(self) -> int | None:
        """The newest stamp added: the pairer's notion of now."""
        return self._newest

    def add(self, source: str, stamp_ns: int, position: ArrayLike) -> str | None:
        """Buffer one truth (``source`` TARGET or ROBOT); returns why it was rejected, or None."""
        if source not in (TARGET, ROBOT):
            raise ValueError(f"source must be {TARGET!r} or {ROBOT!r}, got {source!r}")
        stamp_ns = int(stamp_ns)
        if (self._last_released is not None and stamp_ns <= self._last_released) \
                or (self._newest is not None and self._newest - stamp_ns > self.horizon_ns):
            self.counts["late"] += 1
            return "late"
        entry = self._pending.setdefault(stamp_ns, _Entry())
        if getattr(entry, source) is not None:
            self.counts["duplicate"] += 1
            return "duplicate"
        setattr(entry, source, np.array(position, dtype=float))
        self._newest = stamp_ns if self._newest is None else max(self._newest, stamp_ns)
        while len(self._pending) > self.max_pending:
            self._count_unmatched(self._pending.pop(min(self._pending)))
            self.counts["overflow"] += 1
        return None

    def pop_ready(self) -> list[TruthPair]:
        """The pairs that can be released now, in stamp order (see the class docstring)."""
        released: list[TruthPair] = []
        for stamp in sorted(self._pending):
            entry = self._pending[stamp]
            age = self._newest - stamp
            if entry.target is not None and entry.robot is not None:
                released.append(TruthPair(stamp, entry.target, entry.robot))
                self.counts["paired"] += 1
            elif entry.target is not None and self.robot_wait_ns is not None and age >= self.robot_wait_ns:
                released.append(TruthPair(stamp, entry.target, None))
                self.counts["target_only"] += 1
            elif age > self.horizon_ns:
                self._count_unmatched(entry)
                del self._pending[stamp]
                continue
            else:
                break
            del self._pending[stamp]
            self._last_released = stamp
        return released

    def restart(self) -> int:
        """Forget the buffer and the stamps seen (time went back: a new timeline); the counters
        are kept. Returns how many buffered stamps were dropped (counted as ``flushed``)."""
        dropped = len(self._pending)
        self.counts["flushed"] += dropped
        self._pending.clear()
        self._last_released = self._newest = None
        return dropped

    def _count_unmatched(self, entry: _Entry) -> None:
        if entry.target is not None:
            self.counts["unmatched_target"] += 1
        if entry.robot is not None:
            self.counts["unmatched_robot"] += 1

    def summary(self) -> dict[str, Any]:
        """Counters and the buffer size, for diagnostics."""
        keys = ("paired", "target_only", "unmatched_target", "unmatched_robot", "late", "duplicate", "overflow",
                "flushed")
        return {**{k: int(self.counts[k]) for k in keys}, "pending": self.pending}
