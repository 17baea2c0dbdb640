"""Grouping detections by stamp before fusion (observer node's core)."""

import numpy as np
import pytest

from los_observer.observer.core.sample_assembly import SampleAssembler

TS = 100_000_000  # 0.1 s in ns
Z = {0: np.array([10.0, 0.1]), 1: np.array([5.0, 0.2])}


def test_sample_is_released_when_every_due_sensor_reported():
    a = SampleAssembler([1, 1], TS, origin_ns=0, timeout_ns=TS)
    assert a.add(0, 0, Z, arrival_ns=1) == []
    ready = a.add(1, 0, Z, arrival_ns=2)
    assert [s.stamp_ns for s in ready] == [0] and ready[0].complete
    assert set(ready[0].measurements(0)) == {0, 1}


def test_timeout_releases_with_the_sensors_at_hand_and_counts_it():
    a = SampleAssembler([1, 1], TS, origin_ns=0, timeout_ns=TS)
    a.add(0, 0, Z, arrival_ns=0)
    assert a.release(TS - 1) == []
    ready = a.release(TS)
    assert len(ready) == 1 and ready[0].missing == [1]
    assert a.released_incomplete == 1
    assert a.add(1, 0, Z, arrival_ns=TS + 1) == []  # too late now: rejected, counted
    assert a.rejected_late == 1


def test_samples_leave_in_stamp_order_even_when_a_newer_one_completes_first():
    a = SampleAssembler([1, 1], TS, origin_ns=0, timeout_ns=5 * TS)
    a.add(0, 0, Z, arrival_ns=0)
    assert a.add(0, TS, Z, arrival_ns=1) == []
    assert a.add(1, TS, Z, arrival_ns=2) == []  # complete, but the older sample is still open
    ready = a.add(1, 0, Z, arrival_ns=3)
    assert [s.stamp_ns for s in ready] == [0, TS]


def test_slower_sensor_is_only_waited_for_at_its_own_stamps():
    a = SampleAssembler([1, 2], TS, origin_ns=0, timeout_ns=TS)
    assert a.add(0, 0, Z, 0) == []  # sensor 1 due at k = 0
    assert len(a.add(1, 0, Z, 1)) == 1
    assert [s.stamp_ns for s in a.add(0, TS, Z, 2)] == [TS]  # k = 1: only sensor 0 due


def test_duplicates_and_off_grid_stamps_are_rejected_and_counted():
    a = SampleAssembler([1, 1], TS, origin_ns=0, timeout_ns=TS)
    a.add(0, 0, Z, 0)
    a.add(0, 0, Z, 1)
    a.add(0, TS // 2, Z, 2)
    assert a.duplicates == 1 and a.rejected_off_grid == 1


def test_origin_defaults_to_the_first_stamp_and_bad_arguments_raise():
    a = SampleAssembler([1, 3], TS, origin_ns=None, timeout_ns=0)
    a.add(0, 7 * TS, Z, 0)
    assert a.origin_ns == 7 * TS and a.due_sensors(10 * TS) == frozenset({0, 1})
    with pytest.raises(ValueError):
        SampleAssembler([0], TS, 0, 0)
    with pytest.raises(ValueError):
        a.add(5, 8 * TS, Z, 0)


def test_silent_stamps_are_predicted_through_and_later_detections_for_them_are_late():
    from los_observer.observer.core.sample_assembly import SampleAssembler

    T = 100_000_000
    assembler = SampleAssembler([1, 1], T, origin_ns=0, timeout_ns=T)
    assert assembler.silent_stamps(10 * T, 2 * T) == []  # nothing released yet: no track
    assembler.add(0, 0, {0: [1.0, 0.0]}, 0)
    assert [s.stamp_ns for s in assembler.add(1, 0, {0: [1.0, 0.0]}, 0)] == [0]
    assert assembler.silent_stamps(3 * T, 2 * T) == [T]  # t_1 silent for 2 T_s
    assert assembler.silent_stamps(5 * T, 2 * T) == [2 * T, 3 * T]
    assert assembler.add(0, 2 * T, {0: [1.0, 0.0]}, 5 * T) == [] and assembler.rejected_late == 1
    assembler.add(0, 4 * T, {0: [1.0, 0.0]}, 5 * T)  # a pending sample stops the coasting
    assert assembler.silent_stamps(9 * T, 2 * T) == []
