"""The chi-square innovation gate: an outlier is rejected and counted, and the estimate is
not pulled off; good measurements pass."""

import numpy as np
import pytest
from support import track_one

from los_interfaces_py.measurement import range_bearing
from los_interfaces_py.scenario import RECOMMENDED_INNOVATION_GATE as DEFAULT_INNOVATION_GATE
from los_observer.observer.core.centralised import CentralisedEKF
from los_observer.observer.core.config import SensorModel
from los_observer.observer.core.ekf import LocalEKF, innovation_distance
from los_observer.observer.core.tracker import FusionTracker

SENSOR = (0.0, 0.0)
SIGMA_R, SIGMA_B = 1.0, 0.01


def started_filter(gate=DEFAULT_INNOVATION_GATE):
    ekf = LocalEKF(SENSOR, SIGMA_R, SIGMA_B, accel_std=0.1, innovation_gate=gate)
    ekf.initialise([100.0, 1.0, 50.0, 0.0], np.diag([1.0, 0.1, 1.0, 0.1]))
    return ekf


def test_innovation_distance_by_hand():
    x = np.array([3.0, 0.0, 4.0, 0.0])
    jacobian = np.array([[0.6, 0.0, 0.8, 0.0], [-0.16, 0.0, 0.12, 0.0]])
    # P = 0 leaves S = R = diag(1, 0.01): a 2 m range error alone gives 4
    assert innovation_distance(
        x,
        np.zeros((4, 4)),
        np.array([7.0, np.arctan2(4, 3)]),
        np.array(SENSOR),
        np.diag([1.0, 0.01]),
    ) == pytest.approx(4.0)
    from los_interfaces_py.measurement import range_bearing_jacobian

    np.testing.assert_allclose(range_bearing_jacobian(x, np.array(SENSOR)), jacobian)


def test_a_50_sigma_outlier_is_rejected_and_the_filter_stays_as_predicted():
    ekf = started_filter()
    ekf.predict(0.1)
    predicted = ekf.state
    truth = range_bearing((100.1, 50.0), SENSOR)
    assert not ekf.update([truth[0] + 50 * SIGMA_R, truth[1]])
    assert ekf.gated == 1
    np.testing.assert_array_equal(ekf.state, predicted)
    np.testing.assert_array_equal(ekf.update_factor, np.eye(4))  # as if no measurement
    assert ekf.update([truth[0] + 1.0, truth[1] - 0.01])  # a 1-sigma one passes
    assert ekf.gated == 1


def test_gate_zero_accepts_anything():
    ekf = started_filter(gate=0.0)
    ekf.predict(0.1)
    assert ekf.update([1000.0, 3.0]) and ekf.gated == 0


def test_the_fused_track_ignores_an_outlier_of_one_sensor():
    sensors = [
        SensorModel((0.0, 0.0), SIGMA_R, SIGMA_B),
        SensorModel((50.0, -20.0), SIGMA_R, SIGMA_B),
    ]
    gated = FusionTracker(
        sensors, 0.1, 10.0, with_centralised=True, innovation_gate=DEFAULT_INNOVATION_GATE
    )
    plain = FusionTracker(sensors, 0.1, 10.0, with_centralised=True, innovation_gate=0.0)
    rng = np.random.default_rng(3)
    target = np.array([100.0, 60.0])
    for k in range(30):
        position = target + k * 0.1 * np.array([1.0, 0.5])
        z = {
            i: range_bearing(position, s.position) + rng.standard_normal(2) * [SIGMA_R, SIGMA_B]
            for i, s in enumerate(sensors)
        }
        if k == 20:
            z[1] = z[1] + [50 * SIGMA_R, 0.0]  # sensor_2 reports a 50-sigma outlier
        estimate = track_one(gated, k * 0.1, z)
        outlier_taken = track_one(plain, k * 0.1, z)
    error = np.hypot(*(estimate.fused.state[[0, 2]] - position))
    pulled = np.hypot(*(outlier_taken.fused.state[[0, 2]] - position))
    assert gated.gated == 1 and gated.centralised.gated == 1
    assert error < 1.5 and pulled > 3 * error


def test_the_centralised_filter_drops_only_the_gated_sensor():
    ekf = CentralisedEKF(
        np.array([(0.0, 0.0), (50.0, -20.0)]),
        np.array([[1.0, 0.01], [1.0, 0.01]]),
        0.1,
        innovation_gate=DEFAULT_INNOVATION_GATE,
    )
    ekf.set_state(np.array([[100.0, 0.0, 50.0, 0.0]]), np.diag([1.0, 1.0, 1.0, 1.0])[None])
    good = range_bearing((100.0, 50.0), (0.0, 0.0))
    bad = range_bearing((100.0, 50.0), (50.0, -20.0)) + [80.0, 0.0]
    only_good = CentralisedEKF(ekf.positions, ekf.sigmas, 0.1)
    only_good.set_state(*(a.copy() for a in ekf.combined()))
    ekf.update(np.array([[good, bad]]), np.array([True, True]))
    only_good.update(np.array([[good, bad]]), np.array([True, False]))
    assert ekf.gated.tolist() == [1]  # sensor 1 was gated: the update is sensor 0's alone
    np.testing.assert_array_equal(ekf.combined()[0], only_good.combined()[0])
