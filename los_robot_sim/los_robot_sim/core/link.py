"""A delay line for messages on one link (the latency injector of the command path).

Pure: numpy only, no rclpy, no clock. Times are integer nanoseconds passed in by the caller
(ROS time in the node). Each pushed payload is either dropped (probability p) or scheduled
for release at ``arrival + max(0, delay + u)``, ``u ~ U[-jitter, +jitter]``; ``pop_due(now)``
hands back every payload whose release time has come, in release order (arrival order for
equal release times). Jitter can therefore reorder messages, as a real network can.

The random stream is ``numpy.random.default_rng(seed)`` and every push draws exactly two
numbers (drop, jitter) whatever the settings, so a given seed gives the same sequence of
decisions for the same sequence of pushes.
"""

from __future__ import annotations

import heapq
import math
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np

from los_interfaces_py.timebase import seconds_to_ns


class Released(NamedTuple):
    """One released payload: when it arrived and when it was scheduled to leave [ns]."""

    payload: Any
    arrival_ns: int
    release_ns: int


@dataclass(frozen=True)
class DelayStats:
    """Statistics of the delays actually applied (release instant - arrival) [ns]."""

    count: int
    mean_ns: float
    min_ns: int | None
    max_ns: int | None
    last_ns: int | None


class DelayLine:
    """Fixed delay plus uniform jitter, with random drops and a bounded queue."""

    def __init__(
        self,
        delay_s: float,
        jitter_s: float = 0.0,
        drop_probability: float = 0.0,
        seed: int = 0,
        max_pending: int | None = None,
    ) -> None:
        for name, value in (("delay_s", delay_s), ("jitter_s", jitter_s)):
            if not (math.isfinite(value) and value >= 0.0):
                raise ValueError(f"{name} must be finite and >= 0, got {value!r}")
        if not (0.0 <= drop_probability <= 1.0):
            raise ValueError(f"drop_probability must be in [0, 1], got {drop_probability!r}")
        if max_pending is not None and max_pending < 1:
            raise ValueError(f"max_pending must be >= 1 or None, got {max_pending!r}")
        self.delay_ns = seconds_to_ns(delay_s)
        self.jitter_s = float(jitter_s)
        self.drop_probability = float(drop_probability)
        self.max_pending = max_pending
        self._rng = np.random.default_rng(seed)
        self._queue: list[tuple[int, int, int, Any]] = []  # (release, sequence, arrival, payload)
        self._sequence = 0
        self.received = 0
        self.dropped = 0  # by the drop draw
        self.overflowed = 0  # refused because max_pending payloads were already waiting
        self.released = 0
        self.flushed = 0  # waiting payloads dropped by flush()
        self._delay_sum = 0
        self._delay_min: int | None = None
        self._delay_max: int | None = None
        self._delay_last: int | None = None
        self.max_release_lateness_ns = 0  # how long after its release time a payload was popped

    @property
    def pending(self) -> int:
        """Payloads waiting for their release time."""
        return len(self._queue)

    def next_release_ns(self) -> int | None:
        """The earliest scheduled release time, or None when nothing waits."""
        return self._queue[0][0] if self._queue else None

    def push(self, payload: Any, arrival_ns: int) -> int | None:
        """Take one payload that arrived at ``arrival_ns``; its release time [ns], or None if dropped."""
        arrival_ns = int(arrival_ns)
        self.received += 1
        drop_draw, jitter_draw = self._rng.random(2)
        if drop_draw < self.drop_probability:
            self.dropped += 1
            return None
        if self.max_pending is not None and len(self._queue) >= self.max_pending:
            self.overflowed += 1
            return None
        jitter_ns = seconds_to_ns(self.jitter_s * (2.0 * jitter_draw - 1.0))
        release_ns = arrival_ns + max(0, self.delay_ns + jitter_ns)
        heapq.heappush(self._queue, (release_ns, self._sequence, arrival_ns, payload))
        self._sequence += 1
        return release_ns

    def flush(self, seed: int | None = None) -> int:
        """Drop every waiting payload (time went back: their release times belong to the old
        timeline), counted in ``flushed``, and with ``seed`` start the drop and jitter draws
        again from it. Returns how many were dropped."""
        dropped = len(self._queue)
        self.flushed += dropped
        self._queue.clear()
        if seed is not None:
            self._rng = np.random.default_rng(seed)
        return dropped

    def pop_due(self, now_ns: int) -> list[Released]:
        """Every payload with release time <= ``now_ns``, in release order."""
        now_ns = int(now_ns)
        out: list[Released] = []
        while self._queue and self._queue[0][0] <= now_ns:
            release_ns, _, arrival_ns, payload = heapq.heappop(self._queue)
            applied = now_ns - arrival_ns
            self.released += 1
            self._delay_sum += applied
            self._delay_min = applied if self._delay_min is None else min(self._delay_min, applied)
            self._delay_max = applied if self._delay_max is None else max(self._delay_max, applied)
            self._delay_last = applied
            self.max_release_lateness_ns = max(self.max_release_lateness_ns, now_ns - release_ns)
            out.append(Released(payload, arrival_ns, release_ns))
        return out

    def stats(self) -> DelayStats:
        """Applied delays so far: ``now`` at release minus arrival, over every released payload."""
        mean = self._delay_sum / self.released if self.released else math.nan
        return DelayStats(self.released, mean, self._delay_min, self._delay_max, self._delay_last)
