"""The local filters' step: the time update of every started filter (IMM mixing, each
model's prediction), the measurement update of those whose sensor reported and is in (each
model's EKF (30)-(33), the chi-square gate on the combined prediction, the mode
probabilities from the models' likelihoods), and the cross-covariance (34) of every started
pair.

Cross-covariance under model mixing (an approximation, stated): each filter's step is taken
as one linear step with the mode-weighted transition F_i = sum_j c_j F_j (predicted mode
probabilities) and update factor L_i = sum_j mu_j (I - K_j H_j) (posterior ones), and the
process noise shared by two filters as the mean of their mode-weighted Q. With one model this
is (34) exactly.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from los_observer.observer.core import ekf, imm, linalg, noise_scale
from los_observer.observer.core.filter_bank import FilterBank, ModeStates, Selection, TimeUpdate
from los_observer.observer.core.fusion import propagate_cross_covariance
from los_observer.observer.core.imm import KnownMotion, ModelSet
from los_observer.observer.core.sensor_set import SensorSet

Array = NDArray[np.float64]


def time_update(
    bank: FilterBank, selection: Selection, models: ModelSet, dt: float, known: KnownMotion | None
) -> TimeUpdate:
    """The prediction over dt of the filters ``selection.active`` (the bank unchanged), with
    the bank's scale of Q when it estimates it."""
    on = selection.on
    c, x0, p0 = imm.mix(bank.mu[:, on], models.markov(dt), bank.x[:, on], bank.p[:, on])
    x, p, f, q = models.predict(x0, p0, dt, known)
    if bank.adaptive:
        p, q = noise_scale.scaled(p, q, bank.noise_scale)
    # before bank.mu changes (c may view it)
    return TimeUpdate(ModeStates(x, p, c), imm.effective(c, f), imm.effective(c, q))


def measurement_update(
    bank: FilterBank,
    sensors: SensorSet,
    models: ModelSet,
    gate: float,
    selection: Selection,
    z: Array,
    predicted: ModeStates,
    usable: NDArray[np.bool_],
    linearised: ekf.Linearisation | None,
    converted: NDArray[np.bool_] | None = None,
) -> tuple[ModeStates, Array]:
    """The update of the filters ``selection.sensors`` that are ``usable`` (M, U) (in the
    fusion): each model's EKF (at ``linearised``, each model's h, H and residual, when given),
    the gate on the combined prediction (its distance in ``bank.nis``; rejections counted in
    ``bank.local_gated``), the mode probabilities from the models' likelihoods; each model's
    detection converted to a position where ``converted`` (M, U). ``predicted``:
    the filters ``selection.active``; returns them updated and the factors I - K H (the
    posterior arrays themselves when every filter was updated in every run)."""
    x, p, c = predicted.x, predicted.p, predicted.mu
    up, at = selection.up, selection.at
    xu, pu, cu = x[:, up], p[:, up], c[:, up]
    positions, noise = sensors.positions[at][:, None, None, :], sensors.noise[at][:, None]
    near = None if converted is None else converted[:, :, None, None]
    out = ekf.update_full(xu, pu, z[:, at][:, :, None, :], positions, noise, linearised, near)
    accept = usable
    if gate > 0.0:
        passed = bank.nis[:, at] <= gate
        bank.local_gated += np.sum(usable & ~passed, axis=1)
        accept = passed & usable
    mu_post = (
        cu
        if models.r == 1
        else imm.mode_posterior(
            cu,
            imm.gaussian_log_likelihood(ekf.normalised_innovation(out.residual, out.s), out.s),
        )
    )
    if isinstance(up, slice) and accept.all():
        return ModeStates(out.x, out.p, mu_post), imm.effective(mu_post, out.factor)
    x, p, c = x.copy(), p.copy(), c.copy()
    factors = linalg.repeated(linalg.identity(x.shape[-1]), x.shape[:-2])
    x[:, up] = _where(accept, out.x, xu)
    p[:, up] = _where(accept, out.p, pu)
    c[:, up] = _where(accept, mu_post, cu)
    factors[:, up] = _where(accept, imm.effective(mu_post, out.factor), factors[:, up])
    return ModeStates(x, p, c), factors


def store(bank: FilterBank, selection: Selection, states: ModeStates, factors: Array) -> None:
    """Write the step's local estimates and factors of the filters ``selection.active``."""
    on = selection.on
    bank.x[:, on], bank.p[:, on], bank.mu[:, on] = states.x, states.p, states.mu
    bank.factors[:, on] = factors


def propagate_cross(
    bank: FilterBank, selection: Selection, step: TimeUpdate, single_model: bool
) -> None:
    """(34) for every started pair, with each filter's mode-weighted F_i, Q_i and L_i (the
    bank's ``factors`` of this step): ``fusion.propagate_cross_covariance``."""
    active, f, q = selection.active, step.f, step.q
    factors = bank.factors[:, selection.on]
    cross = bank.cross
    for a, i in enumerate(active):
        for b in range(a + 1, len(active)):
            j = active[b]
            shared_q = q[:, a] if single_model else 0.5 * (q[:, a] + q[:, b])
            cross[:, i, j] = propagate_cross_covariance(
                cross[:, i, j], f[:, a], f[:, b], shared_q, factors[:, a], factors[:, b]
            )
            cross[:, j, i] = cross[:, i, j].mT


def _where(keep: NDArray[np.bool_], new: Array, old: Array) -> Array:
    """``new`` where ``keep`` (its leading axes), else ``old``; ``new`` itself when all kept."""
    if keep.all():
        return new
    return np.where(keep.reshape(keep.shape + (1,) * (new.ndim - keep.ndim)), new, old)
