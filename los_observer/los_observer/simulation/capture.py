"""Capture detection and run statistics from a stream of true states (pure): the simulators
feed ``CaptureBatch`` every step of M runs; the graph's monitor and the bag report feed one
run's truths as they receive them to ``CaptureMonitor``, which runs the same rule."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from los_observer.simulation.metrics import (
    closest_approach_batch,
    line_distance_batch,
    position_rmse,
)


class CaptureBatch:
    """Capture detection for M runs fed in time order: ``add`` (t, target positions, robot
    positions) of the runs ``which``; capture is tested on the segment between consecutive
    samples (both moving in straight lines), the LOS deviation is taken at every sample before
    the capture. The offline and batched simulators feed it every step; the graph's monitor
    and the bag report feed one run through ``CaptureMonitor``."""

    def __init__(self, observer: Sequence[float], capture_radius: float, runs: int = 1) -> None:
        self.observer = np.asarray(observer, dtype=float)[:2]
        self.capture_radius = float(capture_radius)
        self.captured = np.zeros(runs, dtype=bool)
        self.capture_time = np.full(runs, np.nan)
        self.miss_distance = np.full(runs, np.inf)
        self.deviation_sum_sq, self.deviation_max = np.zeros(runs), np.full(runs, -np.inf)
        self.deviation_count = np.zeros(runs, dtype=np.int64)
        self.last_t: float | None = None
        self.last_relative = np.full((runs, 2), np.nan)  # target - robot at the last sample

    def add(
        self, t: float, target: ArrayLike, robot: ArrayLike, which: NDArray[np.int64] | None = None
    ) -> tuple[NDArray[np.bool_], NDArray[np.float64]]:
        """Take the sample at t of the runs ``which`` (default all; targets (2,) or (m, 2),
        robots (m, 2)); returns (captured now, LOS deviation at t, NaN once captured) of
        those runs."""
        which = np.arange(len(self.captured)) if which is None else np.asarray(which)
        target = np.broadcast_to(np.asarray(target, dtype=float)[..., :2], (len(which), 2))
        robot = np.asarray(robot, dtype=float)[..., :2].reshape(len(which), 2)
        relative = target - robot
        now = np.zeros(len(which), dtype=bool)
        if self.last_t is not None:
            open_ = ~self.captured[which]
            closest, fraction = closest_approach_batch(self.last_relative[which], relative)
            self.miss_distance[which] = np.where(
                open_, np.minimum(self.miss_distance[which], closest), self.miss_distance[which]
            )
            now = open_ & (closest <= self.capture_radius)
            self.capture_time[which[now]] = self.last_t + fraction[now] * (t - self.last_t)
            self.captured[which[now]] = True
        deviation = np.where(
            self.captured[which], np.nan, line_distance_batch(self.observer, target, robot)
        )
        counted = which[~self.captured[which]]
        self.deviation_sum_sq[counted] += deviation[~self.captured[which]] ** 2
        self.deviation_max[counted] = np.maximum(
            self.deviation_max[counted], deviation[~self.captured[which]]
        )
        self.deviation_count[counted] += 1
        self.last_t, self.last_relative[which] = float(t), relative
        return now, deviation

    @property
    def los_deviation_rms(self) -> NDArray[np.float64]:
        with np.errstate(invalid="ignore", divide="ignore"):
            return np.where(
                self.deviation_count > 0,
                np.sqrt(self.deviation_sum_sq / self.deviation_count),
                np.nan,
            )

    @property
    def los_deviation_max(self) -> NDArray[np.float64]:
        return np.where(self.deviation_count > 0, self.deviation_max, np.nan)


@dataclass
class CaptureMonitor:
    """One run's capture detection from a stream of (t, target, robot) in time order: the
    graph's monitor and the bag report feed it the truths they receive. Duplicates and
    out-of-order samples do not count."""

    observer: Sequence[float]
    capture_radius: float
    los_deviations: list[float] = field(default_factory=list)
    distances: list[float] = field(default_factory=list)
    _batch: CaptureBatch = field(init=False)

    def __post_init__(self) -> None:
        self._batch = CaptureBatch(self.observer, self.capture_radius, 1)

    def add(self, t: float, target_position: ArrayLike, robot_position: ArrayLike) -> bool:
        """Take one sample; returns True once the robot has captured the target."""
        batch = self._batch
        if batch.last_t is not None and t <= batch.last_t:
            return self.captured
        if self.captured:
            return True
        target, robot = (
            np.asarray(target_position, float)[:2],
            np.asarray(robot_position, float)[:2],
        )
        _, deviation = batch.add(t, target, robot[None])
        if not self.captured:
            self.los_deviations.append(float(deviation[0]))
            self.distances.append(float(np.linalg.norm(target - robot)))
        return self.captured

    @property
    def captured(self) -> bool:
        return bool(self._batch.captured[0])

    @property
    def capture_time(self) -> float | None:
        return float(self._batch.capture_time[0]) if self.captured else None

    @property
    def miss_distance(self) -> float:
        return float(self._batch.miss_distance[0])

    @property
    def los_deviation_rms(self) -> float:
        return (
            float(np.sqrt(np.mean(np.square(self.los_deviations))))
            if self.los_deviations
            else math.nan
        )

    @property
    def los_deviation_max(self) -> float:
        return float(np.max(self.los_deviations)) if self.los_deviations else math.nan


def rmse_by_stamp(estimates: Mapping[int, ArrayLike], truth: Mapping[int, ArrayLike]) -> float:
    """Position RMSE of estimates against truth over the stamps both have."""
    stamps = sorted(set(estimates) & set(truth))
    if not stamps:
        return math.nan
    return position_rmse(
        np.array([estimates[s] for s in stamps]), np.array([truth[s] for s in stamps])
    )
