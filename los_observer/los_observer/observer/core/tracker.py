"""Tracking one object (target or robot) with N sensors, for M runs at once (the node runs
one): N local filters, the cross-covariance of every pair (34), the fusion (the paper's
scalar rule (35)-(37) or another of ``fusion.FUSION_RULES``) and, as the reference, a
centralised filter over the stacked measurements.

Each filter is an IMM over the tracker's ``ModelSet`` (``imm``): with the paper's one NCV
model it is the EKF (30)-(33) itself. Time enters as an argument of ``step``; a step runs
the time update of every started filter, the measurement update of each sensor that
reported (a measurement that fails the chi-square gate leaves its filter as predicted), and
the fusion. Which sensors reported is the same in every run; the measurements differ.

With a health monitor (``health.HealthSettings``, on when its window is > 0) each reporting
sensor's normalised innovations, against its own filter and against the fused prediction of
the other sensors in (``reference_nis``), decide per run which sensors are in
(``in_fusion``): a sensor left out is not updated (its filter predicts, so its measurements
cannot pull it) and not fused, until it is consistent again. Runs may differ in who is in;
the fusion groups the runs by that pattern.

The filters' state is one ``FilterBank`` (``filters``); the phases are their own modules:
``local_update`` (time and measurement updates, (34)), ``sensor_check`` (the innovations and
the health monitor's verdict), ``filter_start`` (starts and restarts), ``bank_fusion``.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from los_interfaces_py.measurement import STATE_DIM
from los_interfaces_py.scenario import EstimationSpec, row
from los_observer.observer.core import (
    linalg,
    local_update,
    noise_scale,
    sensor_check,
    track_loss,
)
from los_observer.observer.core.bank_fusion import fuse_filters, fused_modes
from los_observer.observer.core.centralised import CentralisedEKF
from los_observer.observer.core.config import SensorModel
from los_observer.observer.core.filter_bank import FilterBank, Selection
from los_observer.observer.core.filter_start import restart_filter, start_filters
from los_observer.observer.core.health import HealthMonitor, HealthSettings
from los_observer.observer.core.imm import KnownMotion, ModelSet, NcvModel
from los_observer.observer.core.sensor_set import SensorSet
from los_observer.observer.core.track_step import TrackStep

Array = NDArray[np.float64]


class FusionTracker:
    """N local filters + cross-covariances + fusion for one tracked object, over M runs."""

    def __init__(
        self,
        sensors: Sequence[SensorModel],
        accel_std: float,
        initial_velocity_std: float,
        with_centralised: bool = True,
        innovation_gate: float = 0.0,
        runs: int = 1,
        fusion_rule: str = "scalar",
        models: ModelSet | None = None,
        health: HealthSettings | None = None,
        track_reset_after: int = 0,
        noise_window: int = 0,
        noise_max_scale: float = row(EstimationSpec, "noise_max_scale").default,
        converted_within: float = 0.0,
    ) -> None:
        if not sensors:
            raise ValueError("a tracker needs at least one sensor")
        self.sensors = list(sensors)
        n = len(self.sensors)
        self.models = models if models is not None else ModelSet((NcvModel(float(accel_std)),))
        self.sensor_set = SensorSet.of(self.sensors)
        self.accel_std, self.initial_velocity_std = float(accel_std), float(initial_velocity_std)
        self.gate, self.fusion_rule = float(innovation_gate), fusion_rule
        self.reset_after = int(track_reset_after)  # ``track_loss``; 0: never
        self.filters = FilterBank.empty(runs, n, self.models.r, self.models.dim, noise_window)
        self.noise_max_scale = float(noise_max_scale)  # ``noise_scale``
        self.converted_within = float(converted_within)  # ``converted.near``; 0: never
        self.health = (
            HealthMonitor(n, runs, health) if health is not None and health.enabled else None
        )
        self.centralised = (
            CentralisedEKF(
                self.sensor_set.positions,
                self.sensor_set.sigmas,
                accel_std,
                runs,
                innovation_gate,
                self.models,
                self.reset_after,
                self.converted_within,
            )
            if with_centralised
            else None
        )
        self.last_time: float | None = None
        self._everyone = linalg.frozen(np.ones((runs, n), dtype=bool))  # ``in_fusion``

    @property
    def n_sensors(self) -> int:
        return len(self.sensors)

    @property
    def initialised(self) -> bool:
        return bool(self.filters.started.any())

    @property
    def gated(self) -> NDArray[np.int64]:
        """Measurements the local filters rejected at the chi-square gate so far, per run."""
        return self.filters.local_gated

    @property
    def fusion_failures(self) -> NDArray[np.int64]:
        """Steps whose fusion failed (the best local estimate was used), per run."""
        return self.filters.fusion_failures

    @property
    def in_fusion(self) -> NDArray[np.bool_]:
        """(M, N): the sensors each run fuses (all without a health monitor: then one read-only
        array, kept while the runs stay)."""
        if self.health is None:
            if self._everyone.shape != self.filters.nis.shape:
                self._everyone = linalg.frozen(np.ones(self.filters.nis.shape, dtype=bool))
            return self._everyone
        return self.health.healthy

    def step(
        self, t: float, z: Array, reported: NDArray[np.bool_], known: KnownMotion | None = None
    ) -> TrackStep | None:
        """Advance to time t [s] with detections z (M, N, 2) [range, bearing] (rows of sensors
        that did not report are ignored) and, for a model set with a known input, what is known
        of the motion since the last step. Returns None until a first measurement has started
        the track."""
        reported = np.asarray(reported, dtype=bool)
        if self.last_time is not None:
            dt = float(t) - self.last_time
            if dt < 0.0:
                raise ValueError(f"tracker time went backwards: {self.last_time} -> {t}")
            self._local_updates(float(t), dt, z, reported, known)
        start_filters(
            self.filters, self.sensor_set, self.models, self.initial_velocity_std, z, reported
        )
        self._centralised_step(t, z, reported, known)
        if not self.initialised:
            return None
        self.last_time = float(t)
        return self._estimate(float(t), reported)

    def _local_updates(
        self, t: float, dt: float, z: Array, reported: NDArray[np.bool_], known: KnownMotion | None
    ) -> None:
        """Time update of every started filter, the check of the sensors that reported
        (``sensor_check``), measurement update of each that reported and is in, and the
        cross-covariances (34) of every started pair; filters taken back start again."""
        bank, models = self.filters, self.models
        if bank.adaptive:
            bank.noise_scale = noise_scale.estimate(bank, self.noise_max_scale)
        selection = Selection.of(bank.started, reported)
        predicted = local_update.time_update(bank, selection, models, dt, known)
        states, factors = predicted.states, linalg.identity(models.dim)  # I - K H: not updated
        bank.nis[:, selection.on] = np.nan
        bank.reference_nis[:, selection.on] = np.nan
        verdict = None  # without a monitor
        if len(selection.updated):
            q = predicted.q[:, selection.up] if bank.adaptive else None
            own, near, share = sensor_check.own_innovations(
                bank, self.sensor_set, selection, z, states, q, self.converted_within
            )
            usable = np.ones((bank.runs, len(selection.updated)), dtype=bool)
            if self.health is not None:
                verdict = sensor_check.monitor_verdict(
                    bank, self.health, self.sensor_set, models, selection, z, t, dt, known
                )
                usable = verdict.in_fusion & ~verdict.taken_back
            if share is not None:
                noise_scale.record(bank, bank.nis[:, selection.at], share, usable)
            # one model: the combined prediction is the model's, linearised once for both
            at_model = own.with_models_axis() if models.r == 1 else None
            states, factors = local_update.measurement_update(
                bank,
                self.sensor_set,
                models,
                self.gate,
                selection,
                z,
                states,
                usable,
                at_model,
                near,
            )
        local_update.store(bank, selection, states, factors)
        local_update.propagate_cross(bank, selection, predicted, models.r == 1)
        if len(selection.updated) and self.gate > 0.0:
            self._start_lost_again(selection, z, usable)
        if verdict is not None:
            self._restart(selection, z, verdict.taken_back)

    def _start_lost_again(self, selection: Selection, z: Array, usable: NDArray[np.bool_]) -> None:
        """``track_loss``: the filters ``selection.sensors`` whose gate rejected their sensor's
        measurement reset_after reports in a row start again from this one."""
        bank, at = self.filters, selection.at
        nis = bank.nis[:, at]
        judged = usable & np.isfinite(nis)
        bank.misses[:, at], lost = track_loss.rows_of_misses(
            bank.misses[:, at], judged, judged & (nis > self.gate), self.reset_after
        )
        self._restart(selection, z, lost)
        bank.resets[:, selection.sensors] += lost

    def _restart(self, selection: Selection, z: Array, runs: NDArray[np.bool_]) -> None:
        """Start the filters ``selection.sensors`` again from this measurement in ``runs``
        (M, U) (``filter_start.restart_filter``)."""
        for u in np.flatnonzero(runs.any(axis=0)):
            restart_filter(
                self.filters,
                self.sensor_set,
                self.models,
                self.initial_velocity_std,
                int(selection.sensors[u]),
                z,
                runs[:, u],
            )

    @property
    def track_resets(self) -> NDArray[np.int64]:
        """(M, N + 1): how often each local filter and (last) the centralised reference lost
        the track and started again (``track_loss``), per run."""
        central = (
            self.centralised.resets
            if self.centralised is not None
            else np.zeros(self.filters.runs, dtype=np.int64)
        )
        return np.concatenate([self.filters.resets, central[:, None]], axis=1)

    def _centralised_step(
        self, t: float, z: Array, reported: NDArray[np.bool_], known: KnownMotion | None
    ) -> None:
        central = self.centralised
        if central is None:
            return
        if not central.initialised and reported.any():
            central.start(z, reported, self.initial_velocity_std)
        elif central.initialised and self.last_time is not None:
            scale = self.filters.noise_scale if self.filters.adaptive else None
            central.predict(float(t) - self.last_time, known, scale)
            central.update(z, reported, None if self.health is None else self.health.healthy)

    def _estimate(self, t: float, reported: NDArray[np.bool_]) -> TrackStep:
        bank = self.filters
        started = bank.started
        active = started.nonzero()[0]
        on = linalg.whole(active, self.n_sensors)
        states, covariances = bank.combined()
        fused = fuse_filters(
            bank.cross, active, states, covariances, self.in_fusion[:, on], self.fusion_rule
        )
        bank.fusion_failures += fused.failed
        mode = fused_modes(fused.weights[:, on], bank.mu[:, on])
        if started.all():  # nothing to mask: copies, the filters' own arrays go on
            states, covariances = states.copy(), covariances.copy()
        else:
            states = np.where(started[None, :, None], states, np.nan)
            covariances = np.where(started[None, :, None, None], covariances, np.nan)
        central = (
            self.centralised
            if self.centralised is not None and self.centralised.initialised
            else None
        )
        central_state = None if central is None else central.combined()
        return TrackStep(
            t=t,
            fused_state=fused.state[:, :STATE_DIM],
            fused_covariance=fused.covariance[:, :STATE_DIM, :STATE_DIM],
            weights=fused.weights,
            fallback=fused.failed,
            local_states=states[..., :STATE_DIM],
            local_covariances=covariances[..., :STATE_DIM, :STATE_DIM],
            reported=reported,
            centralised_state=None if central_state is None else central_state[0][:, :STATE_DIM],
            centralised_covariance=(
                None if central_state is None else central_state[1][:, :STATE_DIM, :STATE_DIM]
            ),
            full_state=fused.state,
            full_covariance=fused.covariance,
            mode_probabilities=mode,
            in_fusion=self.in_fusion.copy(),
        )

    def keep(self, mask: NDArray[np.bool_]) -> None:
        """Drop the runs where ``mask`` is False."""
        self.filters.keep(mask)
        if self.health is not None:
            self.health.keep(mask)
        if self.centralised is not None:
            self.centralised.keep(mask)


def measurement_arrays(
    measurements: Mapping[int, ArrayLike], n_sensors: int
) -> tuple[Array, NDArray[np.bool_]]:
    """{sensor index: [range, bearing]} of one run as (z (1, N, 2), reported (N,))."""
    z = np.zeros((1, n_sensors, 2))
    reported = np.zeros(n_sensors, dtype=bool)
    for i, value in measurements.items():
        if not 0 <= int(i) < n_sensors:
            raise ValueError(f"measurement from unknown sensor index {i} (have {n_sensors})")
        z[0, int(i)] = np.asarray(value, dtype=float).reshape(-1)[:2]
        reported[int(i)] = True
    return z, reported
