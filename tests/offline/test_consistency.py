"""Filter consistency and the fusion gain on 6.3a with two sensors of equal quality, over 100
seeded Monte Carlo runs of the batched simulator (los_evaluate's ``consistent_6_3a``: sigma_range
1 m and sigma_bearing 0.01 rad for both sensors, the target's process noise 0.3 m/s^2).

The average NEES is the mean over runs and over the steps from t = 2 s (the one-point start
left out) of e^T P^-1 e with 4 degrees of freedom; it must lie in the two-sided 95 % interval
of an average over 100 runs, chi2(400) / 100 = [3.46, 4.57]. (The time average treats the
steps as one long average of per-step run averages; the per-step interval is the usual check.)
"""

import numpy as np
import pytest

from los_interfaces_py import scenario as scenarios
from los_observer.evaluation import estimation as evaluation
from los_observer.evaluation.cli import consistent_6_3a
from los_observer.simulation.batch import simulate_batch

RUNS = 100


@pytest.fixture(scope="module")
def metrics():
    scenario = consistent_6_3a()
    result = simulate_batch(scenario, list(range(RUNS)), history_steps=600)
    assert result.captured.all()
    return evaluation.estimation_metrics(result, skip_steps=int(round(2.0 / scenario.sample_time)))


def test_sensors_are_of_equal_quality():
    sensors = consistent_6_3a().sensors
    assert len(sensors) == 2 and sensors[0].sigma_range == sensors[1].sigma_range
    assert sensors[0].sigma_bearing == sensors[1].sigma_bearing
    assert consistent_6_3a().target.motion == scenarios.load("6.3a").target.motion


def test_fusion_beats_the_best_local_filter_by_15_percent(metrics):
    target = metrics.tracks["target"]
    best = min(target.estimators[name].position_rmse for name in ("sensor_1", "sensor_2"))
    fused = target.estimators["fused"].position_rmse
    print(f"fused {fused:.3f} m, best local {best:.3f} m, ratio {fused / best:.3f}")
    assert fused < 0.85 * best


@pytest.mark.parametrize("estimator", ["fused", "centralised"])
def test_average_nees_is_inside_the_95_percent_interval(metrics, estimator):
    low, high = evaluation.nees_interval(4, RUNS)
    assert (low, high) == pytest.approx((3.4648, 4.5731), abs=1e-3)
    value = metrics.tracks["target"].estimators[estimator].nees
    print(f"{estimator}: average NEES {value:.2f} in [{low:.2f}, {high:.2f}]")
    assert low <= value <= high


def test_the_scenario_file_process_noise_is_over_confident():
    """What the evaluation reports for 6.3a as filed (q = 0.2 m/s^2): NEES well above 4."""
    scenario = scenarios.load("6.3a")
    result = simulate_batch(scenario, list(range(30)), history_steps=300)
    value = (
        evaluation.estimation_metrics(result, skip_steps=20)
        .tracks["target"]
        .estimators["fused"]
        .nees
    )
    assert value > evaluation.nees_interval(4, 30)[1] and np.isfinite(value)
