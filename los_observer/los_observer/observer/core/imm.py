"""Motion models and the interacting multiple model (IMM) estimator (Blom & Bar-Shalom 1988)
over leading axes (runs, sensors), for the local filters and the centralised one.

A ``ModelSet`` holds r motion models of one state dimension d and their Markov switching;
with one model (the paper's NCV model (29), d = 4) the IMM is exactly that model's EKF: no
mixing, probability 1, and the same operations in the same order. With the NCV and the
coordinated-turn model (d = 5, ``ct``) it follows manoeuvring targets.

One IMM cycle: mixing (``mix``), each model's prediction and measurement update (the EKF of
``ekf``), the mode probabilities from the models' likelihoods (``mode_posterior``) and the
moment-matched combination (``combine``) that the fusion and the law use.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from los_observer.observer.core.ct import (
    CT_DIM,
    OMEGA,
    ct_jacobian,
    ct_process_noise,
    ct_transition,
    ncv5_process_noise,
    ncv5_transition_matrix,
)
from los_observer.observer.core.linalg import frozen
from los_observer.observer.core.ncv import process_noise, transition_matrix
from los_observer.observer.core.predictor import apply_n_step, n_step_matrices

Array = NDArray[np.float64]
#: Time steps whose model matrices are kept (``ncv_matrices`` and the like): a fixed T_s has
#: one, a step time measured on a clock a few (t_k - t_{k-1} varies in its last bits).
MATRIX_CACHE = 256


@functools.lru_cache(maxsize=MATRIX_CACHE)
def ncv_matrices(dt: float, accel_std: float, dim: int = 4) -> tuple[Array, Array]:
    """F and Q of the NCV model (29) over dt, in 4 states or in 5 with omega' = 0: read-only
    and kept per (dt, q, d), since a fixed sample time asks for the same ones every step."""
    if dim == 4:
        return frozen(transition_matrix(dt)), frozen(process_noise(dt, accel_std))
    return frozen(ncv5_transition_matrix(dt)), frozen(ncv5_process_noise(dt, accel_std))


@functools.lru_cache(maxsize=MATRIX_CACHE)
def ncv_n_step_matrices(dt: float, accel_std: float, dim: int, n: int) -> tuple[Array, Array]:
    """F^n and the accumulated noise of the n-step predictor (40)-(41) on the NCV model,
    read-only and kept like ``ncv_matrices``."""
    f_n, accumulated = n_step_matrices(*ncv_matrices(dt, accel_std, dim), n)
    return frozen(f_n), frozen(accumulated)


@functools.lru_cache(maxsize=MATRIX_CACHE)
def _ct_process_noise(dt: float, accel_std: float, turn_rate_std: float) -> Array:
    return frozen(ct_process_noise(dt, accel_std, turn_rate_std))


@functools.lru_cache(maxsize=MATRIX_CACHE)
def _markov(sojourn: tuple[float, ...], r: int, dt: float) -> Array:
    if r == 1:
        return frozen(np.ones((1, 1)))
    stay = np.exp(-dt / np.asarray(sojourn, dtype=float))
    pi = np.repeat(((1.0 - stay) / (r - 1))[:, None], r, axis=1)
    np.fill_diagonal(pi, stay)
    return frozen(pi)


#: The commanded model's transition: position kept (the known displacement is added),
#: velocity replaced by the commanded one.
_COMMANDED_TRANSITION = frozen(np.diag([1.0, 0.0, 1.0, 0.0]))


@dataclass(frozen=True)
class NcvModel:
    """The NCV model (29) in 4 states, or in 5 with omega' = 0 (to mix with the CT model)."""

    accel_std: float
    dim: int = 4

    def matrices(self, dt: float) -> tuple[Array, Array]:
        """F and Q over dt (read-only, ``ncv_matrices``)."""
        return ncv_matrices(dt, self.accel_std, self.dim)

    def predict(self, x: Array, p: Array, dt: float) -> tuple[Array, Array, Array, Array]:
        """(x, P, F, Q) of the time update (30)-(31)."""
        f, q = self.matrices(dt)
        return x @ f.T, f @ p @ f.T + q, f, q


@dataclass(frozen=True)
class CtModel:
    """The coordinated-turn model (``ct``), d = 5: an EKF time update on its Jacobian."""

    accel_std: float
    turn_rate_std: float
    dim: int = CT_DIM

    def predict(self, x: Array, p: Array, dt: float) -> tuple[Array, Array, Array, Array]:
        f = ct_jacobian(x, dt)
        q = _ct_process_noise(dt, self.accel_std, self.turn_rate_std)
        return ct_transition(x, dt), f @ p @ np.swapaxes(f, -1, -2) + q, f, q


@dataclass(frozen=True)
class KnownMotion:
    """What the observer knows of the robot's motion over a step: the displacement (M, 2) under
    the commands it sent and the velocity (M, 2) in force at the step's end (0 before the
    first command takes effect)."""

    displacement: Array
    velocity: Array


@dataclass(frozen=True)
class CommandedModel:
    """The robot's kinematics (27) under the commands sent, a known input (42): position +=
    the commanded displacement, velocity = the commanded one; the white acceleration q of
    (29) stands for what the robot does other than commanded (slip, a late command)."""

    accel_std: float
    dim: int = 4

    def predict(
        self, x: Array, p: Array, dt: float, known: KnownMotion | None = None
    ) -> tuple[Array, Array, Array, Array]:
        if known is None:
            return NcvModel(self.accel_std).predict(x, p, dt)
        a = _COMMANDED_TRANSITION
        q = ncv_matrices(dt, self.accel_std)[1]
        out = x @ a.T
        displacement = known.displacement.reshape(
            known.displacement.shape[:1] + (1,) * (x.ndim - 2) + (2,)
        )
        velocity = known.velocity.reshape(displacement.shape)
        out[..., 0] += displacement[..., 0]
        out[..., 2] += displacement[..., 1]
        out[..., 1], out[..., 3] = velocity[..., 0], velocity[..., 1]
        return out, a @ p @ a.T + q, a, q


@dataclass(frozen=True)
class ModelSet:
    """r motion models of one state dimension, each held for ``sojourn[j]`` seconds on average
    (Markov switching, spread evenly over the other models), starting with ``initial``."""

    models: tuple
    sojourn: tuple[float, ...] = (math.inf,)
    initial: tuple[float, ...] = (1.0,)
    initial_turn_rate_std: float = 0.1  # [rad/s] the turn-rate prior of a new track (d = 5)

    @property
    def r(self) -> int:
        return len(self.models)

    @property
    def dim(self) -> int:
        return self.models[0].dim

    def markov(self, dt: float) -> Array:
        """pi (r, r): pi[i, j] = P(model j at k | model i at k - 1) over dt seconds (read-only)."""
        return _markov(tuple(self.sojourn), self.r, dt)

    def embed_start(self, state: Array, cov: Array) -> tuple[Array, Array]:
        """A one-point start (..., 4) in the set's d states (omega 0 +- initial_turn_rate_std)."""
        if self.dim == 4:
            return state, cov
        x = np.zeros(state.shape[:-1] + (self.dim,))
        p = np.zeros(cov.shape[:-2] + (self.dim, self.dim))
        x[..., :4], p[..., :4, :4] = state, cov
        p[..., OMEGA, OMEGA] = self.initial_turn_rate_std**2
        return x, p

    def predict(
        self, x: Array, p: Array, dt: float, known: KnownMotion | None = None
    ) -> tuple[Array, Array, Array, Array]:
        """Each model's time update of its mixed estimate: x (M, ..., r, d) -> (x, P, F, Q), F
        and Q (..., r, d, d); ``known`` is the known input of a ``CommandedModel``."""
        out = [
            model.predict(x[..., j, :], p[..., j, :, :], dt, known)
            if isinstance(model, CommandedModel)
            else model.predict(x[..., j, :], p[..., j, :, :], dt)
            for j, model in enumerate(self.models)
        ]
        lead, d = x.shape[:-2], x.shape[-1]
        xs, ps = np.empty(lead + (self.r, d)), np.empty(lead + (self.r, d, d))
        fs, qs = np.empty(ps.shape), np.empty(ps.shape)
        for j, (xj, pj, fj, qj) in enumerate(out):  # stacked on axis r (F, Q broadcast)
            xs[..., j, :], ps[..., j, :, :], fs[..., j, :, :], qs[..., j, :, :] = xj, pj, fj, qj
        return xs, ps, fs, qs

    def predict_n(self, x: Array, p: Array, mu: Array, dt: float, n: int) -> tuple[Array, Array]:
        """The n-step prediction (40)-(41) of combined estimates (..., d) through the set:
        each model from the same start, combined with the mode probabilities mu pi^n."""
        if self.r == 1 and isinstance(self.models[0], NcvModel):
            model = self.models[0]
            return apply_n_step(x, p, *ncv_n_step_matrices(dt, model.accel_std, model.dim, n))
        xs = np.repeat(x[..., None, :], self.r, axis=-2)
        ps = np.repeat(p[..., None, :, :], self.r, axis=-3)
        for _ in range(n):
            xs, ps, _, _ = self.predict(xs, ps, dt)
        weights = mu @ np.linalg.matrix_power(self.markov(dt), n)
        return combine(weights, xs, ps)


def mix(mu: Array, pi: Array, x: Array, p: Array) -> tuple[Array, Array, Array]:
    """IMM mixing: (c, x0, P0) with c_j = sum_i pi_ij mu_i the predicted mode probabilities and
    each model's mixed initial condition x0_j = sum_i mu_i|j x_i, P0_j = sum_i mu_i|j (P_i +
    (x_i - x0_j)(x_i - x0_j)^T). One model is returned as it is."""
    if mu.shape[-1] == 1:
        return mu, x, p
    c = mu @ pi
    weights = mu[..., :, None] * pi / c[..., None, :]  # (..., i, j)
    x0 = np.einsum("...ij,...id->...jd", weights, x)
    spread = x[..., :, None, :] - x0[..., None, :, :]  # (..., i, j, d)
    p0 = np.einsum("...ij,...iab->...jab", weights, p) + np.einsum(
        "...ij,...ija,...ijb->...jab", weights, spread, spread
    )
    return c, x0, p0


def combine(mu: Array, x: Array, p: Array) -> tuple[Array, Array]:
    """The moment-matched combination x = sum_j mu_j x_j, P = sum_j mu_j (P_j + (x_j - x)(x_j -
    x)^T) of (..., r, d) model estimates; one model is returned as it is."""
    if x.shape[-2] == 1:
        return x[..., 0, :], p[..., 0, :, :]
    mean = np.einsum("...j,...jd->...d", mu, x)
    spread = x - mean[..., None, :]
    cov = np.einsum("...j,...jab->...ab", mu, p) + np.einsum(
        "...j,...ja,...jb->...ab", mu, spread, spread
    )
    return mean, cov


def gaussian_log_likelihood(nis: Array, s: Array) -> Array:
    """log N(y; 0, S) from y^T S^-1 y (...,) and S (..., m, m)."""
    _, logdet = np.linalg.slogdet(s)
    return -0.5 * (nis + logdet + s.shape[-1] * math.log(2.0 * math.pi))


def mode_posterior(c: Array, log_likelihood: Array) -> Array:
    """mu_j = c_j L_j / sum_k c_k L_k (..., r), computed in logs; one model stays at 1."""
    if c.shape[-1] == 1:
        return c
    log_mu = np.log(np.maximum(c, 1e-300)) + log_likelihood
    log_mu -= log_mu.max(axis=-1, keepdims=True)
    mu = np.exp(log_mu)
    return mu / mu.sum(axis=-1, keepdims=True)


def effective(weights: Array, matrices: Array) -> Array:
    """sum_j w_j M_j (..., d, d) of per-model matrices (..., r, d, d); one model as it is."""
    if matrices.shape[-3] == 1:
        return matrices[..., 0, :, :]
    return np.einsum("...j,...jab->...ab", weights, matrices)


def target_models(config) -> ModelSet:
    """The target's model set of an ``ObserverConfig``: the paper's NCV model, or the IMM of
    NCV and coordinated turn (both with the target's white acceleration)."""
    e = config.estimation
    if e.target_model == "ncv":
        return ModelSet((NcvModel(config.target_accel_std),))
    sojourn = float(e.mode_sojourn)
    accel = config.target_accel_std if e.imm_accel_std is None else e.imm_accel_std
    return ModelSet(
        (NcvModel(accel, CT_DIM), CtModel(accel, e.turn_rate_std)),
        (sojourn, sojourn),
        (0.5, 0.5),
        e.initial_turn_rate_std,
    )


def robot_models(config) -> ModelSet:
    """The robot's model set: NCV, or its kinematics under the commands sent."""
    if config.estimation.robot_model == "ncv":
        return ModelSet((NcvModel(config.robot_accel_std),))
    return ModelSet((CommandedModel(config.estimation.commanded_accel_std),))
