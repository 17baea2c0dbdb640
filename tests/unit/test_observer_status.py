"""The observer's diagnostics status (``observer/core/status.py``): the text's precedence
(coasting > missing sensors > sensors left out > fusing / waiting), 'sensors disagree', the
level, and the key/value pairs in their published order."""

from __future__ import annotations

import math

import numpy as np

from los_observer.observer.core.coasting import Coasting
from los_observer.observer.core.counters import ObserverCounters
from los_observer.observer.core.health_book import HealthReport
from los_observer.observer.core.resume import ResumeState
from los_observer.observer.core.sample_assembly import SampleAssembler
from los_observer.observer.core.status import (
    LastFusion,
    Level,
    observer_status,
    status_text,
    track_reset_values,
)

S = 1_000_000_000
NAMES = ["sensor_1", "sensor_2"]
HEALTHY = HealthReport({"health_monitor": "off"}, [], "")
LEFT_OUT = HealthReport(
    {"health_sensor_2": "left out (target: inconsistent (t = 3.00 s))"}, ["sensor_2"], ""
)
DISAGREE = HealthReport({}, [], "target: sensor_1, sensor_2")


def coasting(since_s: float | None = None, max_coast_s: float = 1.0) -> Coasting:
    return Coasting(int(max_coast_s * S), None if since_s is None else int(since_s * S))


def status(counters=None, missing=(), health=HEALTHY, coast=None, now_s=10.0, last=None):
    last = last or LastFusion(NAMES, list(missing))
    return observer_status(
        counters=counters or ObserverCounters(),
        last=last,
        gated=3,
        assembler=SampleAssembler([1, 1], S // 10, None, S // 10),
        allowed={"allowed_sensor_1": "/sensor_1"},
        resume=ResumeState(),
        health=health,
        coasting=coast or coasting(),
        now_ns=int(now_s * S),
        resets=track_reset_values(NAMES, [0, 1, 0], [0, 0, 2]),
    )


def fused(n: int = 1) -> ObserverCounters:
    counters = ObserverCounters()
    counters.samples_fused = n
    return counters


def test_before_any_sample_it_waits_and_is_ok():
    result = status()
    assert (result.level, result.message) == (Level.OK, "waiting for detections")


def test_fusing_with_every_sensor_is_ok():
    result = status(fused())
    assert (result.level, result.message) == (Level.OK, "fusing")


def test_a_missing_sensor_is_named_and_warns():
    result = status(fused(), missing=["sensor_2"])
    assert (result.level, result.message) == (Level.WARN, "fusing without sensor_2")
    assert result.values["missing_sensors"] == "sensor_2"


def test_a_sensor_left_out_is_named_with_its_reason_and_warns():
    result = status(fused(), health=LEFT_OUT)
    assert result.level == Level.WARN
    assert result.message == (
        "fusing without sensor_2 (left out (target: inconsistent (t = 3.00 s)))"
    )


def test_sensors_that_disagree_are_named_and_warn():
    result = status(fused(), health=DISAGREE)
    assert result.level == Level.WARN
    assert result.message == "fusing, sensors disagree (target: sensor_1, sensor_2)"
    waiting = status(health=DISAGREE)  # no sample yet: waiting, still a warning
    assert (waiting.level, waiting.message) == (Level.WARN, "waiting for detections")


def test_coasting_comes_before_missing_and_left_out_sensors():
    coast = coasting(since_s=9.5, max_coast_s=1.0)
    result = status(fused(), missing=["sensor_1"], health=LEFT_OUT, coast=coast, now_s=10.0)
    assert (result.level, result.message) == (Level.WARN, "coasting: no detections for 0.5 s")
    result = status(fused(), coast=coast, now_s=11.25)
    assert result.message == "coasting: no detections for 1.8 s, commands withheld"
    assert result.values["coasting"] == "true"


def test_missing_comes_before_left_out():
    assert status_text(coasting(), 0, ["sensor_1"], LEFT_OUT, True) == "fusing without sensor_1"
    assert status_text(coasting(), 0, [], LEFT_OUT, True).startswith("fusing without sensor_2 (")


def test_a_saturated_command_warns_with_the_text_fusing():
    counters = fused()
    counters.law_saturated = 1
    result = status(counters)
    assert (result.level, result.message) == (Level.WARN, "fusing")


def test_the_values_in_their_published_order():
    counters = fused(4)
    counters.left_out("non-finite range")
    last = LastFusion(NAMES)
    last.target(np.array([0.25, 0.75]), np.stack([np.eye(4), 2 * np.eye(4)]), 0.5 * np.eye(4))
    values = status(counters, last=last).values
    keys = list(values)
    assert keys[: len(counters.values())] == list(counters.values())
    rest = keys[len(counters.values()) :]
    assert rest == [
        "weight_sensor_1",
        "weight_sensor_2",
        "trace_P_sensor_1",
        "trace_P_sensor_2",
        "trace_P_fused",
        "rejected: non-finite range",
        "gated_measurements",
        "track_resets",
        "track_resets_by_filter",
        "rejected_measurements",
        "late_detections",
        "off_grid_detections",
        "duplicate_detections",
        "missing_sensors",
        "allowed_sensor_1",
        "resumed_from_checkpoint",
        "checkpoint_t",
        "checkpoint_age",
        "checkpoint_refused",
        "health_monitor",
        "coasting",
    ]
    assert values["weight_sensor_2"] == 0.75 and isinstance(values["weight_sensor_2"], float)
    assert values["trace_P_sensor_2"] == 8.0 and values["trace_P_fused"] == 2.0
    assert values["gated_measurements"] == 3 and values["coasting"] == "false"
    assert values["samples_fused"] == 4 and values["rejected: non-finite range"] == 1


def test_before_a_target_estimate_the_weights_are_nan_and_no_traces():
    values = status().values
    assert math.isnan(values["weight_sensor_1"]) and math.isnan(values["weight_sensor_2"])
    assert not any(key.startswith("trace_P_") for key in values)


def test_track_resets_are_counted_and_named_per_track_and_filter():
    values = status().values
    assert values["track_resets"] == 3
    assert values["track_resets_by_filter"] == "target sensor_2 1, robot centralised 2"
    assert track_reset_values(NAMES, [0, 0, 0], [0, 0, 0])["track_resets_by_filter"] == "none"


def test_the_noise_scale_of_each_track_is_reported():
    from los_observer.observer.core.status import noise_scale_values

    assert noise_scale_values(1.0, 12.5) == {"noise_scale_target": 1.0, "noise_scale_robot": 12.5}
