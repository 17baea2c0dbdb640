"""The sensors' health monitor (observer/core/health.py): the chi-square thresholds, the rule on
synthetic normalised innovations (left out within a stated number of reports, taken back W
reports after the fault ends, never the last sensor, never on a common-mode failure) and the
tracker's hook on a synthetic range bias (the fusion is that of the healthy sensors only)."""

import numpy as np
import pytest
from scipy.stats import chi2
from support import fuse_one

from los_interfaces_py.measurement import range_bearing
from los_observer.observer.core.config import SensorModel
from los_observer.observer.core.health import (
    OWN,
    REFERENCE,
    HealthError,
    HealthMonitor,
    HealthSettings,
    Reason,
    chi2_even_quantile,
    window_thresholds,
)
from los_observer.observer.core.tracker import FusionTracker

W = 20
SETTINGS = HealthSettings(W, 0.9999, 0.99)


@pytest.mark.parametrize(
    "probability, k", [(0.9999, 1), (0.9999, 20), (0.99, 20), (0.5, 3), (0.999, 200)]
)
def test_the_even_dof_quantile_is_scipys(probability, k):
    assert chi2_even_quantile(probability, k) == pytest.approx(
        chi2.ppf(probability, 2 * k), rel=1e-9
    )


def test_the_window_thresholds_are_chi2_2n_over_n():
    thresholds = window_thresholds(W, 0.9999)
    assert thresholds[0] == np.inf
    assert thresholds[1] == pytest.approx(18.420680743952367)  # the gate: chi2.ppf(0.9999, 2)
    np.testing.assert_allclose(
        thresholds[1:], chi2.ppf(0.9999, 2 * np.arange(1, W + 1)) / np.arange(1, W + 1)
    )


@pytest.mark.parametrize(
    "settings, message",
    [
        (dict(window=-1), "window"),
        (dict(probability=1.0), "probabilities"),
        (dict(probability=0.99, recovery_probability=0.99), "probabilities"),
    ],
)
def test_invalid_settings_are_a_health_error(settings, message):
    with pytest.raises(HealthError, match=message):
        HealthSettings(**settings)


def feed(monitor, own, reference, size=None, available=None):
    """One report of every sensor: own and reference NIS (N,) of run 0."""
    n = len(own)
    size = np.full((1, n), n - 1) if size is None else np.asarray(size).reshape(1, n)
    available = np.ones(n, dtype=bool) if available is None else np.asarray(available)
    monitor.observe(
        0.0,
        np.ones(n, dtype=bool),
        np.asarray(own, float)[None],
        np.asarray(reference, float)[None],
        size,
        available,
    )
    return monitor.healthy[0].copy()


def test_a_large_bias_is_left_out_at_its_first_report_and_taken_back_w_reports_after_it_ends():
    """Reports 0-29 consistent (NIS 2, the mean of chi2(2)); 30-59 sensor 1 biased (own and
    reference NIS 50); from 60 consistent again."""
    monitor = HealthMonitor(3, 1, SETTINGS)
    history = []
    for k in range(100):
        bad = 30 <= k < 60
        history.append(
            feed(monitor, [2.0, 50.0 if bad else 2.0, 2.0], [2.0, 50.0 if bad else 2.0, 2.0])
        )
    out = [k for k, h in enumerate(history) if not h[1]]
    assert out[0] == 30  # the first biased report: (19 x 2 + 50) / 20 = 4.4 > 4.10
    assert out[-1] == 78 and len(out) == 49  # back once 20 consistent reports followed it (60-79)
    assert all(h[0] and h[2] for h in history)
    assert monitor.exclusions[0].tolist() == [0, 1, 0] and monitor.recoveries[0].tolist() == [
        0,
        1,
        0,
    ]
    reason = monitor.reason(0, 1)
    assert (
        reason.test in (OWN, REFERENCE)
        and reason.mean == pytest.approx(4.4)
        and reason.count == 20
    )
    assert reason.text.endswith("mean NIS 4.4 over 20 reports > 4.10")


def test_a_small_bias_takes_as_many_reports_as_the_window_mean_needs():
    """Own NIS 6 (a bias of 2 sigma: 2 + 2^2) from report 20: the mean of 20 exceeds
    chi2.ppf(0.9999, 40) / 20 = 4.10 once more than 10 of them are biased."""
    monitor = HealthMonitor(2, 1, SETTINGS)
    for k in range(60):
        healthy = feed(monitor, [2.0, 6.0 if k >= 20 else 2.0], [np.nan, np.nan], size=[1, 1])
        if not healthy[1]:
            break
    assert k == 30 and monitor.reason(0, 1).test == OWN  # the 11th biased report


def test_with_two_sensors_the_reference_test_never_leaves_one_out():
    """A disagreement between two sensors does not say which is wrong."""
    monitor = HealthMonitor(2, 1, SETTINGS)
    for _ in range(40):
        healthy = feed(monitor, [2.0, 2.0], [500.0, 500.0], size=[1, 1])
    assert healthy.all() and not monitor.exclusions.any()


def test_when_most_sensors_fail_together_none_is_left_out():
    """A common-mode failure (the robot did not move as commanded): the model, not a sensor."""
    monitor = HealthMonitor(3, 1, SETTINGS)
    for _ in range(10):
        healthy = feed(monitor, [80.0, 90.0, 2.0], [2.0, 2.0, 2.0])
    assert healthy.all()


def test_the_last_sensor_in_is_never_left_out():
    monitor = HealthMonitor(2, 1, SETTINGS)
    feed(monitor, [2.0, 500.0], [2.0, 500.0], size=[1, 1])
    assert monitor.healthy[0].tolist() == [True, False]
    for _ in range(10):
        healthy = feed(monitor, [500.0, 2.0], [500.0, 500.0], size=[0, 1])
    assert healthy.tolist() == [True, False]


def test_a_sensor_out_comes_back_only_on_its_reference_not_its_own_filter():
    """While out its own filter only predicts (its NIS look consistent whatever it reports): the
    reference innovations against the sensors in decide."""
    monitor = HealthMonitor(3, 1, SETTINGS)
    feed(monitor, [2.0, 500.0, 2.0], [2.0, 500.0, 2.0])
    for _ in range(3 * W):
        healthy = feed(monitor, [2.0, 0.1, 2.0], [2.0, 40.0, 2.0])
    assert not healthy[1]


def test_runs_are_judged_apart():
    monitor = HealthMonitor(3, 2, SETTINGS)
    own = np.array([[2.0, 2.0, 2.0], [2.0, 500.0, 2.0]])
    monitor.observe(
        0.0, np.ones(3, dtype=bool), own, own, np.full((2, 3), 2), np.ones(3, dtype=bool)
    )
    assert monitor.healthy.tolist() == [[True, True, True], [True, False, True]]
    monitor.keep(np.array([False, True]))
    assert monitor.healthy.tolist() == [[True, False, True]] and monitor.reason(0, 1) is not None


def test_the_reason_reads_as_stated():
    assert Reason(OWN, 37.24, 20, 3.5).text == "inconsistent: mean NIS 37.2 over 20 reports > 3.50"
    assert (
        Reason(REFERENCE, 9.0, 1, 18.42).text
        == "inconsistent with the others: mean NIS 9.0 over 1 report > 18.42"
    )


# --------------------------------------------------------------------------- the tracker's hook
SENSORS = (
    SensorModel((0.0, 0.0), 0.5, 0.004),
    SensorModel((60.0, -30.0), 0.5, 0.004),
    SensorModel((-40.0, 40.0), 0.5, 0.004),
)
BIAS = (40, 80)  # sensor 2 (index 1) reports its range +5 m in these steps
DT = 0.5


def biased_run(runs_biased, steps=130, health=SETTINGS, gate=18.420680743952367):
    """A tracker over len(runs_biased) runs on a constant-velocity target; sensor index 1 gets
    a +5 m range bias (10 sigma) during BIAS in the runs marked True. Returns (tracker, steps)."""
    tracker = FusionTracker(
        SENSORS,
        0.3,
        10.0,
        with_centralised=True,
        innovation_gate=gate,
        runs=len(runs_biased),
        fusion_rule="matrix",
        health=health,
    )
    rng = np.random.default_rng(7)
    out = []
    for k in range(steps):
        position = np.array([150.0, 100.0]) + k * DT * np.array([-2.0, 1.5])
        z = np.empty((len(runs_biased), len(SENSORS), 2))
        for i, s in enumerate(SENSORS):
            z[:, i] = range_bearing(position, s.position) + rng.standard_normal(2) * [
                s.sigma_range,
                s.sigma_bearing,
            ]
        z[:, 1, 0] += np.where(np.asarray(runs_biased) & (BIAS[0] <= k < BIAS[1]), 5.0, 0.0)
        out.append((position, tracker.step(k * DT, z, np.ones(len(SENSORS), dtype=bool))))
    return tracker, out


def test_a_synthetic_range_bias_is_left_out_at_once_and_taken_back_w_reports_after_it_ends():
    tracker, steps = biased_run([True])
    in_fusion = np.array([step.in_fusion[0] for _, step in steps])
    out = np.flatnonzero(~in_fusion[:, 1])
    assert out[0] == BIAS[0] and out[-1] == BIAS[1] + W - 2  # back at the 20th good report
    assert in_fusion[:, [0, 2]].all()
    assert tracker.health.exclusions[0].tolist() == [0, 1, 0]
    errors = [np.hypot(*(step.fused_state[0, [0, 2]] - position)) for position, step in steps[10:]]
    assert max(errors) < 1.5


def test_the_fusion_is_that_of_the_sensors_in_and_the_one_out_is_not_updated():
    tracker, steps = biased_run([True], steps=BIAS[0] + 5)
    _, last = steps[-1]
    assert last.in_fusion[0].tolist() == [True, False, True] and last.weights[0, 1] == 0.0
    x, p = tracker.filters.combined()
    keep = [0, 2]
    blocks = np.array(
        [[p[0, i] if i == j else tracker.filters.cross[0, i, j] for j in keep] for i in keep]
    )
    expected = fuse_one(x[0, keep], blocks, "matrix")
    np.testing.assert_allclose(last.full_state[0], expected.state, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(
        last.full_covariance[0], expected.covariance, rtol=1e-12, atol=1e-12
    )
    # Out, sensor 2's filter predicts only: its covariance grows step after step.
    traces = [np.trace(step.local_covariances[0, 1]) for _, step in steps[-4:]]
    assert all(b > a for a, b in zip(traces, traces[1:]))


def test_runs_that_differ_in_who_is_in_equal_each_run_alone():
    """Two runs, the bias in the second only: each run's fusion equals its own one-run tracker."""
    _, both = biased_run([False, True], steps=BIAS[0] + 10)
    for m, biased in enumerate((False, True)):
        _, alone = biased_run([biased], steps=BIAS[0] + 10)
        for (_, a), (_, b) in zip(alone, both):
            np.testing.assert_allclose(b.fused_state[m], a.fused_state[0], rtol=1e-9, atol=1e-9)
            assert (b.in_fusion[m] == a.in_fusion[0]).all()
    assert both[-1][1].in_fusion.tolist() == [[True, True, True], [True, False, True]]


def test_without_the_monitor_the_bias_pulls_the_fusion():
    """What the monitor is for: below the gate's reach once the biased filter has followed the
    bias (gate off here), the fused estimate is pulled off by metres."""
    _, plain = biased_run([True], steps=BIAS[1], health=None, gate=0.0)
    _, monitored = biased_run([True], steps=BIAS[1])
    pulled = np.hypot(*(plain[-1][1].fused_state[0, [0, 2]] - plain[-1][0]))
    kept = np.hypot(*(monitored[-1][1].fused_state[0, [0, 2]] - monitored[-1][0]))
    assert pulled > 1.0 and kept < 0.5 * pulled


def test_two_sensors_that_disagree_are_reported_not_left_out():
    monitor = HealthMonitor(2, 1, SETTINGS)
    for _ in range(5):
        feed(monitor, [2.0, 2.0], [60.0, 60.0], size=[1, 1])
    assert monitor.healthy.all() and monitor.disagreeing().tolist() == [[True, True]]
    for _ in range(W):
        feed(monitor, [2.0, 2.0], [2.0, 2.0], size=[1, 1])
    assert not monitor.disagreeing().any()
