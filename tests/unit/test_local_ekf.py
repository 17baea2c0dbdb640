"""The core's EKF (30)-(33) (``ekf``: one filter, ``LocalEKF``), and the centralised EKF."""

import math

import numpy as np

from los_observer.observer.core.centralised import CentralisedEKF
from los_observer.observer.core.ekf import LocalEKF
from los_observer.observer.core.ekf import one_point_start as initial_state_from_detection


def test_one_ekf_step_against_hand_computation():
    """x = [10, 1, 0, 0], P = I, no process noise, dt = 1, sensor at the origin, z = [12, 0.05]."""
    ekf = LocalEKF((0.0, 0.0), sigma_range=1.0, sigma_bearing=0.1, accel_std=0.0)
    ekf.initialise([10.0, 1.0, 0.0, 0.0], np.eye(4))
    ekf.predict(1.0)
    # Prediction: x- = [11, 1, 0, 0]; per axis P- = [[2, 1], [1, 1]].
    np.testing.assert_allclose(ekf.state, [11, 1, 0, 0])
    # H at x-: range row [1, 0, 0, 0], bearing row [0, 0, 1/11, 0]; R = diag(1, 0.01).
    s_range, s_bearing = 2.0 + 1.0, 2.0 / 121.0 + 0.01
    k_range = np.array([2.0, 1.0, 0.0, 0.0]) / s_range
    k_bearing = np.array([0.0, 0.0, 2.0, 1.0]) / 11.0 / s_bearing
    ekf.update([12.0, 0.05])
    expected_state = np.array([11, 1, 0, 0]) + k_range * 1.0 + k_bearing * 0.05
    np.testing.assert_allclose(ekf.state, expected_state, rtol=1e-12)
    gain = np.column_stack([k_range, k_bearing])
    h = np.array([[1, 0, 0, 0], [0, 0, 1 / 11, 0]])
    p_prior = np.kron(np.eye(2), np.array([[2.0, 1.0], [1.0, 1.0]]))
    np.testing.assert_allclose(
        ekf.covariance, (np.eye(4) - gain @ h) @ p_prior, rtol=1e-10, atol=1e-12
    )
    np.testing.assert_allclose(ekf.update_factor, np.eye(4) - gain @ h, rtol=1e-12)


def test_bearing_residual_is_wrapped_across_pi():
    """A target just past -x seen at +179 deg while predicted at -179 deg moves 2 deg, not 358."""
    ekf = LocalEKF((0.0, 0.0), 1.0, 0.01, 0.0)
    ekf.initialise(
        [-100.0 * math.cos(math.radians(1)), 0, -100.0 * math.sin(math.radians(1)), 0],
        np.eye(4) * 4,
    )
    ekf.predict(0.1)
    ekf.update([100.0, math.radians(179.0)])
    bearing = math.atan2(ekf.state[2], ekf.state[0])
    assert abs(math.degrees(bearing)) > 178.0  # stayed near the -x axis


def test_flat_and_column_measurements_give_the_same_update():
    """A measurement given flat or as filterpy's column is the same measurement."""
    results = []
    for z in (np.array([12.0, 0.05]), np.array([[12.0], [0.05]])):
        ekf = LocalEKF((0.0, 0.0), 1.0, 0.1, 0.1)
        ekf.initialise([10.0, 1.0, 0.0, 0.0], np.eye(4))
        ekf.predict(1.0)
        ekf.update(z)
        results.append(ekf.state)
        assert ekf.state.shape == (4,)
    np.testing.assert_array_equal(results[0], results[1])


def test_predict_without_update_leaves_identity_update_factor():
    ekf = LocalEKF((0.0, 0.0), 1.0, 0.1, 0.1)
    ekf.initialise([10.0, 1.0, 0.0, 0.0], np.eye(4))
    ekf.predict(1.0)
    ekf.update([11.0, 0.0])
    ekf.predict(1.0)
    np.testing.assert_array_equal(ekf.update_factor, np.eye(4))


def test_initial_state_from_detection():
    state, cov = initial_state_from_detection([10.0, 0.0], (1.0, 2.0), 1.0, 0.1, velocity_std=5.0)
    np.testing.assert_allclose(state, [11.0, 0.0, 2.0, 0.0])
    # Along the bearing: sigma_r^2 (+ floor sigma_r^2); across: (r sigma_b)^2 + sigma_r^2.
    np.testing.assert_allclose(np.diag(cov), [2.0, 25.0, 2.0, 25.0])


def test_centralised_with_one_sensor_equals_its_local_ekf():
    rng = np.random.default_rng(7)
    local = LocalEKF((5.0, -3.0), 2.0, 0.02, 0.3)
    central = CentralisedEKF(np.array([(5.0, -3.0)]), np.array([[2.0, 0.02]]), 0.3)
    truth = np.array([100.0, 2.0, 50.0, -1.0])
    for k in range(30):
        position = truth[[0, 2]] + k * 0.1 * truth[[1, 3]]
        d = position - np.array([5.0, -3.0])
        z = np.array(
            [
                math.hypot(*d) + 2.0 * rng.standard_normal(),
                math.atan2(d[1], d[0]) + 0.02 * rng.standard_normal(),
            ]
        )
        if k == 0:
            local.initialise(*initial_state_from_detection(z, (5.0, -3.0), 2.0, 0.02, 10.0))
            central.start(z[None, None], np.array([True]), 10.0)
        else:
            local.predict(0.1)
            local.update(z)
            central.predict(0.1)
            central.update(z[None, None], np.array([True]))
    np.testing.assert_allclose(central.combined()[0][0], local.state, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(central.combined()[1][0], local.covariance, rtol=1e-9, atol=1e-12)


def test_centralised_update_with_no_measurement_is_a_no_op():
    central = CentralisedEKF(
        np.array([(0.0, 0.0), (10.0, 0.0)]), np.array([[1.0, 0.01], [1.0, 0.01]]), 0.1
    )
    both = np.array([True, True])
    central.start(np.array([[[50.0, 0.5], [45.0, 0.6]]]), both, 10.0)
    before = central.combined()[0].copy()
    central.update(np.zeros((1, 2, 2)), np.array([False, False]))
    np.testing.assert_array_equal(central.combined()[0], before)
    assert central.combined()[1][0, 0, 0] < 4.0  # two sensors' information combined at start
