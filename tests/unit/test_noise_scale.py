"""The adaptive process noise (``observer.core.noise_scale``): the moment estimate of the
scale of Q with its interval, the scale moved only when the interval excludes it, and what
it does on a target that dodges in sharp turns against the same estimator with the file's
noise."""

from pathlib import Path

import numpy as np
import pytest

from los_interfaces_py import scenario as scenarios
from los_observer.evaluation.estimation import estimation_metrics
from los_observer.observer.core import noise_scale
from los_observer.observer.core.filter_bank import FilterBank
from los_observer.simulation.batch import simulate_batch

EVERY = np.ones((2, 2), dtype=bool)


def bank(window=4, runs=2):
    return FilterBank.empty(runs, 2, 1, 4, noise_window=window)


def test_the_estimate_finds_the_true_scale_of_q_from_the_innovations():
    """Innovations drawn with S_true = A + a_true B while the filter assumes a = 1: each
    report's a (nis - 2 + beta) averages a_true beta, so the window's ratio finds a_true and
    the scale moves to the near end of its interval, just below."""
    rng = np.random.default_rng(3)
    b = bank(window=200, runs=1)
    a_matrix, b_matrix = np.diag([1.0, 0.5]), np.diag([2.0, 1.0])  # S = A + B at scale 1
    s = a_matrix + b_matrix
    beta = np.trace(np.linalg.solve(s, b_matrix))
    true = 9.0
    for _ in range(200):
        y = rng.multivariate_normal(np.zeros(2), a_matrix + true * b_matrix, size=2)
        nis = np.einsum("ua,ab,ub->u", y, np.linalg.inv(s), y)[None]
        noise_scale.record(b, nis, np.full((1, 2), beta), EVERY[:1])
    centre = b.noise_evidence.sum() / b.noise_weight.sum()
    assert centre == pytest.approx(true, rel=0.15)
    assert 0.8 * true < noise_scale.estimate(b, 1e4)[0] < centre


def test_the_scale_in_force_is_kept_while_its_interval_holds_it():
    b = bank()
    b.noise_scale[:] = [5.0, 5.0]
    for _ in range(4):
        # run 0: innovations consistent with the scale in force; run 1: ten times too large
        noise_scale.record(b, np.array([[2.1, 1.9], [20.0, 22.0]]), np.ones((2, 2)), EVERY)
    centre = b.noise_evidence.sum(axis=1) / b.noise_weight.sum(axis=1)
    scale = noise_scale.estimate(b, 1e4)
    assert scale[0] == 5.0  # kept exactly
    assert 5.0 < scale[1] < centre[1]  # moved, to the near end of the interval


def test_the_scale_stays_within_its_bounds_and_uncounted_reports_leave_the_window():
    b = bank(window=2, runs=1)
    for _ in range(2):
        noise_scale.record(b, np.array([[0.0, 0.0]]), np.ones((1, 2)), EVERY[:1])
    assert noise_scale.estimate(b, 1e4)[0] == noise_scale.MIN_SCALE  # never below the file's
    for _ in range(2):
        noise_scale.record(b, np.array([[1e9, 1e9]]), np.ones((1, 2)), EVERY[:1])
    assert noise_scale.estimate(b, 50.0)[0] == 50.0
    before = b.noise_variance.copy()
    noise_scale.record(b, np.array([[3.0, np.nan]]), np.ones((1, 2)), ~EVERY[:1])
    np.testing.assert_array_equal(b.noise_variance, before)


def test_scaled_adds_the_extra_q_to_the_predicted_covariance():
    p, q = np.eye(4)[None] * 2.0, np.eye(4)[None] * 0.5
    p2, q2 = noise_scale.scaled(p, q, np.array([3.0]))
    np.testing.assert_allclose(p2, np.eye(4)[None] * 3.0)
    np.testing.assert_allclose(q2, np.eye(4)[None] * 1.5)


def dodging():
    """tests/data/dodging.yaml (a target that turns 60 to 150 degrees every 3 to 7 m at
    2.5 m/s, seen at 20 Hz by a range-poor, bearing-precise sensor and a range-precise,
    bearing-poor one; the file's process noise 0.5 m/s^2, a user's guess), its first 10 s."""
    path = Path(__file__).parents[1] / "data" / "dodging.yaml"
    return scenarios.load(path).with_overrides(duration=10.0)


def test_on_a_dodging_target_the_adaptive_noise_is_inside_the_interval_the_fixed_one_far_above():
    """The file's noise: the filters are over-confident at every corner (NEES far above the
    95 % interval of the average over the runs) and the health monitor leaves healthy sensors
    out; with the adaptive scale (the default window) the fused and the centralised NEES lie
    inside that interval and the sensors stay in."""
    out = {}
    for window in (0, scenarios.EstimationSpec().noise_window):
        scenario = dodging().with_estimation(noise_window=window)
        result = simulate_batch(scenario, list(range(6)))
        summary = estimation_metrics(result, skip_steps=40).summary()
        target = summary.target
        fused, central = target.estimators["fused"], target.estimators["centralised"]
        out[window] = (
            fused.position_rmse,
            fused.nees,
            central.nees,
            max(target.left_out.values()),
        )
        low, high = summary.nees_intervals["per_step_all_runs_4dof"]
    (rmse0, nees0, central0, left0), (rmse1, nees1, central1, left1) = out.values()
    print(
        f"\nfile's noise: RMSE {rmse0:.2f} m NEES {nees0:.1f} / {central0:.1f} left out "
        f"{left0:.3f}; adaptive: RMSE {rmse1:.2f} m NEES {nees1:.1f} / {central1:.1f} left out "
        f"{left1:.3f}; interval {low:.2f} to {high:.2f}"
    )
    assert nees0 > 10 * high and central0 > 10 * high
    assert low <= nees1 <= high and low <= central1 <= high
    assert rmse1 < 0.3 * rmse0
    assert left1 < left0
