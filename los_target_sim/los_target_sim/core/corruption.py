"""Fault injection: a sensor whose detections are replaced, in given intervals of scenario
time, by plausible wrong values (finite, within range limits): a broken, biased or spoofed
stream, for the observer's health monitor to find. The range_sensor node and the batched
offline simulator both run ``Corruptor.apply`` on the clean detections, so the same seeds
give the same corrupted values in both.

Kinds (``CORRUPTION_KINDS``):
- ``offset``: [range + dr, bearing + db] (a biased sensor; range kept >= 0);
- ``random``: range uniform in [0, max_range), bearing uniform in [-pi, pi) (a spoofer, or
  a broken sensor reporting clutter), drawn from default_rng([sensor seed..., corruption
  seed, step]), so a stamp's draw does not depend on what was drawn before;
- ``stale``: the clean detection of ``stale_delay`` s before (a replay of old values; the
  oldest one kept while the stream is younger than that).
The clean draws are made as without the fault, so the rest of the run is unchanged.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from los_interfaces_py.measurement import wrap_angle

Array = NDArray[np.float64]
CORRUPTION_KINDS = ("offset", "random", "stale")


class CorruptionError(ValueError):
    """Invalid corruption settings; the message names the setting."""


@dataclass(frozen=True)
class CorruptionSpec:
    """What to corrupt: half-open intervals [start, end) of scenario time [s], the kind, and
    each kind's setting."""

    intervals: tuple[tuple[float, float], ...]
    kind: str = "random"
    offset: tuple[float, float] = (10.0, 0.05)  # [m, rad] added to [range, bearing] (offset)
    max_range: float = 500.0  # [m] the random ranges' limit (random)
    stale_delay: float = 5.0  # [s] how old the replayed detections are (stale)
    seed: int = 0  # the random draws' own seed

    def __post_init__(self) -> None:
        if self.kind not in CORRUPTION_KINDS:
            raise CorruptionError(
                f"corruption: must be one of {', '.join(CORRUPTION_KINDS)}, got {self.kind!r}"
            )
        for start, end in self.intervals:
            if not (math.isfinite(start) and math.isfinite(end) and 0.0 <= start < end):
                raise CorruptionError(
                    f"corrupt_intervals: each needs finite 0 <= start < end, got [{start}, {end}]"
                )
        if len(self.offset) != 2 or not all(math.isfinite(v) for v in self.offset):
            raise CorruptionError(
                f"corrupt_offset: must be [dr, db], two finite numbers, got {self.offset!r}"
            )
        for name, value in (
            ("corrupt_max_range", self.max_range),
            ("corrupt_stale_delay", self.stale_delay),
        ):
            if not (math.isfinite(value) and value > 0.0):
                raise CorruptionError(f"{name}: must be finite and > 0, got {value!r}")
        if self.seed < 0:
            raise CorruptionError(f"corrupt_seed: must be >= 0, got {self.seed!r}")

    def active(self, scenario_time: float) -> bool:
        """True when ``scenario_time`` lies in one of the intervals."""
        return any(start <= scenario_time < end for start, end in self.intervals)


def corrupted_values(spec: CorruptionSpec, clean: Array, uniform: Array, stale: Array) -> Array:
    """The corrupted [range, bearing] (..., 2) of clean ones (..., 2), from uniforms in [0, 1)
    (..., 2) (kind random) and the stale detections (..., 2) (kind stale)."""
    clean = np.asarray(clean, dtype=float)
    if spec.kind == "offset":
        rng = np.maximum(clean[..., 0] + spec.offset[0], 0.0)
        bearing = clean[..., 1] + spec.offset[1]
    elif spec.kind == "random":
        rng, bearing = spec.max_range * uniform[..., 0], -math.pi + 2.0 * math.pi * uniform[..., 1]
    else:
        rng, bearing = stale[..., 0], stale[..., 1]
    wrapped = np.asarray(wrap_angle(bearing), dtype=float).reshape(np.shape(rng))
    return np.stack([rng, wrapped], axis=-1)


class Corruptor:
    """One sensor's corruption for M runs (the node runs one): ``apply`` takes each report's
    clean detections (M, objects, 2), keeps them for the stale kind, and returns what the
    sensor publishes. ``seeds``: per run the sensor's seed material (``sensor.sensor_seed``)."""

    def __init__(
        self, spec: CorruptionSpec, sample_time: float, seeds: Sequence[int | Sequence[int]]
    ) -> None:
        self.spec = spec
        self.sample_time = float(sample_time)
        self.seeds = [list(np.atleast_1d(np.asarray(s, dtype=np.int64)).tolist()) for s in seeds]
        self.delay_steps = max(int(round(spec.stale_delay / self.sample_time)), 1)
        self.history: dict[int, Array] = {}
        self.corrupted = 0  # reports corrupted (of run 0, the node's count)

    def apply(self, step: int, clean: Array) -> Array:
        """What is published at scenario step ``step`` for the clean detections (M, objects, 2)."""
        clean = np.asarray(clean, dtype=float)
        self.history[step] = clean.copy()
        for old in [s for s in self.history if s < step - self.delay_steps]:
            del self.history[old]
        if not self.spec.active(step * self.sample_time):
            return clean
        self.corrupted += 1
        uniform = self._uniforms(step, clean.shape[1:]) if self.spec.kind == "random" else None
        stale = self.history[min(self.history)] if self.spec.kind == "stale" else None
        return corrupted_values(self.spec, clean, uniform, stale)

    def _uniforms(self, step: int, shape: tuple[int, ...]) -> Array:
        """(M, *shape) uniforms in [0, 1), run m's from default_rng([its seed..., seed, step])."""
        return np.stack(
            [
                np.random.default_rng([*seed, self.spec.seed, int(step)]).random(shape)
                for seed in self.seeds
            ]
        )

    def keep(self, mask: NDArray[np.bool_]) -> None:
        """Drop the runs where ``mask`` is False."""
        self.seeds = [seed for seed, kept in zip(self.seeds, mask) if kept]
        self.history = {step: values[mask] for step, values in self.history.items()}


def parse_corruption(text: str) -> tuple[str, float, float, str]:
    """``SENSOR:START:END[:KIND]`` (the command lines' --corrupt) as (sensor, start, end, kind),
    KIND random by default; raises CorruptionError saying what is wrong."""
    parts = text.split(":")
    kind = parts.pop() if len(parts) == 4 else "random"
    if kind not in CORRUPTION_KINDS:
        raise CorruptionError(
            f"KIND must be one of {', '.join(CORRUPTION_KINDS)}, got {kind!r} in {text!r}"
        )
    try:
        name, start, end = parts[0], float(parts[1]), float(parts[2])
    except (IndexError, ValueError):
        name, start, end = "", math.nan, math.nan
    if (
        len(parts) != 3
        or not name
        or not (math.isfinite(start) and math.isfinite(end) and 0.0 <= start < end)
    ):
        raise CorruptionError(
            f"expected SENSOR:START:END[:KIND] with 0 <= START < END, got {text!r}"
        )
    return name, start, end, kind


def corruption_specs(
    corruptions: Sequence[tuple[str, float, float, str]],
) -> dict[str, CorruptionSpec]:
    """Sensor name -> CorruptionSpec of parsed corruptions (every interval of a sensor in one
    spec, one kind per sensor: CorruptionError otherwise)."""
    intervals: dict[str, list[tuple[float, float]]] = {}
    kinds: dict[str, set[str]] = {}
    for sensor, start, end, kind in corruptions:
        intervals.setdefault(sensor, []).append((start, end))
        kinds.setdefault(sensor, set()).add(kind)
    for sensor, found in kinds.items():
        if len(found) > 1:
            raise CorruptionError(
                f"one kind per sensor, {sensor} was given {', '.join(sorted(found))}"
            )
    return {
        sensor: CorruptionSpec(tuple(sorted(spans)), next(iter(kinds[sensor])))
        for sensor, spans in intervals.items()
    }
