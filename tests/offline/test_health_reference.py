"""The health monitor's reference (the fusion of the other sensors) must not be more
confident than its errors, or it leaves healthy sensors out. ``hard_unequal_sensors`` has a
precise radar 14 m from the robot's start and two coarse sensors far away: there the coarse
pair's slowly varying error (a 2.7-sigma camera range error lasts seconds) filled the radar's
window, and the best sensor was left out of the robot's fusion for seconds (seeds 1004, 1053,
1058 of the held-out evaluation)."""

import numpy as np
import pytest

from los_interfaces_py import scenario as scenarios
from los_observer.observer.core.fusion import fuse_batch
from los_observer.simulation.batch import simulate_batch

SEEDS = [1004, 1053, 1058]


def test_covariance_intersection_is_never_more_confident_than_a_fully_correlated_pair():
    p = np.diag([1.0, 4.0])
    states = np.array([[[1.0, 2.0], [1.0, 2.0]]])
    blocks = np.array([[[p, p], [p, p]]])  # the same estimate twice: nothing to gain
    fused = fuse_batch(states, blocks, "intersection")
    assert not fused.failed[0]
    np.testing.assert_allclose(fused.covariance[0], p)
    np.testing.assert_allclose(fused.state[0], [1.0, 2.0])
    independent = fuse_batch(states, np.array([[[p, 0 * p], [0 * p, p]]]), "matrix")
    assert np.all(np.diag(independent.covariance[0]) < np.diag(fused.covariance[0]))


@pytest.fixture(scope="module")
def run():
    scenario = scenarios.load("hard_unequal_sensors").with_default_estimator()
    return simulate_batch(scenario, SEEDS, history_steps=100)


def test_the_precise_radar_stays_in_the_robots_fusion(run):
    radar = run.sensor_names.index("radar")
    assert np.all(run.history.robot.in_fusion[:, :, radar] == 1.0)


def test_the_robot_fusion_is_near_the_centralised_filter(run):
    h = run.history
    fused = np.linalg.norm((h.robot.fused - h.robot_true)[..., [0, 2]], axis=-1)
    central = np.linalg.norm((h.robot.centralised - h.robot_true)[..., [0, 2]], axis=-1)
    assert np.sqrt(np.nanmean(fused[:, 20:] ** 2)) < 1.5 * np.sqrt(
        np.nanmean(central[:, 20:] ** 2)
    )
