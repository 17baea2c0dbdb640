"""Cross-covariance (34) and scalar-weighted fusion (35)-(37)."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from support import fuse_one

from los_observer.observer.core.fusion import (
    propagate_cross_covariance,
    scalar_weights_batch,
    trace_matrix,
)
from los_observer.observer.core.ncv import process_noise, transition_matrix


def equation_35(p1, p2, p12):
    """The weights (35) written out for two sensors."""
    t1, t2, t12 = np.trace(p1), np.trace(p2), np.trace(p12)
    denominator = t1 + t2 - 2.0 * t12
    return (t2 - t12) / denominator, (t1 - t12) / denominator


def scalar_weights(sigma):
    """The core's lambda for one trace matrix Sigma (N, N)."""
    weights, usable = scalar_weights_batch(sigma[None])
    assert usable[0]
    return weights[0]


def joint_local_covariances(seed: int, n_sensors: int, dim: int = 4) -> np.ndarray:
    """(N, N, dim, dim) blocks of a random valid joint covariance of N local errors."""
    rng = np.random.default_rng(seed)
    a = rng.standard_normal((n_sensors * dim, n_sensors * dim + 2))
    joint = a @ a.T + 1e-3 * np.eye(n_sensors * dim)
    return joint.reshape(n_sensors, dim, n_sensors, dim).transpose(0, 2, 1, 3)


def test_cross_covariance_hand_values():
    # P12 = 0.5 I, F(1), no process noise, sensor 1 with I - K1 H1 = diag(0.5, 1, 0.5, 1),
    # sensor 2 silent.
    update_1 = np.diag([0.5, 1.0, 0.5, 1.0])
    f = transition_matrix(1.0)
    result = propagate_cross_covariance(
        0.5 * np.eye(4), f, f, np.zeros((4, 4)), update_1, np.eye(4)
    )
    block = np.array([[0.5, 0.25], [0.5, 0.5]])  # diag(0.5, 1) @ (0.5 * [[2, 1], [1, 1]])
    expected = np.zeros((4, 4))
    expected[np.ix_([0, 1], [0, 1])] = block
    expected[np.ix_([2, 3], [2, 3])] = block
    np.testing.assert_allclose(result, expected)


def test_cross_covariance_includes_process_noise():
    gqg = process_noise(1.0, 1.0)
    f = transition_matrix(1.0)
    result = propagate_cross_covariance(np.zeros((4, 4)), f, f, gqg, np.eye(4), np.eye(4))
    np.testing.assert_allclose(result, gqg)  # common process noise correlates the local errors


def test_two_sensor_hand_values():
    # tr P1 = 4, tr P2 = 8, tr P12 = 1: lambda_1 = (8 - 1) / (4 + 8 - 2), lambda_2 = (4 - 1) / 10.
    p1, p2, p12 = np.eye(4), 2 * np.eye(4), 0.25 * np.eye(4)
    assert equation_35(p1, p2, p12) == pytest.approx((0.7, 0.3))
    assert scalar_weights(trace_matrix(np.array([[p1, p12], [p12.T, p2]]))) == pytest.approx(
        [0.7, 0.3]
    )
    fused = fuse_one(
        np.array([[1.0, 0, 0, 0], [2.0, 0, 0, 0]]), np.array([[p1, p12], [p12.T, p2]])
    )
    np.testing.assert_allclose(fused.weights, [0.7, 0.3])
    np.testing.assert_allclose(fused.state, [0.7 * 1 + 0.3 * 2, 0, 0, 0])
    expected_p0 = 0.49 * p1 + 0.09 * p2 + 0.21 * (p12 + p12.T)  # (37)
    np.testing.assert_allclose(fused.covariance, expected_p0)


@settings(max_examples=100, deadline=None)
@given(seed=st.integers(0, 2**31))
def test_n_sensor_rule_equals_equation_35_at_two_sensors(seed):
    blocks = joint_local_covariances(seed, 2)
    lam = scalar_weights(trace_matrix(blocks))
    lam1, lam2 = equation_35(blocks[0, 0], blocks[1, 1], blocks[0, 1])
    np.testing.assert_allclose(lam, [lam1, lam2], rtol=1e-9, atol=1e-12)


@settings(max_examples=100, deadline=None)
@given(seed=st.integers(0, 2**31), n_sensors=st.integers(1, 6))
def test_weights_sum_to_one_and_fused_trace_is_at_most_each_local(seed, n_sensors):
    blocks = joint_local_covariances(seed, n_sensors)
    rng = np.random.default_rng(seed + 1)
    fused = fuse_one(rng.standard_normal((n_sensors, 4)), blocks)
    assert fused.weights.sum() == pytest.approx(1.0, abs=1e-12)
    local_traces = [np.trace(blocks[i, i]) for i in range(n_sensors)]
    assert np.trace(fused.covariance) <= min(local_traces) * (1 + 1e-9)
    # (37) in its N-sensor form
    expected = sum(
        fused.weights[i] * fused.weights[j] * blocks[i, j]
        for i in range(n_sensors)
        for j in range(n_sensors)
    )
    np.testing.assert_allclose(fused.covariance, expected, rtol=1e-9, atol=1e-12)


def test_identical_fully_correlated_estimates_still_fuse():
    p = np.eye(4)
    fused = fuse_one(np.ones((2, 4)), np.array([[p, p], [p, p]]))  # Sigma singular
    assert fused.weights.sum() == pytest.approx(1.0)
    np.testing.assert_allclose(fused.covariance, p)


@pytest.mark.parametrize("bad", [np.nan, np.inf])
def test_non_finite_covariances_fail_the_fusion(bad):
    blocks = joint_local_covariances(0, 2)
    blocks[0, 0, 0, 0] = bad
    assert fuse_one(np.zeros((2, 4)), blocks).failed
