"""The IMM of the core (observer.core.imm) against filterpy's IMMEstimator on a linear case,
the one-model set being the plain EKF, and the robot's commanded model."""

import numpy as np
import pytest
from filterpy.kalman import IMMEstimator, KalmanFilter

from los_observer.observer.core import imm
from los_observer.observer.core.imm import CommandedModel, KnownMotion, ModelSet, NcvModel
from los_observer.observer.core.ncv import process_noise, transition_matrix

H = np.array([[1.0, 0.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0]])  # linear position measurement
R = np.diag([0.5, 0.8])


def linear_update(x, p, z):
    """A linear Kalman update on (..., 4) states (what filterpy's KalmanFilter.update does)."""
    s = H @ p @ H.T + R
    gain = p @ H.T @ np.linalg.inv(s)
    y = z - x @ H.T
    i_kh = np.eye(4) - gain @ H
    return (
        x + (gain @ y[..., None])[..., 0],
        i_kh @ p @ np.swapaxes(i_kh, -1, -2) + gain @ R @ np.swapaxes(gain, -1, -2),
        y,
        s,
    )


def test_imm_equals_filterpys_imm_estimator_on_a_linear_case():
    dt, accels, switching = 0.5, (0.05, 2.0), np.array([[0.95, 0.05], [0.1, 0.9]])
    filters = []
    for q in accels:
        kf = KalmanFilter(dim_x=4, dim_z=2)
        kf.F, kf.Q, kf.H, kf.R = transition_matrix(dt), process_noise(dt, q), H, R
        kf.x, kf.P = np.array([[0.0], [1.0], [0.0], [0.5]]), np.eye(4) * 4.0
        filters.append(kf)
    reference = IMMEstimator(filters, np.array([0.6, 0.4]), switching)
    models = ModelSet(tuple(NcvModel(q) for q in accels), (1.0, 1.0), (0.6, 0.4))
    xs = np.tile([0.0, 1.0, 0.0, 0.5], (2, 1))[None]
    ps = np.tile(np.eye(4) * 4.0, (2, 1, 1))[None]
    mu = np.array([[0.6, 0.4]])
    rng = np.random.default_rng(4)
    agile = []
    for k in range(40):
        truth = np.array(
            [k * dt * 1.0 + (1.5 * (k * dt - 10) ** 2 if k * dt > 10 else 0.0), k * dt * 0.5]
        )
        z = truth + rng.standard_normal(2) * np.sqrt(np.diag(R))
        reference.predict()
        reference.update(z.reshape(2, 1))
        c, x0, p0 = imm.mix(mu, switching, xs, ps)
        xs, ps, _, _ = models.predict(x0, p0, dt)
        xs, ps, y, s = linear_update(xs, ps, z)
        nis = np.einsum("...i,...i->...", y, np.linalg.solve(s, y[..., None])[..., 0])
        mu = imm.mode_posterior(c, imm.gaussian_log_likelihood(nis, s))
        x, p = imm.combine(mu, xs, ps)
        np.testing.assert_allclose(mu[0], reference.mu, rtol=1e-9, atol=1e-12)
        np.testing.assert_allclose(x[0], reference.x.ravel(), rtol=1e-9, atol=1e-9)
        np.testing.assert_allclose(p[0], reference.P, rtol=1e-9, atol=1e-9)
        agile.append(mu[0, 1])
    assert (
        max(agile[:20]) < 0.5 < max(agile[20:])
    )  # the manoeuvre (after 10 s) made the agile model win


def test_one_model_is_the_plain_filter():
    models = ModelSet((NcvModel(0.3),))
    x, p = np.array([[[1.0, 2.0, 3.0, 4.0]]]), np.eye(4)[None, None] * 2.0
    c, x0, p0 = imm.mix(np.ones((1, 1)), models.markov(0.1), x, p)
    assert x0 is x and p0 is p and c.tolist() == [[1.0]]
    xp, pp, _, _ = models.predict(x0, p0, 0.1)
    f, q = transition_matrix(0.1), process_noise(0.1, 0.3)
    np.testing.assert_array_equal(xp[:, 0], x[:, 0] @ f.T)
    np.testing.assert_array_equal(pp[:, 0], f @ p[:, 0] @ f.T + q)
    mean, cov = imm.combine(c, xp, pp)
    np.testing.assert_array_equal(mean, xp[:, 0])


def test_markov_matrix_rows_sum_to_one_and_follow_the_sojourn_times():
    pi = ModelSet(
        (NcvModel(0.1, 5), NcvModel(0.2, 5), NcvModel(0.3, 5)), (10.0, 2.0, 5.0), (0.4, 0.3, 0.3)
    ).markov(0.5)
    np.testing.assert_allclose(pi.sum(axis=1), 1.0)
    np.testing.assert_allclose(np.diag(pi), np.exp(-0.5 / np.array([10.0, 2.0, 5.0])))


def test_commanded_model_moves_by_the_known_input():
    model = CommandedModel(0.2)
    x = np.array([[10.0, 5.0, -3.0, 5.0]])  # the filter's velocity is ignored
    known = KnownMotion(np.array([[1.5, -0.5]]), np.array([[3.0, -1.0]]))
    xp, pp, a, q = model.predict(x, np.eye(4)[None], 0.5, known)
    np.testing.assert_allclose(xp, [[11.5, 3.0, -3.5, -1.0]])
    np.testing.assert_allclose(pp[0], np.diag([1.0, 0.0, 1.0, 0.0]) + process_noise(0.5, 0.2))
    with pytest.raises(AssertionError):
        np.testing.assert_allclose(
            model.predict(x, np.eye(4)[None], 0.5)[0], xp
        )  # without it: NCV
