"""The fusion at the start of a track, where the local filters started together still share
their velocity and turn-rate prior: Sigma is singular up to round-off there. Seeds 1163 and
1195 of ``hard_unequal_sensors`` (three sensors at 10, 5 and 2 Hz, the default estimator)
are runs where solving it as if regular gave fused positions of 1e8 m and covariances with
negative eigenvalues, and a robot command from them."""

import numpy as np
import pytest

from los_interfaces_py import scenario as scenarios
from los_observer.simulation.batch import simulate_batch

SEEDS = [1163, 1195]


@pytest.mark.parametrize("rule", ["matrix", "diagonal"])
def test_the_first_fused_estimates_are_near_the_truth_with_a_positive_covariance(rule):
    scenario = scenarios.load("hard_unequal_sensors").with_default_estimator()
    result = simulate_batch(scenario.with_estimation(fusion=rule), SEEDS, history_steps=30)
    h = result.history
    for track, truth in (("target", h.target_true[None]), ("robot", h.robot_true)):
        state = getattr(h, track).fused
        cov = getattr(h, track).fused_cov
        error = np.linalg.norm((state - truth)[..., [0, 2]], axis=-1)
        assert np.nanmax(error) < 30.0, (track, np.nanmax(error))
        position = cov[..., [0, 2], :][..., [0, 2]]
        assert np.all(np.linalg.eigvalsh(position) > 0.0), track
    assert np.all(result.captured)
