"""The observer's counters (``observer/core/counters.py``): named fields, the diagnostics' keys
in their published order, and how a detection left out by ``select_measurements`` counts."""

from __future__ import annotations

from los_observer.observer.core.counters import ObserverCounters
from los_observer.observer.core.sample_assembly import REPEATED_OBJECT, UNKNOWN_OBJECT

KEYS = [
    "samples_fused",
    "fused_with_missing_sensor",
    "rejected_detections",
    "law_saturated",
    "fusion_fallbacks",
    "commands_sent",
    "coasted_samples",
    "commands_withheld",
    "future_detections",
    "time_resets",
    "wrong_frame_detections",
    "unknown_objects",
    "repeated_objects",
    "output_errors",
    "checkpoint_errors",
]


def test_the_values_are_the_published_keys_in_order_all_zero_at_start():
    counters = ObserverCounters()
    assert list(counters.values()) == KEYS
    assert set(counters.values().values()) == {0}
    assert counters.reason_values() == {}


def test_a_named_counter_shows_in_the_values():
    counters = ObserverCounters()
    counters.samples_fused += 3
    counters.commands_withheld += 1
    values = counters.values()
    assert values["samples_fused"] == 3 and values["commands_withheld"] == 1
    assert sum(values.values()) == 4


def test_unknown_and_repeated_objects_are_counted_apart_and_not_rejections():
    counters = ObserverCounters()
    assert counters.left_out(UNKNOWN_OBJECT) is False
    assert counters.left_out(REPEATED_OBJECT) is False
    assert counters.left_out(REPEATED_OBJECT) is False
    assert (counters.unknown_objects, counters.repeated_objects) == (1, 2)
    assert counters.rejected_detections == 0 and counters.reason_values() == {}


def test_a_rejection_counts_with_its_reason():
    counters = ObserverCounters()
    assert counters.left_out("non-finite range") is True
    assert counters.left_out("non-finite range") is True
    assert counters.left_out("range above max_range") is True
    assert counters.rejected_detections == 3
    assert counters.reason_values() == {
        "rejected: non-finite range": 2,
        "rejected: range above max_range": 1,
    }
    assert "reasons" not in counters.values()
