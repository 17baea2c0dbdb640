"""The observer's diagnostics status (pure; time as an argument): from its counters, the last
fused sample, coasting, the missing sensors and the sensors' health, the level, the status
text and the key/value pairs that the node publishes on /diagnostics.

The text, first that applies: ``coasting: no detections for ... s[, commands withheld]``;
``fusing without <missing sensors>``; ``fusing without <sensor> (left out (<reason>))``;
``fusing`` (``fusing, sensors disagree (...)`` when the health monitor finds a disagreement)
or ``waiting for detections`` before the first fused sample. The level is WARN with missing
or left-out sensors, while coasting, after a saturated command or with a disagreement.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from enum import IntEnum
from typing import Any

import numpy as np
from numpy.typing import NDArray

from los_interfaces_py.timebase import NS_PER_S
from los_observer.observer.core.coasting import Coasting
from los_observer.observer.core.counters import ObserverCounters
from los_observer.observer.core.health_book import HealthReport
from los_observer.observer.core.resume import ResumeState
from los_observer.observer.core.sample_assembly import SampleAssembler


class Level(IntEnum):
    """The diagnostics level (the node maps it to diagnostic_msgs' OK / WARN)."""

    OK = 0
    WARN = 1


@dataclass
class LastFusion:
    """The last fused samples' view for the diagnostics: the sensors missing from the last one
    with detections, the target fusion's weights and the covariances' traces."""

    names: list[str]
    missing: list[str] = field(default_factory=list)
    weights: NDArray[np.float64] = field(init=False)
    traces: dict[str, float] = field(default_factory=dict)

    def __post_init__(self) -> None:
        self.weights = np.full(len(self.names), np.nan)

    def target(
        self, weights: NDArray, local_covariances: NDArray, fused_covariance: NDArray
    ) -> None:
        """A fused target estimate: its weights and the traces of the local and fused
        covariances."""
        self.weights = weights
        self.traces = {
            name: float(np.trace(local_covariances[i])) for i, name in enumerate(self.names)
        }
        self.traces["fused"] = float(np.trace(fused_covariance))


@dataclass(frozen=True)
class ObserverStatus:
    level: Level
    message: str
    values: dict[str, Any]


def track_reset_values(
    names: Sequence[str], target: Sequence[int], robot: Sequence[int]
) -> dict[str, Any]:
    """``track_resets`` (how often a track was lost and started again, ``track_loss``) and
    ``track_resets_by_filter`` naming them, from each tracker's counts per local filter (the
    sensors ``names``) and, last, the centralised reference."""
    filters = [*names, "centralised"]
    named = [
        f"{track} {name} {int(count)}"
        for track, counts in (("target", target), ("robot", robot))
        for name, count in zip(filters, counts)
        if count
    ]
    return {
        "track_resets": int(sum(target) + sum(robot)),
        "track_resets_by_filter": ", ".join(named) or "none",
    }


def noise_scale_values(target: float, robot: float) -> dict[str, Any]:
    """``noise_scale_target`` / ``noise_scale_robot``: the scale of each track's process noise
    the filters assume now (``noise_scale``; 1: the file's)."""
    return {"noise_scale_target": float(target), "noise_scale_robot": float(robot)}


def status_values(
    counters: ObserverCounters,
    last: LastFusion,
    gated: int,
    assembler: SampleAssembler,
    allowed: dict[str, Any],
    resume: ResumeState,
    health: HealthReport,
    coasting: bool,
    resets: dict[str, Any],
) -> dict[str, Any]:
    """The key/value pairs, in the published order."""
    values: dict[str, Any] = counters.values()
    values.update({f"weight_{name}": float(w) for name, w in zip(last.names, last.weights)})
    values.update({f"trace_P_{key}": v for key, v in last.traces.items()})
    values.update(counters.reason_values())
    values["gated_measurements"] = int(gated)
    values.update(resets)
    values["rejected_measurements"] = assembler.rejected_measurements
    values["late_detections"] = assembler.rejected_late
    values["off_grid_detections"] = assembler.rejected_off_grid
    values["duplicate_detections"] = assembler.duplicates
    values["missing_sensors"] = ",".join(last.missing)
    values.update(allowed)
    values.update(resume.values())
    values.update(health.values)
    values["coasting"] = str(coasting).lower()
    return values


def status_text(
    coasting: Coasting,
    now_ns: int,
    missing: Sequence[str],
    health: HealthReport,
    fused_any: bool,
) -> str:
    """The status message (module docstring: coasting > missing > left out > fusing)."""
    if coasting.since_ns is not None:
        withheld = ", commands withheld" if coasting.withholding(now_ns) else ""
        return (
            f"coasting: no detections for {(now_ns - coasting.since_ns) / NS_PER_S:.1f} s"
            + withheld
        )
    if missing:
        return f"fusing without {', '.join(missing)}"
    if health.left_out:
        return "fusing without " + ", ".join(
            f"{name} ({health.values['health_' + name]})" for name in health.left_out
        )
    if not fused_any:
        return "waiting for detections"
    if health.disagreeing:
        return f"fusing, sensors disagree ({health.disagreeing})"
    return "fusing"


def status_level(
    coasting: Coasting, missing: Sequence[str], health: HealthReport, saturated: int
) -> Level:
    """WARN with missing or left-out sensors, coasting, a saturated command, a disagreement."""
    warn = missing or health.left_out or coasting.active or saturated or health.disagreeing
    return Level.WARN if warn else Level.OK


def observer_status(
    *,
    counters: ObserverCounters,
    last: LastFusion,
    gated: int,
    assembler: SampleAssembler,
    allowed: dict[str, Any],
    resume: ResumeState,
    health: HealthReport,
    coasting: Coasting,
    now_ns: int,
    resets: dict[str, Any],
) -> ObserverStatus:
    """The level, the text and the values of the observer's diagnostics at ``now_ns``."""
    return ObserverStatus(
        status_level(coasting, last.missing, health, counters.law_saturated),
        status_text(coasting, now_ns, last.missing, health, counters.samples_fused > 0),
        status_values(
            counters, last, gated, assembler, allowed, resume, health, coasting.active, resets
        ),
    )
