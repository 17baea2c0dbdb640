"""Nearly-constant-velocity model (29) and the n-step predictor (40)-(41)."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from los_observer.observer.core.ncv import noise_gain, process_noise, transition_matrix
from los_observer.observer.core.predictor import apply_n_step, n_step_matrices


def predict_n_steps(x, p, f, gqg, n):
    """(40)-(41) by the core's two steps."""
    return apply_n_step(x, p, *n_step_matrices(f, gqg, n))


def test_transition_matrix_hand_values():
    expected = np.array([[1, 0.5, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0.5], [0, 0, 0, 1]])
    np.testing.assert_array_equal(transition_matrix(0.5), expected)


def test_noise_gain_hand_values():
    expected = np.array([[0.125, 0], [0.5, 0], [0, 0.125], [0, 0.5]])
    np.testing.assert_array_equal(noise_gain(0.5), expected)


def test_process_noise_hand_values():
    # Q = 2^2 I: per axis 4 * [[dt^4/4, dt^3/2], [dt^3/2, dt^2]] at dt = 0.5.
    block = np.array([[0.0625, 0.25], [0.25, 1.0]])
    expected = np.zeros((4, 4))
    expected[np.ix_([0, 1], [0, 1])] = block
    expected[np.ix_([2, 3], [2, 3])] = block
    np.testing.assert_allclose(process_noise(0.5, 2.0), expected, atol=1e-15)
    assert np.linalg.matrix_rank(process_noise(0.5, 2.0)) == 2  # G Q G^T is singular


def _random_spd(rng, n=4):
    a = rng.standard_normal((n, n))
    return a @ a.T + 0.1 * np.eye(n)


@settings(max_examples=60, deadline=None)
@given(
    n=st.integers(0, 12),
    dt=st.floats(0.01, 2.0),
    q=st.floats(0.0, 5.0),
    seed=st.integers(0, 2**31),
)
def test_predictor_equals_n_repeated_predictions(n, dt, q, seed):
    rng = np.random.default_rng(seed)
    x, p = rng.standard_normal(4), _random_spd(rng)
    f, gqg = transition_matrix(dt), process_noise(dt, q)
    x_loop, p_loop = x.copy(), p.copy()
    for _ in range(n):
        x_loop, p_loop = f @ x_loop, f @ p_loop @ f.T + gqg
    x_n, p_n = predict_n_steps(x, p, f, gqg, n)
    np.testing.assert_allclose(x_n, x_loop, rtol=1e-10, atol=1e-10)
    np.testing.assert_allclose(p_n, p_loop, rtol=1e-10, atol=1e-10)


def test_predictor_n_zero_is_identity_and_negative_rejected():
    x, p = np.arange(4.0), np.eye(4)
    x0, p0 = predict_n_steps(x, p, transition_matrix(1.0), process_noise(1.0, 1.0), 0)
    np.testing.assert_array_equal(x0, x)
    np.testing.assert_array_equal(p0, p)
    with pytest.raises(ValueError):
        predict_n_steps(x, p, transition_matrix(1.0), process_noise(1.0, 1.0), -1)
