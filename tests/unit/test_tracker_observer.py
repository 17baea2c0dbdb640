"""Fusion tracker (local EKFs + cross-covariance + fusion) and the observer's predictors."""

import math

import numpy as np
import pytest
from support import fuse_one, track_one

from los_interfaces_py.measurement import range_bearing
from los_interfaces_py.scenario import EstimationSpec, preset
from los_observer.observer.core.config import ObserverConfig, SensorModel
from los_observer.observer.core.ncv import noise_gain, transition_matrix
from los_observer.observer.core.observer import Observer
from los_observer.observer.core.tracker import FusionTracker

SENSORS = (SensorModel((0.0, 0.0), 1.0, 0.01), SensorModel((50.0, -20.0), 0.5, 0.02))


def measure(rng, sensor, position):
    z = range_bearing(position, sensor.position)
    return z + rng.standard_normal(2) * [sensor.sigma_range, sensor.sigma_bearing]


def run_tracker(seed, steps=40, dt=0.1, sensors=SENSORS, skip=None):
    rng = np.random.default_rng(seed)
    tracker = FusionTracker(sensors, accel_std=0.1, initial_velocity_std=5.0)
    x0, v = np.array([120.0, 80.0]), np.array([-2.0, 1.0])
    estimate = None
    for k in range(steps):
        position = x0 + v * k * dt
        measurements = {
            i: measure(rng, s, position)
            for i, s in enumerate(sensors)
            if not (skip and skip(k, i))
        }
        estimate = track_one(tracker, k * dt, measurements)
    truth = np.array(
        [*(x0 + v * (steps - 1) * dt)[:1], v[0], (x0 + v * (steps - 1) * dt)[1], v[1]]
    )
    return tracker, estimate, truth


def test_filters_started_together_share_the_velocity_prior():
    tracker = FusionTracker(SENSORS, 0.1, initial_velocity_std=5.0)
    track_one(tracker, 0.0, {0: [100.0, 0.5], 1: [60.0, 1.0]})
    np.testing.assert_allclose(tracker.filters.cross[0, 0, 1], np.diag([0.0, 25.0, 0.0, 25.0]))
    np.testing.assert_allclose(tracker.filters.cross[0, 1, 0], tracker.filters.cross[0, 0, 1].T)


def test_fused_estimate_is_equations_36_37_of_the_local_ones():
    tracker, estimate, _ = run_tracker(seed=3)
    x, p = tracker.filters.combined()
    blocks = np.array(
        [[p[0, 0], tracker.filters.cross[0, 0, 1]], [tracker.filters.cross[0, 1, 0], p[0, 1]]]
    )
    expected = fuse_one(x[0], blocks)
    np.testing.assert_allclose(estimate.fused.state, expected.state)
    np.testing.assert_allclose(estimate.fused.covariance, expected.covariance)
    assert np.trace(estimate.fused.covariance) <= min(np.trace(c) for c in p[0])


def test_tracker_converges_on_a_constant_velocity_target():
    _, estimate, truth = run_tracker(seed=4, steps=200)
    assert np.hypot(*(estimate.fused.state - truth)[[0, 2]]) < 2.0
    assert np.hypot(*(estimate.fused.state - truth)[[1, 3]]) < 1.0


def test_cross_covariance_recursion_matches_the_empirical_cross_covariance():
    """(34) predicts E[e_1 e_2^T]. Truth drawn from the filters' own model (velocity from the
    prior, white accelerations), 600 seeded runs: the empirical cross-covariance agrees.
    Distant, accurate sensors keep the EKFs in their near-linear regime, where (34) is exact."""
    sensors = (SensorModel((-1000.0, 0.0), 0.5, 0.0005), SensorModel((0.0, -1000.0), 0.3, 0.001))
    accel_std, velocity_std, dt, steps, runs = 1.0, 5.0, 0.5, 12, 600
    f, g = transition_matrix(dt), noise_gain(dt)
    rngs = [np.random.default_rng(seed) for seed in range(runs)]
    truth = np.array(
        [
            [120.0, velocity_std * r.standard_normal(), 80.0, velocity_std * r.standard_normal()]
            for r in rngs
        ]
    )
    # All runs in one batched tracker: each run's draws are those of its own generator.
    tracker = FusionTracker(sensors, accel_std, velocity_std, runs=runs)
    for k in range(steps):
        z = np.empty((runs, len(sensors), 2))
        for m, rng in enumerate(rngs):
            if k:
                truth[m] = f @ truth[m] + g @ (accel_std * rng.standard_normal(2))
            z[m] = [measure(rng, s, truth[m, [0, 2]]) for s in sensors]
        estimate = tracker.step(k * dt, z, np.ones(len(sensors), dtype=bool))
    errors = estimate.local_states - truth[:, None]  # (runs, 2 sensors, 4)
    predicted = tracker.filters.cross[:, 0, 1].mean(axis=0)
    empirical = np.einsum("ra,rb->ab", errors[:, 0], errors[:, 1]) / len(errors)
    assert np.trace(predicted) > 0.3  # the correlation is large enough to test
    assert np.trace(empirical) == pytest.approx(np.trace(predicted), rel=0.1)
    for index in range(4):
        assert empirical[index, index] == pytest.approx(
            predicted[index, index], rel=0.25, abs=0.01
        )


def test_silent_sensor_propagates_without_update():
    tracker, estimate, _ = run_tracker(seed=5, steps=10, skip=lambda k, i: i == 1 and k == 9)
    assert list(estimate.reported) == [True, False]
    np.testing.assert_array_equal(tracker.filters.factors[0, 1], np.eye(4))
    assert not np.allclose(tracker.filters.factors[0, 0], np.eye(4))  # sensor_1 did update


def test_late_sensor_starts_its_filter_when_it_first_reports():
    tracker, estimate, _ = run_tracker(seed=6, steps=10, skip=lambda k, i: i == 1 and k < 5)
    assert tracker.filters.started.all()
    assert np.all(np.isfinite(estimate.fused.state))


def test_tracker_rejects_unknown_sensor_and_backward_time():
    tracker = FusionTracker(SENSORS, 0.1, 5.0)
    with pytest.raises(ValueError, match="unknown sensor"):
        track_one(tracker, 0.0, {2: [10.0, 0.0]})
    track_one(tracker, 1.0, {0: [10.0, 0.0]})
    with pytest.raises(ValueError, match="backwards"):
        track_one(tracker, 0.5, {0: [10.0, 0.0]})


def make_observer(delay_steps=2, predictor=True):
    paper = EstimationSpec(**{**preset("paper"), "initial_velocity_std": 5.0})
    return Observer(
        ObserverConfig((0.0, 0.0), 5.0, 0.5, delay_steps, predictor, 0.0, 0.1, 0.5, SENSORS, paper)
    )


def test_robot_prediction_uses_the_commands_in_flight():
    commander = make_observer(delay_steps=2).commander
    target, robot = np.array([[100.0, 0.0, 0.0, 0.0]]), np.array([[10.0, 0.0, 0.0, 0.0]])
    # Before any command the robot stands still.
    np.testing.assert_allclose(
        commander.predict_robot_position(0.0, robot[:, [0, 2]]), [(10.0, 0.0)]
    )
    first = commander.command(0.0, target, np.eye(4)[None], robot)
    assert first.stamp == pytest.approx(1.0)  # t_k + n T_s
    second = commander.command(0.5, target, np.eye(4)[None], robot)
    # At t = 1.0 the first command (stamp 1.0) holds until the second's stamp 1.5, then the second.
    predicted = commander.predict_robot_position(1.0, robot[:, [0, 2]])[0]
    step = 5.0 * 0.5
    headings = (first.guidance.heading[0], second.guidance.heading[0])
    expected = np.array([10.0, 0.0]) + sum(
        step * np.array([math.cos(h), math.sin(h)]) for h in headings
    )
    np.testing.assert_allclose(predicted, expected)


def test_target_prediction_is_the_n_step_predictor_and_off_without_predictor():
    target = np.array([100.0, -1.0, 20.0, 2.0])
    on, off = make_observer(2, True), make_observer(2, False)
    x_on, _ = on.commander.predict_target(target, np.eye(4))
    x_off, _ = off.commander.predict_target(target, np.eye(4))
    np.testing.assert_allclose(x_on, [99.0, -1.0, 22.0, 2.0])  # F^2 at T_s = 0.5
    np.testing.assert_allclose(x_off, target)
    assert off.commander.command(0.0, target[None], np.eye(4)[None], np.zeros((1, 4))).stamp == 0.0


def test_adaptive_compensation_weighs_prediction_by_displacement_against_position_noise():
    from los_observer.observer.core.commander import prediction_weight

    state = np.array([[0.0, 1.0, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0]])
    cov = np.array([np.diag([0.01, 0.1, 0.01, 0.1]), np.diag([100.0, 0.1, 100.0, 0.1])])
    predicted = state + np.array([2.0, 0.0, 0.0, 0.0])  # 2 m ahead
    w = prediction_weight(state, cov, predicted)
    assert w[0] == pytest.approx(4.0 / 4.02)  # well known: nearly whole
    assert w[1] == pytest.approx(4.0 / 204.0)  # 10 m uncertain: barely
    assert prediction_weight(state, cov, state).tolist() == [0.0, 0.0]  # no motion, no prediction
