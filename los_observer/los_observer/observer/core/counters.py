"""The observer's counters and rejection reasons (pure): what the node counts per detection,
sample and command, published in its diagnostics under these field names."""

from __future__ import annotations

from dataclasses import dataclass, field, fields

from los_observer.observer.core.sample_assembly import REPEATED_OBJECT, UNKNOWN_OBJECT


@dataclass
class ObserverCounters:
    """Counts since the node started (a reset does not clear them)."""

    samples_fused: int = 0
    fused_with_missing_sensor: int = 0
    rejected_detections: int = 0
    law_saturated: int = 0
    fusion_fallbacks: int = 0  # the target fusion's fallbacks (taken from the tracker)
    commands_sent: int = 0
    coasted_samples: int = 0
    commands_withheld: int = 0
    future_detections: int = 0
    time_resets: int = 0
    wrong_frame_detections: int = 0
    unknown_objects: int = 0
    repeated_objects: int = 0
    output_errors: int = 0
    checkpoint_errors: int = 0
    #: rejected detections per reason (``select_measurements``), not a counter field
    reasons: dict[str, int] = field(default_factory=dict, compare=False)

    def left_out(self, reason: str) -> bool:
        """Count one detection ``select_measurements`` left out for ``reason``: another object
        (not tracked here) or a repeated one (the last valid one of the message is used), or a
        rejection that never reaches a filter; True for a rejection (worth a warning)."""
        if reason == UNKNOWN_OBJECT:
            self.unknown_objects += 1
            return False
        if reason == REPEATED_OBJECT:
            self.repeated_objects += 1
            return False
        self.rejected_detections += 1
        self.reasons[reason] = self.reasons.get(reason, 0) + 1
        return True

    def values(self) -> dict[str, int]:
        """{counter name: count}, in field order (the diagnostics' keys)."""
        return {f.name: getattr(self, f.name) for f in fields(self) if f.name != "reasons"}

    def reason_values(self) -> dict[str, int]:
        """{"rejected: <reason>": count} of the rejection reasons seen."""
        return {f"rejected: {reason}": count for reason, count in self.reasons.items()}
