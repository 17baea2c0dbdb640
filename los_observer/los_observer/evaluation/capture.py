"""Capture detection and run statistics from a stream of true states (pure; the graph's
launcher feeds it the truths it receives; the offline simulator computes the same)."""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Mapping, Sequence

import numpy as np
from numpy.typing import ArrayLike

from los_observer.evaluation.metrics import closest_approach, line_distance, position_rmse


@dataclass
class CaptureMonitor:
    """Feed (t, target position, robot position) in time order; it detects capture on the
    segment between consecutive samples, as the offline simulator does."""
    observer: Sequence[float]
    capture_radius: float
    captured: bool = False
    capture_time: float | None = None
    miss_distance: float = math.inf
    los_deviations: list[float] = field(default_factory=list)
    distances: list[float] = field(default_factory=list)
    _last: tuple[float, np.ndarray, np.ndarray] | None = None

    def add(self, t: float, target_position: ArrayLike, robot_position: ArrayLike) -> bool:
        """Take one sample; returns True once the robot has captured the target."""
        target, robot = np.asarray(target_position, float)[:2], np.asarray(robot_position, float)[:2]
        if self._last is not None and t <= self._last[0]:
            return self.captured  # duplicates and out-of-order samples do not count
        if self._last is not None and not self.captured:
            t0, target0, robot0 = self._last
            closest, fraction = closest_approach(target0 - robot0, target - robot)
            self.miss_distance = min(self.miss_distance, closest)
            if closest <= self.capture_radius:
                self.captured, self.capture_time = True, t0 + fraction * (t - t0)
        if not self.captured:
            self.los_deviations.append(line_distance(self.observer, target, robot))
            self.distances.append(float(np.linalg.norm(target - robot)))
        self._last = (t, target, robot)
        return self.captured

    @property
    def los_deviation_rms(self) -> float:
        return float(np.sqrt(np.mean(np.square(self.los_deviations)))) if self.los_deviations else math.nan

    @property
    def los_deviation_max(self) -> float:
        return float(np.max(self.los_deviations)) if self.los_deviations else math.nan


def rmse_by_stamp(estimates: Mapping[int, ArrayLike], truth: Mapping[int, ArrayLike]) -> float:
    """Position RMSE of estimates against truth over the stamps both have."""
    stamps = sorted(set(estimates) & set(truth))
    if not stamps:
        return math.nan
    return position_rmse(np.array([estimates[s] for s in stamps]), np.array([truth[s] for s in stamps]))
