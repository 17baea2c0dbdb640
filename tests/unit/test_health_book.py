"""The sensors' health as the observer reports it (``observer/core/health_book.py``): a sensor
left out then taken back gives one exclusion, one recovery, the reason and the events the node
logs; the ``health_*`` values; disagreeing sensors; the counts survive a reset."""

from __future__ import annotations

import numpy as np

from los_observer.observer.core.health import HealthMonitor, HealthSettings
from los_observer.observer.core.health_book import HealthBook

W = 20
SETTINGS = HealthSettings(W, 0.9999, 0.99)
NAMES = ["sensor_1", "sensor_2", "sensor_3"]


def feed(monitor, own, reference, size=None):
    """One report of every sensor: own and reference NIS (N,) of run 0."""
    n = len(own)
    size = np.full((1, n), n - 1) if size is None else np.asarray(size).reshape(1, n)
    monitor.observe(
        0.0,
        np.ones(n, dtype=bool),
        np.asarray(own, float)[None],
        np.asarray(reference, float)[None],
        size,
        np.ones(n, dtype=bool),
    )


def biased_sensor_2(book, monitor, steps):
    """Reports ``steps`` (0-29 consistent, 30-59 sensor_2 biased, then consistent again), one
    step every 0.1 s; the events of each step."""
    events = []
    for k in steps:
        nis = 50.0 if 30 <= k < 60 else 2.0
        feed(monitor, [2.0, nis, 2.0], [2.0, nis, 2.0])
        events += book.note(0.1 * k, [("target", monitor), ("robot", None)])
    return events


def test_a_sensor_left_out_then_back_in_gives_one_exclusion_one_recovery_and_the_reason():
    book, monitor = HealthBook(NAMES, SETTINGS), HealthMonitor(3, 1, SETTINGS)
    events = biased_sensor_2(book, monitor, range(0, 40))
    assert len(events) == 1
    out = events[0]
    assert (out.sensor, out.track, out.left_out) == ("sensor_2", "target", True)
    text = monitor.reason(0, 1).text
    assert text.startswith("inconsistent")
    assert out.text == f"t = 3.000 s: sensor_2 left out of the target fusion: {text}"
    report = book.report([("target", monitor)])
    assert report.left_out == ["sensor_2"]
    assert report.values["health_sensor_2"] == f"left out (target: {text} (t = 3.00 s))"
    assert report.values["sensors_left_out"] == "sensor_2"
    assert report.values["health_exclusions_sensor_2"] == 1
    assert report.values["health_recoveries_sensor_2"] == 0
    events = biased_sensor_2(book, monitor, range(40, 100))
    assert len(events) == 1 and not events[0].left_out and events[0].sensor == "sensor_2"
    assert events[0].text.endswith(": sensor_2 consistent again, back in the target fusion")
    report = book.report([("target", monitor)])
    assert report.left_out == [] and report.values["health_sensor_2"] == "ok"
    assert report.values["health_last_reason_sensor_2"] == f"target: {text} (t = 3.00 s)"
    assert report.values["health_exclusions_sensor_2"] == 1
    assert report.values["health_recoveries_sensor_2"] == 1


def test_one_exclusion_and_one_recovery_are_counted_once():
    book, monitor = HealthBook(NAMES, SETTINGS), HealthMonitor(3, 1, SETTINGS)
    events = biased_sensor_2(book, monitor, range(100))
    assert [(e.sensor, e.left_out) for e in events] == [("sensor_2", True), ("sensor_2", False)]
    values = book.report([("target", monitor)]).values
    assert [values[f"health_exclusions_{s}"] for s in NAMES] == [0, 1, 0]
    assert [values[f"health_recoveries_{s}"] for s in NAMES] == [0, 1, 0]
    assert values["health_last_reason_sensor_1"] == "none"
    assert values["health_monitor"] == "on, 20 reports, p = 0.9999 (back at 0.99)"
    assert list(values) == [
        "health_monitor",
        *[
            f"health{part}_{s}"
            for s in NAMES
            for part in ("", "_exclusions", "_recoveries", "_last_reason")
        ],
        "sensors_left_out",
        "sensors_disagreeing",
    ]


def test_a_reset_keeps_the_counts_and_takes_every_sensor_back():
    book, monitor = HealthBook(NAMES, SETTINGS), HealthMonitor(3, 1, SETTINGS)
    biased_sensor_2(book, monitor, range(40))
    book.reset()
    report = book.report([("target", HealthMonitor(3, 1, SETTINGS))])
    assert report.left_out == [] and report.values["health_exclusions_sensor_2"] == 1
    assert book.note(5.0, [("target", HealthMonitor(3, 1, SETTINGS))]) == []


def test_two_sensors_that_disagree_are_named_per_track():
    names = ["sensor_1", "sensor_2"]
    book, monitor = HealthBook(names, SETTINGS), HealthMonitor(2, 1, SETTINGS)
    for _ in range(5):
        feed(monitor, [2.0, 2.0], [60.0, 60.0], size=[1, 1])
    assert book.note(0.5, [("target", monitor)]) == []
    report = book.report([("target", monitor), ("robot", None)])
    assert report.disagreeing == "target: sensor_1, sensor_2"
    assert report.values["sensors_disagreeing"] == "target: sensor_1, sensor_2"
    assert report.left_out == []


def test_without_a_monitor_the_report_says_off():
    book = HealthBook(NAMES, HealthSettings(0))
    report = book.report([("target", None), ("robot", None)])
    assert report.values == {"health_monitor": "off"}
    assert report.left_out == [] and report.disagreeing == ""
