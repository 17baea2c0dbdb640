"""Evaluation of batched Monte Carlo runs: PCRB, NEES, estimation and guidance metrics, plots."""

import json
import math
from dataclasses import fields, replace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.stats import chi2

from los_interfaces_py import scenario as scenarios
from los_interfaces_py.measurement import range_bearing, state_range_bearing_jacobian
from los_observer.evaluation.estimation import (
    estimation_metrics,
    evaluate_estimation,
    evaluate_guidance,
    initial_information,
    measurement_information,
    nees,
    nees_interval,
    nees_time_average_interval,
    pcrb,
    pcrb_information,
    pcrb_information_linear,
    pcrb_information_recursion,
    report_schedule,
    scenario_pcrb,
)
from los_observer.evaluation.plots import (
    plot_delay_sweep,
    plot_nees,
    plot_position_rmse,
    predictor_stops_helping,
)
from los_observer.evaluation.summaries import GuidanceRow, GuidanceSummary
from los_observer.observer.core.ekf import one_point_start as initial_state_from_detection
from los_observer.observer.core.ncv import process_noise, transition_matrix
from los_observer.simulation.batch import BatchHistory, BatchResult, TrackHistory

H_POS_X = np.array([[1.0, 0.0, 0.0, 0.0]])
H_POS = np.array([[1.0, 0.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0]])


def random_spd(rng: np.random.Generator, dim: int = 4, floor: float = 0.5) -> np.ndarray:
    a = rng.standard_normal((dim, dim))
    return a @ a.T + floor * np.eye(dim)


def kalman_covariances(f, gqg, jacobians_per_step, noises_per_step, p0):
    """Plain Kalman filter covariance recursion (Joseph form), updating at k = 0 too."""
    out, p = [], p0.copy()
    for k, (hs, rs) in enumerate(zip(jacobians_per_step, noises_per_step)):
        if k > 0:
            p = f @ p @ f.T + gqg
        for h, r in zip(hs, rs):  # sequential updates = one stacked update (independent noise)
            s = h @ p @ h.T + r
            gain = p @ h.T @ np.linalg.inv(s)
            factor = np.eye(4) - gain @ h
            p = factor @ p @ factor.T + gain @ r @ gain.T
        out.append(p)
    return np.array(out)


# ------------------------------------------------------------------------------ PCRB, linear


@pytest.mark.parametrize("singular_q", [True, False])
def test_linear_pcrb_equals_kalman_covariance(singular_q):
    rng = np.random.default_rng(3)
    f = transition_matrix(0.5)
    gqg = process_noise(0.5, 0.7) if singular_q else random_spd(rng, floor=0.1) * 0.05
    assert (np.linalg.matrix_rank(gqg) == 2) == singular_q
    r_pos, r_x = np.diag([0.4, 0.9]), np.array([[0.25]])
    # steps 0..11: both sensors, one, none (prediction only), ...
    schedule = [
        (H_POS, H_POS_X),
        (H_POS,),
        (),
        (H_POS_X,),
        (),
        (),
        (H_POS, H_POS_X),
        (H_POS_X,),
        (),
        (H_POS,),
        (H_POS, H_POS_X),
        (),
    ]
    jacobians = [list(s) for s in schedule]
    noises = [[r_pos if h is H_POS else r_x for h in s] for s in schedule]
    p0 = random_spd(rng) * 3.0
    information = pcrb_information_linear(f, gqg, jacobians, noises, np.linalg.inv(p0))
    expected = kalman_covariances(f, gqg, jacobians, noises, p0)
    assert information.shape == (len(schedule), 4, 4)
    np.testing.assert_allclose(np.linalg.inv(information), expected, rtol=1e-10, atol=1e-12)


def test_recursion_batches_over_runs():
    rng = np.random.default_rng(4)
    f, gqg = transition_matrix(0.1), process_noise(0.1, 1.0)
    j0 = np.stack([np.linalg.inv(random_spd(rng)) for _ in range(3)])  # (M, 4, 4)
    info = np.stack(
        [[measurement_information([H_POS], [np.eye(2) * (m + 1)])] * 5 for m in range(3)]
    )  # (M, K)
    batched = pcrb_information_recursion(f, gqg, info, j0)
    for m in range(3):
        np.testing.assert_allclose(
            batched[m], pcrb_information_recursion(f, gqg, info[m], j0[m]), rtol=1e-12
        )


# ------------------------------------------------------------------------- PCRB, range-bearing

SENSORS = np.array([[-10.0, -10.0], [40.0, -30.0], [100.0, 120.0]])
SIGMAS = np.array([[2.0, 0.01], [1.0, 0.02], [0.5, 0.05]])


def straight_path(steps: int, dt: float) -> np.ndarray:
    t = np.arange(steps) * dt
    return np.stack([160.0 - 1.2 * t, -1.2 + 0 * t, 160.0 + 0.8 * t, 0.8 + 0 * t], axis=-1)


def test_initial_information_is_the_one_point_start():
    state = np.array([160.0, 1.0, 150.0, -1.0])
    j0 = initial_information(state, SENSORS[:2], SIGMAS[:2], velocity_std=10.0)
    position_info = np.zeros((2, 2))
    for p, (sr, sb) in zip(SENSORS[:2], SIGMAS[:2]):
        _, cov = initial_state_from_detection(range_bearing(state[[0, 2]], p), p, sr, sb, 10.0)
        position_info += np.linalg.inv(cov[np.ix_([0, 2], [0, 2])])
    np.testing.assert_allclose(j0[np.ix_([0, 2], [0, 2])], position_info, rtol=1e-12)
    np.testing.assert_allclose(np.diag(j0)[[1, 3]], [0.01, 0.01])
    assert j0[0, 1] == j0[1, 2] == 0.0
    only_second = initial_information(
        state, SENSORS[:2], SIGMAS[:2], 10.0, reporting=[False, True]
    )
    _, cov = initial_state_from_detection(
        range_bearing(state[[0, 2]], SENSORS[1]), SENSORS[1], 1.0, 0.02, 10.0
    )
    np.testing.assert_allclose(
        only_second[np.ix_([0, 2], [0, 2])], np.linalg.inv(cov[np.ix_([0, 2], [0, 2])])
    )


def test_range_bearing_pcrb_is_the_linear_one_with_jacobians_at_the_truth():
    dt, accel, steps = 0.1, 0.2, 6
    truth = straight_path(steps, dt)
    reports = np.ones((steps, 2), bool)
    reports[[2, 4], 1] = False  # sensor 2 silent at steps 2 and 4
    j0 = initial_information(truth[0], SENSORS[:2], SIGMAS[:2], 10.0)
    information = pcrb_information(truth, SENSORS[:2], SIGMAS[:2], reports, dt, accel, j0)
    jacobians = [[]] + [
        [state_range_bearing_jacobian(truth[k], SENSORS[i]) for i in range(2) if reports[k, i]]
        for k in range(1, steps)
    ]
    noises = [[]] + [
        [np.diag(SIGMAS[i] ** 2) for i in range(2) if reports[k, i]] for k in range(1, steps)
    ]
    linear = pcrb_information_linear(
        transition_matrix(dt), process_noise(dt, accel), jacobians, noises, j0
    )
    np.testing.assert_allclose(information, linear, rtol=1e-12)
    np.testing.assert_allclose(
        information[0], j0
    )  # k = 0: the start, its detections not added again
    # one step by hand
    f, gqg = transition_matrix(dt), process_noise(dt, accel)
    by_hand = np.linalg.inv(gqg + f @ np.linalg.inv(j0) @ f.T)
    for i in range(2):
        h = state_range_bearing_jacobian(truth[1], SENSORS[i])
        by_hand += h.T @ np.diag(1.0 / SIGMAS[i] ** 2) @ h
    np.testing.assert_allclose(information[1], by_hand, rtol=1e-12)


def test_range_bearing_pcrb_batches_over_runs_and_skips_nan_states():
    dt, steps = 0.1, 8
    paths = np.stack([straight_path(steps, dt), straight_path(steps, dt) + [5.0, 0.0, -3.0, 0.0]])
    paths[1, 5:] = np.nan  # run 1 over after step 4
    reports = np.ones((steps, 2), bool)
    j0 = initial_information(paths[:, 0], SENSORS[:2], SIGMAS[:2], 10.0)
    bound = pcrb(paths, SENSORS[:2], SIGMAS[:2], reports, dt, 1.0, j0)
    assert bound.shape == (2, steps, 4, 4) and np.all(np.isfinite(bound))
    single = pcrb(paths[1, :5], SENSORS[:2], SIGMAS[:2], reports[:5], dt, 1.0, j0[1])
    np.testing.assert_allclose(bound[1, :5], single, rtol=1e-12)
    assert np.trace(bound[1, 7]) > np.trace(bound[1, 4])  # no information after the run ended


def test_pcrb_decreases_with_another_sensor_and_has_positive_diagonal():
    dt, steps = 0.1, 30
    truth = straight_path(steps, dt)
    reports = report_schedule_for(steps, periods=[1, 3, 2])
    traces = []
    for n in (1, 2, 3):
        j0 = initial_information(truth[0], SENSORS[:n], SIGMAS[:n], 10.0, reports[0, :n])
        bound = pcrb(truth, SENSORS[:n], SIGMAS[:n], reports[:, :n], dt, 0.2, j0)
        assert np.all(np.diagonal(bound, axis1=-2, axis2=-1) > 0)
        traces.append(np.trace(bound, axis1=-2, axis2=-1))
    assert np.all(traces[1] < traces[0]) and np.all(traces[2] < traces[1])


def report_schedule_for(steps, periods):
    return np.arange(steps)[:, None] % np.array(periods)[None, :] == 0


@settings(max_examples=25, deadline=None)
@given(
    st.lists(st.tuples(st.floats(-200, 200), st.floats(-200, 200)), min_size=2, max_size=4),
    st.floats(0.05, 3.0),
    st.floats(0.001, 0.1),
)
def test_information_grows_with_every_sensor_added(positions, sigma_range, sigma_bearing):
    dt, steps = 0.2, 10
    truth = straight_path(steps, dt)
    sensors = np.array(positions)
    sigmas = np.tile([sigma_range, sigma_bearing], (len(sensors), 1))
    reports = np.ones((steps, len(sensors)), bool)
    fewer = pcrb_information(
        truth,
        sensors[:-1],
        sigmas[:-1],
        reports[:, :-1],
        dt,
        0.5,
        initial_information(truth[0], sensors[:-1], sigmas[:-1], 5.0),
    )
    more = pcrb_information(
        truth,
        sensors,
        sigmas,
        reports,
        dt,
        0.5,
        initial_information(truth[0], sensors, sigmas, 5.0),
    )
    for k in range(steps):  # J(more) - J(fewer) is positive semi-definite (Loewner order)
        difference = more[k] - fewer[k]
        assert np.linalg.eigvalsh(difference).min() >= -1e-9 * np.abs(more[k]).max()


def test_scenario_pcrb_uses_the_filters_model():
    scenario = scenarios.load("6.3a")
    scenario = replace(
        scenario, sensors=(scenario.sensors[0], replace(scenario.sensors[1], rate=5.0))
    )
    truth = straight_path(7, scenario.sample_time)
    reports = report_schedule(scenario, 7)
    np.testing.assert_array_equal(reports[:, 1], [True, False, True, False, True, False, True])
    positions, sigmas = SENSORS[:2], SIGMAS[:2]  # 6.3a's sensors
    j0 = initial_information(truth[0], positions, sigmas, 10.0)
    expected = pcrb(truth, positions, sigmas, reports, 0.1, 0.2, j0)
    np.testing.assert_allclose(scenario_pcrb(scenario, truth, "target"), expected, rtol=1e-12)
    own = scenario_pcrb(scenario, truth, "robot", sensors=[1])
    j0_own = initial_information(truth[0], positions[1:], sigmas[1:], 10.0)
    np.testing.assert_allclose(
        own, pcrb(truth, positions[1:], sigmas[1:], reports[:, 1:], 0.1, 1.0, j0_own), rtol=1e-12
    )


# ------------------------------------------------------------------------------------ NEES


def test_nees_hand_values_and_nan():
    assert nees([1.0, 2.0], np.diag([1.0, 4.0])) == pytest.approx(2.0)
    assert nees([1.0, 0.0], [[2.0, 1.0], [1.0, 1.0]]) == pytest.approx(
        1.0
    )  # P^-1 = [[1, -1], [-1, 2]]
    values = nees(
        [[1.0, 0.0], [np.nan, 0.0], [0.0, 3.0]], np.stack([np.eye(2), np.eye(2), np.zeros((2, 2))])
    )
    assert (
        values[0] == pytest.approx(1.0) and np.isnan(values[1]) and np.isnan(values[2])
    )  # singular P: NaN


def test_average_nees_of_gaussian_errors_is_inside_the_interval():
    rng = np.random.default_rng(11)
    p = random_spd(rng)
    errors = rng.multivariate_normal(np.zeros(4), p, size=2000)
    low, high = nees_interval(4, 2000)
    assert low < np.mean(nees(errors, p)) < high
    assert np.mean(nees(3.0 * errors, p)) > high  # an inconsistent (overconfident) filter fails


def test_nees_intervals_are_chi_square_quantiles():
    low, high = nees_interval(4, 50)
    np.testing.assert_allclose([low, high], chi2.ppf([0.025, 0.975], 200) / 50)
    np.testing.assert_allclose(
        nees_interval(2, 10, confidence=0.9), chi2.ppf([0.05, 0.95], 20) / 10
    )
    np.testing.assert_allclose(
        nees_time_average_interval(4, 50, 30), chi2.ppf([0.025, 0.975], 4 * 1500) / 1500
    )
    lows, highs = nees_interval(4, np.array([0, 1, 50]))
    assert np.isnan(lows[0]) and np.isnan(highs[0]) and highs[2] == pytest.approx(high)


@settings(max_examples=50, deadline=None)
@given(st.floats(-math.pi, math.pi), st.integers(0, 10_000))
def test_nees_is_invariant_under_a_common_rotation(angle, seed):
    rng = np.random.default_rng(seed)
    p, e = random_spd(rng, floor=0.1), rng.standard_normal(4)
    c, s = math.cos(angle), math.sin(angle)
    rotation = np.zeros(
        (4, 4)
    )  # the same rotation of position and of velocity, order [x, vx, y, vy]
    rotation[np.ix_([0, 2], [0, 2])] = rotation[np.ix_([1, 3], [1, 3])] = [[c, -s], [s, c]]
    assert nees(rotation @ e, rotation @ p @ rotation.T) == pytest.approx(nees(e, p), rel=1e-8)


# ------------------------------------------------------------------- metrics on a synthetic batch


def synthetic_result(with_centralised: bool = True) -> BatchResult:
    """M = 2 runs, K = 3 steps, 2 sensors of 6.3a; errors chosen by hand (see the tests)."""
    scenario = scenarios.load("6.3a")
    runs, steps = 2, 3
    target_true = straight_path(steps, 0.1)
    robot_true = np.stack([straight_path(steps, 0.1) * 0.5, straight_path(steps, 0.1) * 0.4])
    active = np.array([[True, True, True], [True, True, False]])
    # position error (ex, ey) per (m, k); velocity error [1, 0] everywhere
    pos_err = np.array(
        [[[3.0, 4.0], [1.0, 0.0], [0.0, 2.0]], [[0.0, 1.0], [2.0, 2.0], [100.0, 100.0]]]
    )  # run 1, step 2 inactive: ignored
    err = np.zeros((runs, steps, 4))
    err[..., 0], err[..., 2], err[..., 1] = pos_err[..., 0], pos_err[..., 1], 1.0
    cov = np.broadcast_to(np.eye(4), (runs, steps, 4, 4)).copy()

    def estimates(truth, scale):
        return truth + scale * err

    target = np.broadcast_to(target_true, (runs, steps, 4))
    target_local = np.stack([estimates(target, 2.0), estimates(target, 3.0)], axis=2)
    target_local[0, 0, 1] = np.nan  # sensor_2's filter had no estimate at run 0, step 0
    robot_local = np.stack([estimates(robot_true, 2.0), estimates(robot_true, 3.0)], axis=2)
    local_cov = np.stack([cov, cov], axis=2)
    nan = np.full((runs, steps, 4), np.nan)

    def track(truth, local):
        return TrackHistory(
            local=local,
            local_cov=local_cov,
            fused=estimates(truth, 1.0),
            fused_cov=cov,
            centralised=estimates(truth, 0.5) if with_centralised else nan,
            centralised_cov=cov if with_centralised else np.full_like(cov, np.nan),
            weights=np.full((runs, steps, 2), 0.5),
        )

    history = BatchHistory(
        t=np.arange(steps) * 0.1,
        active=active,
        target_true=target_true,
        robot_true=robot_true,
        target=track(target, target_local),
        robot=track(robot_true, robot_local),
        applied_heading=np.zeros((runs, steps)),
        commanded_heading=np.zeros((runs, steps)),
        saturated=np.array([[False, True, False], [False] * 3]),
        los_deviation=np.zeros((runs, steps)),
        distance=np.ones((runs, steps)),
    )
    return BatchResult(
        scenario=scenario,
        run_seeds=(0, 1),
        sensor_names=("sensor_1", "sensor_2"),
        captured=np.array([True, False]),
        capture_time=np.array([12.5, np.nan]),
        miss_distance=np.array([1.5, 4.0]),
        los_deviation_rms=np.array([0.2, 0.4]),
        los_deviation_max=np.array([0.5, 1.1]),
        history=history,
    )


# squared position errors of the active samples (run, step): 25, 1, 4 | 1, 8 ; velocity error 1
SQ_T = [(25.0 + 1.0) / 2, (1.0 + 8.0) / 2, 4.0]  # per step over active runs (step 2: run 0 only)
SQ_ALL = (25.0 + 1.0 + 4.0 + 1.0 + 8.0) / 5


def test_rmse_by_hand_excludes_inactive_steps_and_nan():
    metrics = estimation_metrics(synthetic_result())
    fused = metrics.tracks["target"].estimators["fused"]
    np.testing.assert_allclose(fused.position_rmse_t, np.sqrt(SQ_T))
    np.testing.assert_allclose(fused.velocity_rmse_t, [1.0, 1.0, 1.0])
    assert fused.position_rmse == pytest.approx(math.sqrt(SQ_ALL))
    np.testing.assert_array_equal(fused.samples_t, [2, 2, 1])
    assert fused.samples == 5
    central = metrics.tracks["target"].estimators["centralised"]
    assert central.position_rmse == pytest.approx(0.5 * math.sqrt(SQ_ALL))
    # NEES with P = I: |e|^2 = scale^2 (|pos err|^2 + 1)
    np.testing.assert_allclose(fused.nees_t, np.array(SQ_T) + 1.0)
    assert fused.nees == pytest.approx(SQ_ALL + 1.0)
    np.testing.assert_allclose(fused.nees_position_t, SQ_T)
    # sensor_2 (scale 3) lost run 0 step 0 (NaN): step 0 averages run 1 only
    local_2 = metrics.tracks["target"].estimators["sensor_2"]
    np.testing.assert_allclose(local_2.position_rmse_t, 3.0 * np.sqrt([1.0, 4.5, 4.0]))
    assert local_2.position_rmse == pytest.approx(3.0 * math.sqrt((1.0 + 1.0 + 8.0 + 4.0) / 4))
    assert local_2.samples == 4


def test_skip_steps_drops_the_start_from_the_overall_numbers_only():
    metrics = estimation_metrics(synthetic_result(), skip_steps=1)
    fused = metrics.tracks["target"].estimators["fused"]
    assert fused.position_rmse == pytest.approx(math.sqrt((1.0 + 8.0 + 4.0) / 3))
    np.testing.assert_allclose(fused.position_rmse_t, np.sqrt(SQ_T))  # the series is complete
    # fraction of steps k >= 1 whose average NEES is inside its interval (2 runs, then 1 run)
    inside = [
        lo <= v <= hi
        for v, (lo, hi) in zip(fused.nees_t[1:], [nees_interval(4, 2), nees_interval(4, 1)])
    ]
    assert fused.nees_in_interval == pytest.approx(np.mean(inside))


def test_ratios_and_pcrb_as_defined():
    result = synthetic_result()
    metrics = estimation_metrics(result)
    target = metrics.tracks["target"]
    est = target.estimators
    assert target.fused_to_centralised == pytest.approx(2.0)  # scales 1 / 0.5
    assert target.best_local == "sensor_1"
    assert target.fused_to_best_local == pytest.approx(0.5)  # scales 1 / 2
    bound = scenario_pcrb(result.scenario, result.history.target_true, "target")
    bound_trace = bound[:, 0, 0] + bound[:, 2, 2]
    np.testing.assert_allclose(target.pcrb_position_t, np.sqrt(bound_trace))
    weights = np.array([2, 2, 1])  # active runs per step
    assert est["fused"].pcrb_position == pytest.approx(math.sqrt(weights @ bound_trace / 5))
    assert est["fused"].rmse_to_pcrb == pytest.approx(
        est["fused"].position_rmse / est["fused"].pcrb_position
    )
    own = scenario_pcrb(result.scenario, result.history.target_true, "target", sensors=[0])
    np.testing.assert_allclose(
        est["sensor_1"].pcrb_position_t, np.sqrt(own[:, 0, 0] + own[:, 2, 2])
    )
    assert np.all(est["sensor_1"].pcrb_position_t > target.pcrb_position_t)
    # robot: a bound per run along its own path, RMS over the active runs
    robot = metrics.tracks["robot"]
    per_run = scenario_pcrb(result.scenario, result.history.robot_true, "robot")
    traces = per_run[..., 0, 0] + per_run[..., 2, 2]
    np.testing.assert_allclose(robot.pcrb_position_t[:2], np.sqrt(traces[:, :2].mean(axis=0)))
    assert robot.pcrb_position_t[2] == pytest.approx(math.sqrt(traces[0, 2]))


def test_summary_is_json_serialisable_with_nan_as_none():
    summary = evaluate_estimation(synthetic_result(with_centralised=False))
    text = json.dumps(summary.to_json(), allow_nan=False)
    assert "centralised" not in summary.target.estimators
    assert summary.target.fused_to_centralised is None
    assert summary.target.estimators["fused"].position_rmse == pytest.approx(math.sqrt(SQ_ALL))
    assert summary.runs == 2 and summary.skip_steps == 0
    with_series = estimation_metrics(synthetic_result()).summary(series=True)
    json.dumps(with_series.to_json(), allow_nan=False)
    assert len(with_series.robot.estimators["sensor_1"].position_rmse_t) == 3
    assert text


def test_guidance_metrics():
    summary = evaluate_guidance(synthetic_result())
    json.dumps(summary.to_json(), allow_nan=False)
    assert summary.capture_rate == 0.5 and summary.captured == 1
    assert (
        summary.capture_time_mean == summary.capture_time_min == summary.capture_time_max == 12.5
    )
    assert summary.capture_time_std is None  # one captured run
    assert summary.miss_distance_mean == pytest.approx(2.75) and summary.miss_distance_max == 4.0
    assert summary.los_deviation_rms == pytest.approx(0.3) and summary.los_deviation_max == 1.1
    assert summary.saturated_fraction == pytest.approx(1 / 5)


# ----------------------------------------------------------------------------------- plots


def _sweep_row(n, predictor, los_deviation_rms, capture_rate):
    """A delay case with the numbers the delay-sweep plot reads (the rest not measured)."""
    unmeasured = dict.fromkeys(f.name for f in fields(GuidanceSummary))
    guidance = GuidanceSummary(
        **{
            **unmeasured,
            "los_deviation_rms": los_deviation_rms,
            "capture_rate": capture_rate,
            "capture_time_mean": 40.0 + n,
        }
    )
    return GuidanceRow("s", "scalar", "delay", n, predictor, "full", 0.0, guidance)


SWEEP = [
    _sweep_row(n, p, v, c)
    for n, p, v, c in [
        (0, True, 0.1, 1.0),
        (0, False, 0.1, 1.0),
        (1, True, 0.12, 1.0),
        (1, False, 0.3, 1.0),
        (2, True, 0.2, 1.0),
        (2, False, 0.5, 0.8),
        (3, True, 0.9, 0.5),
        (3, False, 0.8, 0.4),
    ]
]


def test_predictor_stops_helping():
    assert predictor_stops_helping(SWEEP) == 3
    assert predictor_stops_helping(SWEEP[:6]) is None


def test_plots_write_pngs(tmp_path):
    metrics = estimation_metrics(synthetic_result())
    for path in (
        plot_position_rmse(metrics, tmp_path / "rmse.png"),
        plot_nees(metrics, tmp_path / "nees.png"),
        plot_delay_sweep(SWEEP, tmp_path / "sweep.png"),
    ):
        assert path.exists() and path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
