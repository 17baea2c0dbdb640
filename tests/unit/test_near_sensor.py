"""Measurements close to a sensor (``observer.core.converted``): the unbiased conversion of a
detection to a position, and a track that passes a sensor closer than a few range stds stays
consistent with the converted update where the EKF's linearisation fails."""

import numpy as np
import pytest

from los_interfaces_py.measurement import range_bearing
from los_interfaces_py.scenario import DEFAULT_INNOVATION_GATE, EstimationSpec
from los_observer.observer.core import converted
from los_observer.observer.core.config import SensorModel
from los_observer.observer.core.tracker import FusionTracker
from los_target_sim.core.sensor import noisy_range_bearing

SIGMA_R, SIGMA_B = 1.0, 0.01  # [m], [rad]
MISS, SPEED, DT = 0.5, 2.0, 0.1  # the target passes 0.5 m from the sensor at 2 m/s
RUNS = 200


def draws(truth, sigma_r, sigma_b, n=200_000):
    rng = np.random.default_rng(1)
    return noisy_range_bearing(
        np.broadcast_to(range_bearing(truth, np.zeros(2)), (n, 2)),
        rng.standard_normal((n, 2)),
        sigma_r,
        sigma_b,
    )


@pytest.mark.parametrize("sigma_b", [0.01, 0.3])
def test_the_unbiased_conversion_is_unbiased_and_consistent_far_from_the_sensor(sigma_b):
    """At 50 m with a poor bearing (0.3 rad) the plain conversion is biased toward the sensor
    by r (1 - exp(-sigma_b^2 / 2)) = 2.2 m; the unbiased one is not, and its errors' average
    e^T R^-1 e against the covariance at the measured values is the 2 dof."""
    truth = np.array([30.0, 40.0])
    z = draws(truth, 2.0, sigma_b)
    error = converted.position(z, np.zeros(2), sigma_b) - truth
    standard_error = np.sqrt(np.diag(np.cov(error.T)) / len(z))
    assert np.all(np.abs(error.mean(axis=0)) < 4 * standard_error)
    plain = converted.position(z, np.zeros(2), 0.0) - truth  # without the correction
    assert (np.linalg.norm(plain.mean(axis=0)) > 1.0) == (sigma_b > 0.1)
    nees = np.einsum(
        "mi,mi->m",
        error,
        np.linalg.solve(converted.covariance(z, 2.0, sigma_b), error[..., None])[..., 0],
    )
    assert nees.mean() == pytest.approx(2.0, rel=0.03)


def test_the_conversion_is_conservative_where_the_range_noise_exceeds_the_range():
    """0.6 m from a sensor of 1 m range noise (draws reflected through it): never
    over-confident, and not by more than a factor of 2."""
    truth = np.array([0.5, 0.3])
    z = draws(truth, 1.0, 0.01)
    error = converted.position(z, np.zeros(2), 0.01) - truth
    r = converted.covariance(z, 1.0, 0.01)
    nees = np.einsum("mi,mi->m", error, np.linalg.solve(r, error[..., None])[..., 0])
    assert 1.0 < nees.mean() < 2.0


def passing_track(converted_within):
    """RUNS seeded runs of one NCV filter (and its centralised twin) on a target going straight
    past the sensor at MISS; the 4-dof NEES of the local filter at each step within 3 m of the
    sensor, and the track resets."""
    tracker = FusionTracker(
        [SensorModel((0.0, 0.0), SIGMA_R, SIGMA_B)],
        0.1,
        3.0,
        innovation_gate=DEFAULT_INNOVATION_GATE,
        runs=RUNS,
        fusion_rule="matrix",
        track_reset_after=3,
        converted_within=converted_within,
    )
    rng = np.random.default_rng(5)
    close = []
    for k in range(301):
        t = k * DT
        position = np.array([-30.0 + SPEED * t, MISS])
        truth = np.array([position[0], SPEED, position[1], 0.0])
        z = noisy_range_bearing(
            np.broadcast_to(range_bearing(position, np.zeros(2)), (RUNS, 2)),
            rng.standard_normal((RUNS, 2)),
            SIGMA_R,
            SIGMA_B,
        )
        out = tracker.step(t, z[:, None], np.array([True]))
        if out is not None and np.hypot(*position) < 3.0:
            error = out.local_states[:, 0] - truth
            p = out.local_covariances[:, 0]
            close.append(
                np.einsum("mi,mi->m", error, np.linalg.solve(p, error[..., None])[..., 0])
            )
    return np.concatenate(close), tracker.track_resets


def test_a_track_passing_the_sensor_stays_consistent_with_the_converted_update():
    nees, resets = passing_track(EstimationSpec().converted_within)
    assert nees.mean() < 4.0 * 1.5  # 4 dof
    assert resets.sum() == 0


def test_the_ekf_alone_loses_that_track():
    """The same runs with the converted update off: the linearisation at the prediction makes
    the filter far over-confident, and the gate then starves and restarts the track."""
    nees, resets = passing_track(0.0)
    assert nees.mean() > 100.0
    assert resets[:, 0].sum() > 20
