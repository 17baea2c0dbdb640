"""The check of each reporting sensor before its filter's update: its normalised innovation
against its own prediction (``FilterBank.nis``, which the gate uses too) and, with a health
monitor (``health``), against the fused prediction of the other sensors in
(``FilterBank.reference_nis``), and the monitor's verdict: which sensors are in, which were
taken back at this step."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from los_interfaces_py.measurement import (
    X,
    Y,
    polar_to_cartesian_covariance,
    position_from_range_bearing,
)
from los_observer.observer.core import converted, ekf, imm, noise_scale
from los_observer.observer.core.bank_fusion import fuse_filters, fused_modes
from los_observer.observer.core.filter_bank import FilterBank, ModeStates, Selection
from los_observer.observer.core.health import HealthMonitor
from los_observer.observer.core.imm import KnownMotion, ModelSet
from los_observer.observer.core.sensor_set import SensorSet

Array = NDArray[np.float64]

#: The health reference's fusion of the other sensors: covariance intersection, consistent
#: whatever their cross-covariance (the approximate one under IMM mixing is too small, and a
#: reference more confident than its errors leaves healthy sensors out).
REFERENCE_RULE = "intersection"
#: ... and it judges a sensor in only where tr P_ref <= this times tr R (the detection's
#: covariance in x, y).
REFERENCE_PRECISION = 0.1


@dataclass(frozen=True)
class Verdict:
    """Of the filters ``selection.sensors`` (M, U): which are in, which were taken back at
    this step (their filters, not updated while out, start again from this measurement)."""

    in_fusion: NDArray[np.bool_]
    taken_back: NDArray[np.bool_]


def own_innovations(
    bank: FilterBank,
    sensors: SensorSet,
    selection: Selection,
    z: Array,
    predicted: ModeStates,
    q: Array | None = None,
    converted_within: float = 0.0,
) -> tuple[ekf.Linearisation, NDArray[np.bool_], Array | None]:
    """``bank.nis`` of the reporting sensors against their own combined predictions; the
    linearisation there (``ekf.Linearisation``), where each detection is taken converted to a
    position (``converted.near`` at ``converted_within``; (M, U)) and, given the filters'
    process noise ``q`` (M, U, d, d), its share of each innovation
    (``noise_scale.process_share``)."""
    up, at = selection.up, selection.at
    mean, cov = imm.combine(predicted.mu[:, up], predicted.x[:, up], predicted.p[:, up])
    near = converted.near(z[:, at], sensors.sigmas[at, 0], cov, converted_within)
    own = ekf.linearise(mean, z[:, at], sensors.positions[at], sensors.noise[at], near)
    s = ekf.innovation_covariance(own, cov)
    bank.nis[:, at] = ekf.normalised_innovation(own.residual, s)
    return own, near, None if q is None else noise_scale.process_share(own.jac, s, q)


def monitor_verdict(
    bank: FilterBank,
    health: HealthMonitor,
    sensors: SensorSet,
    models: ModelSet,
    selection: Selection,
    z: Array,
    t: float,
    dt: float,
    known: KnownMotion | None,
) -> Verdict:
    """Each reporting sensor's ``reference_nis`` against the fusion of the last step's
    estimates of the other sensors in, predicted over dt; the monitor's verdict on them and
    ``bank.nis`` (the bank's estimates are still the last step's)."""
    active, sensor_ids = selection.active, selection.sensors
    was_in = health.healthy[:, sensor_ids].copy()
    posterior = bank.combined()  # of the last step: the updates of this one come after
    size = np.zeros(bank.nis.shape, dtype=np.int64)
    for a in selection.updated:
        others = health.healthy[:, active] & (np.arange(len(active)) != a)[None, :]
        size[:, active[a]] = np.sum(others, axis=1)
        reference = _predict_fused(bank, models, active, others, posterior, dt, known)
        _reference_nis(bank, health, sensors, active[a], z, reference)
    reporting = np.isin(np.arange(bank.n), sensor_ids)
    health.observe(t, reporting, bank.nis, bank.reference_nis, size, bank.started)
    now_in = health.healthy[:, sensor_ids]
    return Verdict(now_in, now_in & ~was_in)


def _predict_fused(
    bank: FilterBank,
    models: ModelSet,
    active: NDArray[np.intp],
    chosen: NDArray[np.bool_],
    posterior: tuple[Array, Array],
    dt: float,
    known: KnownMotion | None,
) -> tuple[Array, Array]:
    """The fusion of the last step's estimates ``posterior`` of the filters ``active`` where
    ``chosen`` (M, A), predicted over dt through the model set: (state (M, d), covariance
    (M, d, d)), NaN for runs that chose none."""
    fused = fuse_filters(bank.cross, active, posterior[0], posterior[1], chosen, REFERENCE_RULE)
    state, cov = fused.state, fused.covariance
    mode = fused_modes(fused.weights[:, active], bank.mu[:, active])
    r = models.r
    xs, ps, _, qs = models.predict(
        np.repeat(state[:, None], r, axis=1), np.repeat(cov[:, None], r, axis=1), dt, known
    )
    if bank.adaptive:
        ps, _ = noise_scale.scaled(ps, qs, bank.noise_scale)
    return imm.combine(mode @ models.markov(dt), xs, ps)


def _reference_nis(
    bank: FilterBank,
    health: HealthMonitor,
    sensors: SensorSet,
    i: int,
    z: Array,
    reference: tuple[Array, Array],
) -> None:
    """``reference_nis`` of sensor i: its measurement against the reference (M, d), in
    position: the detection converted to x, y with its own covariance (accurate where the
    sensor's noise is small against its range) against the reference's position and
    covariance (chi2, 2 dof). Linearised in range and bearing at the reference instead, the
    test fails a precise sensor near the object whenever the reference is uncertain against
    that range (a radar 14 m from the robot, a reference good to 5 m)."""
    state, cov = reference
    known = np.all(np.isfinite(state[:, [X, Y]]), axis=1)
    position = position_from_range_bearing(z[:, i], sensors.positions[i])
    own = polar_to_cartesian_covariance(z[:, i], *sensors.sigmas[i])
    reference_cov = cov[:, [X, Y]][:, :, [X, Y]]
    d = np.where(known[:, None], position - state[:, [X, Y]], 0.0)
    solved = np.linalg.solve(
        np.where(known[:, None, None], own + reference_cov, np.eye(2)), d[..., None]
    )
    # A sensor in is judged only by a reference much more precise than its detection
    # (REFERENCE_PRECISION): the reference's own error varies slowly, so where it is a fair
    # part of the innovation it fills the whole window alike, and the window's mean is no
    # longer chi2(2W)/W.
    with np.errstate(invalid="ignore"):
        coarse = np.trace(reference_cov, axis1=1, axis2=2) > REFERENCE_PRECISION * np.trace(
            own, axis1=1, axis2=2
        )
    judged = known & ~(coarse & health.healthy[:, i])
    bank.reference_nis[:, i] = np.where(judged, np.einsum("ma,ma->m", d, solved[..., 0]), np.nan)
