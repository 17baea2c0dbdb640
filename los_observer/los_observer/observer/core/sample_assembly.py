"""Grouping detections by sample stamp before a fusion step (pure; time as arguments).

Detections of N sensors arrive separately. A sample (one stamp) is ready when every sensor
due at that stamp has reported, or when ``timeout_ns`` has passed since its first detection
arrived; it is then fused with the sensors it has (counted as a step with a missing sensor).
Samples are released strictly in stamp order; a detection for a stamp at or before the last
released one is rejected and counted. A [range, bearing] that no filter may take (not two
numbers, non-finite, negative range, bearing outside (-pi, pi]) is dropped from its report and
counted, so nothing but valid measurements ever leaves a sample.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from los_interfaces_py.measurement import measurement_problem


def usable_measurement(measurement: Any) -> tuple[NDArray[np.float64] | None, str | None]:
    """(measurement as a float [range, bearing] array, None), or (None, why it is unusable)."""
    try:
        z = np.asarray(measurement, dtype=float).reshape(-1)
    except (TypeError, ValueError, OverflowError):
        return None, "not a [range, bearing] pair"
    if z.shape != (2,):
        return None, "not a [range, bearing] pair"
    problem = measurement_problem(float(z[0]), float(z[1]))
    return (None, problem) if problem else (z, None)


UNKNOWN_OBJECT = "unknown object"
REPEATED_OBJECT = "repeated object"


@dataclass(frozen=True)
class Rejected:
    """One detection left out of a report, and why."""

    object_id: int
    range: float
    bearing: float
    reason: str


def select_measurements(
    detections: Sequence[Any], tracked: Sequence[int], max_range: float = math.inf
) -> tuple[dict[int, NDArray[np.float64]], list[Rejected]]:
    """The report of one detections message: {object id: [range, bearing]} of the ``tracked``
    objects, and every detection left out (another object, an unusable measurement, an object
    repeated in the message: its last valid detection is kept). ``detections`` have
    ``object_id``, ``range`` and ``bearing`` (``conversions.Detection``)."""
    objects: dict[int, NDArray[np.float64]] = {}
    rejected: list[Rejected] = []
    for detection in detections:
        object_id, rng, bearing = detection.object_id, detection.range, detection.bearing
        if object_id not in tracked:
            rejected.append(Rejected(object_id, rng, bearing, UNKNOWN_OBJECT))
            continue
        problem = measurement_problem(rng, bearing, max_range)
        if problem is not None:
            rejected.append(Rejected(object_id, rng, bearing, problem))
            continue
        if object_id in objects:
            rejected.append(
                Rejected(
                    object_id,
                    float(objects[object_id][0]),
                    float(objects[object_id][1]),
                    REPEATED_OBJECT,
                )
            )
        objects[object_id] = np.array([rng, bearing], dtype=float)
    return objects, rejected


@dataclass
class Sample:
    """The detections of one stamp: {sensor index: {object id: [range, bearing]}}."""

    stamp_ns: int
    first_arrival_ns: int
    due: frozenset[int]
    reports: dict[int, dict[int, NDArray[np.float64]]] = field(default_factory=dict)

    @property
    def complete(self) -> bool:
        return self.due.issubset(self.reports)

    @property
    def missing(self) -> list[int]:
        return sorted(self.due - set(self.reports))

    def measurements(self, object_id: int) -> dict[int, NDArray[np.float64]]:
        """{sensor index: [range, bearing]} of one object in this sample."""
        return {
            i: objects[object_id] for i, objects in self.reports.items() if object_id in objects
        }


class SampleAssembler:
    """Collects per-sensor detections into samples and releases them in stamp order."""

    def __init__(
        self,
        period_steps: Sequence[int],
        sample_time_ns: int,
        origin_ns: int | None,
        timeout_ns: int,
    ) -> None:
        if sample_time_ns <= 0 or timeout_ns < 0 or any(p < 1 for p in period_steps):
            raise ValueError("sample time must be > 0, timeout >= 0 and every period >= 1 step")
        self.period_steps = list(period_steps)
        self.sample_time_ns = int(sample_time_ns)
        self.origin_ns = origin_ns
        self.timeout_ns = int(timeout_ns)
        self.pending: dict[int, Sample] = {}
        self.last_released_ns: int | None = None
        self.rejected_late = 0
        self.rejected_off_grid = 0
        self.duplicates = 0
        self.released_incomplete = 0
        self.rejected_measurements = 0
        self.rejection_reasons: dict[str, int] = {}

    def step_index(self, stamp_ns: int) -> int:
        """Scenario step k of a stamp (origin: the time_origin, or the first stamp seen)."""
        # round half to even of the exact quotient, in integers (no float overflow for any stamp)
        q, r = divmod(stamp_ns - self._origin(stamp_ns), self.sample_time_ns)
        return int(q) + (
            1 if 2 * r > self.sample_time_ns or (2 * r == self.sample_time_ns and q % 2) else 0
        )

    def _origin(self, stamp_ns: int) -> int:
        """The origin [ns]: the time_origin, or else the first stamp seen (taken here)."""
        if self.origin_ns is None:
            self.origin_ns = stamp_ns
        return self.origin_ns

    def due_sensors(self, stamp_ns: int) -> frozenset[int]:
        k = self.step_index(stamp_ns)
        return frozenset(i for i, p in enumerate(self.period_steps) if k % p == 0)

    def add(
        self, sensor: int, stamp_ns: int, objects: Mapping[int, ArrayLike], arrival_ns: int
    ) -> list[Sample]:
        """Take one sensor's detections of one stamp; returns the samples now ready, in order.

        Unusable measurements are dropped (``rejected_measurements``, ``rejection_reasons``);
        the report still counts as the sensor's for this stamp."""
        if not 0 <= sensor < len(self.period_steps):
            raise ValueError(f"unknown sensor index {sensor}")
        if self.last_released_ns is not None and stamp_ns <= self.last_released_ns:
            self.rejected_late += 1
            return []
        if self.step_index(stamp_ns) * self.sample_time_ns + self._origin(stamp_ns) != stamp_ns:
            self.rejected_off_grid += 1
            return []
        sample = self.pending.get(stamp_ns)
        if sample is None:
            sample = self.pending[stamp_ns] = Sample(
                stamp_ns, arrival_ns, self.due_sensors(stamp_ns)
            )
        if sensor in sample.reports:
            self.duplicates += 1
            return []
        usable = {}
        for object_id, measurement in objects.items():
            z, problem = usable_measurement(measurement)
            if problem is not None:  # exactly when z is None
                self.rejected_measurements += 1
                self.rejection_reasons[problem] = self.rejection_reasons.get(problem, 0) + 1
            elif z is not None:
                usable[object_id] = z
        sample.reports[sensor] = usable
        return self.release(arrival_ns)

    def silent_stamps(self, now_ns: int, silence_ns: int) -> list[int]:
        """Grid stamps after the last released one that no sensor reported for ``silence_ns``
        (stamp <= now - silence, nothing pending at or before it): the observer predicts
        through them. They count as released: a detection arriving later for one is late."""
        if self.last_released_ns is None or self.origin_ns is None:
            return []
        stamps = []
        stamp = self.last_released_ns + self.sample_time_ns
        oldest_pending = min(self.pending) if self.pending else None
        while stamp <= now_ns - silence_ns and (oldest_pending is None or stamp < oldest_pending):
            if self.due_sensors(stamp):
                stamps.append(stamp)
            self.last_released_ns = stamp
            stamp += self.sample_time_ns
        return stamps

    def release(self, now_ns: int) -> list[Sample]:
        """Samples ready at ``now_ns``: complete ones, or timed-out ones, oldest first.

        A complete sample waits behind an older incomplete one until that one completes or
        times out, so that the filters always run forward in time.
        """
        ready = []
        for stamp in sorted(self.pending):
            sample = self.pending[stamp]
            timed_out = now_ns - sample.first_arrival_ns >= self.timeout_ns
            if not (sample.complete or timed_out):
                break
            if not sample.complete:
                self.released_incomplete += 1
            ready.append(self.pending.pop(stamp))
            self.last_released_ns = stamp
        return ready
