"""A range-bearing sensor at a known, fixed position, as a radar reports detections.

The paper's h_i is the range from the observer alone; a single fixed station that measures
only range cannot tell where on the circle of that radius the object is, so here each
sensor also measures bearing. Noise is white Gaussian, independent between range and
bearing and between sensors, drawn from the sensor's own seeded generator.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from los_interfaces_py.measurement import range_bearing, wrap_angle
from los_interfaces_py.scenario import SensorSpec


def sensor_seed(spec_seed: int, run_seed: int | None) -> int | list[int]:
    """The seed of a sensor's generator: its own seed, or [run seed, own seed] in a Monte
    Carlo run, so that the draws differ per run and stay independent between sensors."""
    return spec_seed if run_seed is None else [int(run_seed), int(spec_seed)]


def noisy_range_bearing(
    true_range_bearing: ArrayLike, noise: ArrayLike, sigma_range: float, sigma_bearing: float
) -> NDArray[np.float64]:
    """Noisy [range, bearing] (..., 2) from true ones (..., 2) and standard normals (..., 2):
    range >= 0, bearing in (-pi, pi]. A draw that would make the range negative is reflected
    through the sensor (range |r|, bearing + pi): the same point, as a radar would report it."""
    truth, draw = np.asarray(true_range_bearing, dtype=float), np.asarray(noise, dtype=float)
    rng = truth[..., 0] + sigma_range * draw[..., 0]
    bearing = truth[..., 1] + sigma_bearing * draw[..., 1]
    negative = rng < 0.0
    rng = np.where(negative, -rng, rng)
    bearing = np.where(negative, bearing + math.pi, bearing)
    return np.stack(
        [rng, np.asarray(wrap_angle(bearing), dtype=float).reshape(np.shape(rng))], axis=-1
    )


class RangeBearingSensor:
    """Noisy [range, bearing] of any point, reported every ``period_steps`` sample steps."""

    def __init__(
        self,
        name: str,
        position: Sequence[float],
        sigma_range: float,
        sigma_bearing: float,
        period_steps: int = 1,
        seed: int | Sequence[int] = 0,
    ) -> None:
        if (
            sigma_range < 0
            or sigma_bearing < 0
            or not (math.isfinite(sigma_range) and math.isfinite(sigma_bearing))
        ):
            raise ValueError(f"sensor {name}: noise standard deviations must be finite and >= 0")
        if period_steps < 1:
            raise ValueError(f"sensor {name}: period_steps must be >= 1")
        self.name = name
        self.position = np.array([float(position[0]), float(position[1])])
        self.sigma_range, self.sigma_bearing = float(sigma_range), float(sigma_bearing)
        self.period_steps = int(period_steps)
        self._rng = np.random.default_rng(seed)

    @classmethod
    def from_spec(
        cls, spec: SensorSpec, period_steps: int, run_seed: int | None = None
    ) -> RangeBearingSensor:
        """Build from a scenario's sensor; ``run_seed`` makes the draws differ per Monte Carlo run."""
        return cls(
            spec.name,
            spec.position,
            spec.sigma_range,
            spec.sigma_bearing,
            period_steps,
            sensor_seed(spec.seed, run_seed),
        )

    @property
    def noise_covariance(self) -> NDArray[np.float64]:
        """R_i = diag(sigma_range^2, sigma_bearing^2)."""
        return np.diag([self.sigma_range**2, self.sigma_bearing**2])

    def reports_at(self, step: int) -> bool:
        """True at the sample steps where this sensor produces a detection."""
        return step % self.period_steps == 0

    def measure(self, position: ArrayLike) -> NDArray[np.float64]:
        """A noisy [range, bearing] of ``position`` (``noisy_range_bearing``)."""
        return noisy_range_bearing(
            range_bearing(position, self.position),
            self._rng.standard_normal(2),
            self.sigma_range,
            self.sigma_bearing,
        )


def silent_intervals(flat: Sequence[float]) -> list[tuple[float, float]]:
    """``[start0, end0, start1, end1, ...]`` (scenario seconds) as ordered ``(start, end)``
    pairs, each half-open ``[start, end)``; raises ValueError naming what is wrong."""
    values = [float(v) for v in flat]
    if len(values) % 2:
        raise ValueError(
            f"expected [start0, end0, start1, end1, ...] (an even count), got {list(flat)!r}"
        )
    pairs = list(zip(values[0::2], values[1::2]))
    for start, end in pairs:
        if not (math.isfinite(start) and math.isfinite(end) and 0.0 <= start < end):
            raise ValueError(
                f"each interval needs finite 0 <= start < end, got [{start!r}, {end!r}]"
            )
    return sorted(pairs)


def is_silent(intervals: Sequence[tuple[float, float]], scenario_time: float) -> bool:
    """True when ``scenario_time`` lies in one of the half-open ``intervals``."""
    return any(start <= scenario_time < end for start, end in intervals)
