"""The coordinated-turn model (observer.core.ct): its Jacobian against a numerical one, the
exact turn it makes, and its limit (the NCV model) at omega = 0."""

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from los_observer.observer.core.ct import (
    ct_jacobian,
    ct_process_noise,
    ct_transition,
    ncv5_process_noise,
    ncv5_transition_matrix,
)
from los_observer.observer.core.ncv import transition_matrix


def numerical_jacobian(x, dt, eps=1e-6):
    jac = np.zeros((5, 5))
    for j in range(5):
        step = np.zeros(5)
        step[j] = eps * max(1.0, abs(x[j]))
        jac[:, j] = (ct_transition(x + step, dt) - ct_transition(x - step, dt)) / (2 * step[j])
    return jac


@given(
    vx=st.floats(-20, 20),
    vy=st.floats(-20, 20),
    omega=st.floats(-1.0, 1.0),
    dt=st.floats(0.01, 2.0),
)
def test_ct_jacobian_matches_the_numerical_one(vx, vy, omega, dt):
    x = np.array([10.0, vx, -5.0, vy, omega])
    np.testing.assert_allclose(ct_jacobian(x, dt), numerical_jacobian(x, dt), rtol=1e-5, atol=1e-6)


@pytest.mark.parametrize("omega", [0.0, 1e-9, -3e-6, 2e-5])
def test_ct_jacobian_near_zero_turn_rate(omega):
    x = np.array([0.0, 3.0, 0.0, -1.0, omega])
    np.testing.assert_allclose(
        ct_jacobian(x, 0.5), numerical_jacobian(x, 0.5, eps=1e-4), rtol=1e-4, atol=1e-7
    )


def test_a_quarter_turn_is_exact():
    """Speed 2 m/s, omega = pi/2 rad/s for 1 s: heading +x to +y on a circle of radius 4/pi."""
    radius = 2.0 / (math.pi / 2)
    out = ct_transition(np.array([0.0, 2.0, 0.0, 0.0, math.pi / 2]), 1.0)
    np.testing.assert_allclose(out, [radius, 0.0, radius, 2.0, math.pi / 2], atol=1e-12)


def test_zero_turn_rate_is_the_ncv_model_and_batches():
    x = np.array([[1.0, 2.0, 3.0, -4.0, 0.0], [0.0, 1.0, 0.0, 1.0, 0.0]])
    np.testing.assert_allclose(
        ct_transition(x, 0.3)[:, :4], x[:, :4] @ transition_matrix(0.3).T, atol=1e-15
    )
    np.testing.assert_allclose(ct_jacobian(x, 0.3)[0, :4, :4], transition_matrix(0.3), atol=1e-12)
    f5 = ncv5_transition_matrix(0.3)
    np.testing.assert_array_equal(f5[:4, :4], transition_matrix(0.3))
    assert f5[4, 4] == 0.0
    assert ct_process_noise(0.5, 1.0, 0.2)[4, 4] == pytest.approx(0.01)
    assert ncv5_process_noise(0.5, 1.0)[4, 4] > 0.0
