"""The sensors' health as the observer reports it (pure; time as an argument): who is in each
track's fusion, how often each sensor was left out and taken back, the last reason, and the
``health_*`` diagnostic values. The counts live here, not in the filters' ``HealthMonitor``
(``health.py``), so that they survive a reset of the filters.

``HealthBook.note`` compares each track's monitor with what it saw last and returns the
changes as ``HealthEvent`` (the node logs them); ``HealthBook.report`` gives the diagnostics.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from los_observer.observer.core.health import HealthMonitor, HealthSettings

#: (track name, its health monitor or None when it has none), e.g. ("target", monitor)
Monitors = Sequence[tuple[str, HealthMonitor | None]]


@dataclass(frozen=True)
class HealthEvent:
    """A sensor left out of a track's fusion (``left_out``) or taken back, with the log line."""

    sensor: str
    track: str
    left_out: bool
    text: str


@dataclass(frozen=True)
class HealthReport:
    """The ``health_*`` diagnostic values, the sensors left out now and who disagrees."""

    values: dict[str, Any]
    left_out: list[str]
    disagreeing: str  # e.g. "target: sensor_1, sensor_2"; empty when none (or no monitor)


class HealthBook:
    """Per sensor: exclusions, recoveries, the last reason per track; per track: who is in."""

    def __init__(self, names: Sequence[str], settings: HealthSettings) -> None:
        self.names = list(names)
        self.settings = settings
        self.fused: dict[str, NDArray[np.bool_]] = {}  # track: which sensors are in its fusion
        self.exclusions = dict.fromkeys(self.names, 0)
        self.recoveries = dict.fromkeys(self.names, 0)
        self.reasons: dict[tuple[str, str], str] = {}  # (sensor, track): the last reason

    def reset(self) -> None:
        """New filters: every sensor is in again (the counts and reasons stay)."""
        self.fused = {}

    def note(self, t: float, monitors: Monitors) -> list[HealthEvent]:
        """After the step at ``t`` [s]: each sensor that a track's monitor left out or took
        back since the last call, counted."""
        events = []
        for track, monitor in monitors:
            if monitor is None:
                continue
            now = monitor.healthy[0].copy()
            before = self.fused.get(track, np.ones_like(now))
            for i in np.flatnonzero(before & ~now):
                name = self.names[i]
                reason = monitor.reason(0, int(i))
                text = reason.text if reason is not None else "no reason recorded"
                self.exclusions[name] += 1
                self.reasons[name, track] = f"{text} (t = {t:.2f} s)"
                events.append(
                    HealthEvent(
                        name,
                        track,
                        True,
                        f"t = {t:.3f} s: {name} left out of the {track} fusion: {text}",
                    )
                )
            for i in np.flatnonzero(~before & now):
                name = self.names[i]
                self.recoveries[name] += 1
                events.append(
                    HealthEvent(
                        name,
                        track,
                        False,
                        f"t = {t:.3f} s: {name} consistent again, back in the {track} fusion",
                    )
                )
            self.fused[track] = now
        return events

    def report(self, monitors: Monitors) -> HealthReport:
        """``health_monitor``; per sensor ``health_<sensor>`` (ok, or left out with the reason),
        its exclusions, recoveries and last reason; ``sensors_left_out``,
        ``sensors_disagreeing``."""
        s = self.settings
        if not s.enabled:
            return HealthReport({"health_monitor": "off"}, [], "")
        values: dict[str, Any] = {
            "health_monitor": (
                f"on, {s.window} reports, p = {s.probability:g} (back at "
                f"{s.recovery_probability:g})"
            )
        }
        left_out = []
        for i, name in enumerate(self.names):
            out = [
                f"{track}: {self.reasons[name, track]}"
                for track, fused in self.fused.items()
                if not fused[i]
            ]
            if out:
                left_out.append(name)
            values[f"health_{name}"] = "left out (" + "; ".join(out) + ")" if out else "ok"
            values[f"health_exclusions_{name}"] = self.exclusions[name]
            values[f"health_recoveries_{name}"] = self.recoveries[name]
            last = [
                f"{track}: {text}"
                for (sensor, track), text in self.reasons.items()
                if sensor == name
            ]
            values[f"health_last_reason_{name}"] = "; ".join(last) or "none"
        disagreeing = self.disagreeing(monitors)
        values["sensors_left_out"] = ",".join(left_out)
        values["sensors_disagreeing"] = disagreeing
        return HealthReport(values, left_out, disagreeing)

    def disagreeing(self, monitors: Monitors) -> str:
        """The sensors whose innovations against the fusion of the others fail (with two sensors
        the monitor cannot tell which is wrong), per track, e.g. ``target: sensor_1,
        sensor_2``; empty when none."""
        parts = []
        for track, monitor in monitors:
            if monitor is not None:
                names = [self.names[i] for i in np.flatnonzero(monitor.disagreeing()[0])]
                if names:
                    parts.append(f"{track}: {', '.join(names)}")
        return "; ".join(parts)
