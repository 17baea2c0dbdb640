"""Capture detection shared by the launcher and the offline simulator."""

import math

import numpy as np
import pytest

from los_observer.simulation.capture import CaptureMonitor, rmse_by_stamp


def test_capture_inside_a_step_is_found_on_the_segment():
    # Robot passes through the target's position between samples: sample distances are 1 m.
    monitor = CaptureMonitor(observer=(0, 0), capture_radius=0.1)
    assert not monitor.add(0.0, (10, 0), (9, 0))
    assert monitor.add(1.0, (10, 0), (11, 0))
    assert monitor.capture_time == pytest.approx(0.5)
    assert monitor.miss_distance == pytest.approx(0.0)


def test_no_capture_keeps_the_closest_approach_and_los_deviation():
    monitor = CaptureMonitor(observer=(0, 0), capture_radius=0.1)
    monitor.add(0.0, (10, 0), (5, 3))
    monitor.add(1.0, (10, 0), (6, 3))
    assert not monitor.captured
    assert monitor.miss_distance == pytest.approx(5.0)
    assert monitor.los_deviations == [pytest.approx(3.0), pytest.approx(3.0)]
    assert monitor.add(0.5, (0, 0), (0, 0)) is False  # out of order: ignored


def test_rmse_by_stamp_uses_common_stamps_only():
    truth = {1: np.array([0.0, 0, 0, 0]), 2: np.array([1.0, 0, 1, 0])}
    est = {1: np.array([3.0, 0, 4, 0]), 3: np.array([9.0, 0, 9, 0])}
    assert rmse_by_stamp(est, truth) == pytest.approx(5.0)
    assert math.isnan(rmse_by_stamp({}, truth))
