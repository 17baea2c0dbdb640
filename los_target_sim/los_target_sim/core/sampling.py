"""The pairing of true states by stamp (pure: no rclpy, no clock; every time is an argument,
in integer nanoseconds of ROS time). The sample grid the stamps lie on is
``los_interfaces_py.timebase`` (``SampleGrid``, ``period_steps``).
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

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
            raise ValueError(
                f"robot_wait ({self.robot_wait_ns} ns) must be >= 0 and shorter than the "
                f"horizon ({self.horizon_ns} ns)"
            )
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
        if (self._last_released is not None and stamp_ns <= self._last_released) or (
            self._newest is not None and self._newest - stamp_ns > self.horizon_ns
        ):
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
        newest = self._newest
        if newest is None:  # nothing added since construction or restart(): nothing pending
            return released
        for stamp in sorted(self._pending):
            entry = self._pending[stamp]
            age = newest - stamp
            if entry.target is not None and entry.robot is not None:
                released.append(TruthPair(stamp, entry.target, entry.robot))
                self.counts["paired"] += 1
            elif (
                entry.target is not None
                and self.robot_wait_ns is not None
                and age >= self.robot_wait_ns
            ):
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
        keys = (
            "paired",
            "target_only",
            "unmatched_target",
            "unmatched_robot",
            "late",
            "duplicate",
            "overflow",
            "flushed",
        )
        return {**{k: int(self.counts[k]) for k in keys}, "pending": self.pending}
