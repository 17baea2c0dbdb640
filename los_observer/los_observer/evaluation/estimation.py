"""Evaluation of batched Monte Carlo runs (``los_observer.simulation.batch.BatchResult``):
estimation accuracy against the posterior Cramer-Rao bound, filter consistency (NEES) and guidance.

**PCRB.** For linear dynamics with additive Gaussian noise, X(k+1) = F X(k) + G w(k), the
information matrix of the bound follows (Tichavsky et al. 1998)

    J(k+1) = (G Q G^T + F J(k)^-1 F^T)^-1 + sum_i H_i^T R_i^-1 H_i,

the sum over the sensors reporting at k+1. The expectation of H_i^T R_i^-1 H_i over the
trajectory is replaced by its value at the TRUE state (the bound conditioned on the path), and
R_i, Q and the prior are the filters' model (``ObserverConfig.from_scenario``: sensor noise
floored for noise-free sensors, the tracks' acceleration std). The true motion is not NCV, so
the bound is that of the filters' model, evaluated along the true path: it bounds the MSE
averaged over paths drawn from that model, not the error on one smooth path, and an
estimator's RMSE / sqrt(PCRB) can fall below 1 (measured on 6.3a, 20 runs: the target's
velocity RMSE is about half its bound, whose random acceleration the true path lacks).

**J(0).** Every filter starts at k = 0 from one detection, without a measurement update at
k = 0 (``ekf.one_point_start``). J(0) is the information of that start,
taken at the true position: the information-weighted combination of the reporting sensors'
one-point starts (what ``CentralisedEKF.start`` uses), position block
sum_i inv(polar_to_cartesian_covariance(z_i) + sigma_range_i^2 I), velocity block 1/v0^2 I.
The detections of k = 0 are therefore not added again. The start inflates the polar
covariance by sigma_range^2 I, so J(0) is below the raw measurement information, and the
velocity prior 0 +- v0 is not centred on the true velocity: early steps are a transient.

**NEES.** e^T P^-1 e of the full state (4 dof) and of the position (2 dof). Over M
independent runs the average NEES of a consistent filter is chi2(M dof)/M distributed; the
two-sided 95 % interval is ``nees_interval``. The average over runs and time steps uses the
same formula with M * K samples, which treats the steps as independent: they are not (the
errors are correlated in time), so that interval is too narrow and only indicative.

**skip_steps.** ``evaluate_estimation`` leaves out of the overall numbers (not of the time
series) the first ``skip_steps`` steps, the one-point start transient. The default 0 keeps
everything: how long the transient lasts depends on the scenario (v0 against the true speed,
the sensor rate), so the caller chooses.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any, overload

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.special import gammaincinv

from los_interfaces_py.measurement import (
    STATE_DIM,
    VX,
    VY,
    X,
    Y,
    range_bearing,
    range_bearing_jacobian,
)
from los_interfaces_py.scenario import Scenario
from los_observer.evaluation.summaries import (
    EstimationSummary,
    EstimatorSummary,
    GuidanceSummary,
    TrackSummary,
    finite,
    interval,
)
from los_observer.observer.core.config import ObserverConfig
from los_observer.observer.core.ekf import one_point_start
from los_observer.observer.core.ncv import process_noise, transition_matrix
from los_observer.simulation.batch import BatchResult

Array = NDArray[np.float64]
POSITION = [X, Y]
VELOCITY = [VX, VY]
STATE_DOF, POSITION_DOF = STATE_DIM, 2
TRACKS = ("target", "robot")


# --------------------------------------------------------------------------------------- PCRB


def _symmetric(a: Array) -> Array:
    return 0.5 * (a + np.swapaxes(a, -1, -2))


def pcrb_information_recursion(
    transition: ArrayLike,
    process_cov: ArrayLike,
    measurement_information: ArrayLike,
    initial_information: ArrayLike,
) -> Array:
    """J (..., K, 4, 4) of the PCRB recursion for linear dynamics with additive noise.

    ``measurement_information[..., k]`` is sum_i H_i^T R_i^-1 H_i of step k; J(0) =
    initial_information + measurement_information[..., 0], J(k+1) = (G Q G^T + F J(k)^-1
    F^T)^-1 + measurement_information[..., k+1]. ``process_cov`` = G Q G^T may be singular.
    Leading axes (runs) broadcast between ``measurement_information`` and the prior.
    """
    f = np.asarray(transition, dtype=float)
    gqg = np.asarray(process_cov, dtype=float)
    info = np.asarray(measurement_information, dtype=float)
    j0 = np.asarray(initial_information, dtype=float)
    batch = np.broadcast_shapes(info.shape[:-3], j0.shape[:-2])
    steps, dim = info.shape[-3], info.shape[-1]
    info = np.broadcast_to(info, batch + (steps, dim, dim))
    out = np.empty(batch + (steps, dim, dim))
    current = _symmetric(np.broadcast_to(j0, batch + (dim, dim)) + info[..., 0, :, :])
    out[..., 0, :, :] = current
    for k in range(1, steps):
        predicted = f @ np.linalg.inv(current) @ f.T + gqg
        current = _symmetric(np.linalg.inv(_symmetric(predicted)) + info[..., k, :, :])
        out[..., k, :, :] = current
    return out


def measurement_information(
    jacobians: Sequence[ArrayLike], noises: Sequence[ArrayLike], dim: int = STATE_DIM
) -> Array:
    """sum_i H_i^T R_i^-1 H_i (dim x dim); zero for no measurement."""
    total = np.zeros((dim, dim))
    for h, r in zip(jacobians, noises, strict=True):
        h = np.atleast_2d(np.asarray(h, dtype=float))
        total += h.T @ np.linalg.solve(np.atleast_2d(np.asarray(r, dtype=float)), h)
    return total


def pcrb_information_linear(
    transition: ArrayLike,
    process_cov: ArrayLike,
    jacobians_per_step: Sequence[Sequence[ArrayLike]],
    noises_per_step: Sequence[Sequence[ArrayLike]],
    initial_information: ArrayLike,
) -> Array:
    """J (K, 4, 4) for linear measurements: ``jacobians_per_step[k]`` lists the H_i of the
    sensors measuring at step k (empty: none), ``noises_per_step[k]`` their R_i. The step-0
    measurements are added to ``initial_information`` (a Kalman filter from P0 = J0^-1 that
    updates at k = 0)."""
    j0 = np.asarray(initial_information, dtype=float)
    info = np.stack(
        [
            measurement_information(hs, rs, j0.shape[-1])
            for hs, rs in zip(jacobians_per_step, noises_per_step, strict=True)
        ]
    )
    return pcrb_information_recursion(transition, process_cov, info, j0)


def range_bearing_position_information(
    positions: ArrayLike, sensor_position: ArrayLike, sigma_range: float, sigma_bearing: float
) -> Array:
    """H^T R^-1 H restricted to (x, y) (..., 2, 2) of one range-bearing sensor, H the filters'
    Jacobian (``range_bearing_jacobian``, range clamped at MIN_RANGE) at ``positions``
    (..., 2). Non-finite positions give zero information."""
    p = np.asarray(positions, dtype=float)
    finite = np.all(np.isfinite(p), axis=-1)
    states = np.zeros(p.shape[:-1] + (STATE_DIM,))
    states[..., POSITION] = np.where(
        finite[..., None], p, np.asarray(sensor_position, dtype=float)[:2] + 1.0
    )
    h = range_bearing_jacobian(states, np.asarray(sensor_position, dtype=float)[:2])[..., POSITION]
    r_inv = np.diag([1.0 / sigma_range**2, 1.0 / sigma_bearing**2])
    info = np.swapaxes(h, -1, -2) @ r_inv @ h
    return np.where(finite[..., None, None], info, 0.0)


def _embed_position(block: Array) -> Array:
    out = np.zeros(block.shape[:-2] + (STATE_DIM, STATE_DIM))
    out[..., X, X], out[..., X, Y] = block[..., 0, 0], block[..., 0, 1]
    out[..., Y, X], out[..., Y, Y] = block[..., 1, 0], block[..., 1, 1]
    return out


def initial_information(
    true_state: ArrayLike,
    sensor_positions: ArrayLike,
    sigmas: ArrayLike,
    velocity_std: float,
    reporting: ArrayLike | None = None,
) -> Array:
    """J(0) (..., 4, 4) of the one-point start at ``true_state`` (..., 4): position block
    sum over the reporting sensors of inv(polar_to_cartesian_covariance(z_i) + sr_i^2 I) with
    z_i the true [range, bearing], velocity block 1/v0^2 I. ``sigmas`` is (N, 2)
    [sigma_range, sigma_bearing]; ``reporting`` (N,) bool, default all."""
    state = np.asarray(true_state, dtype=float)
    positions = np.asarray(sensor_positions, dtype=float).reshape(-1, 2)
    sig = np.asarray(sigmas, dtype=float).reshape(-1, 2)
    use = np.ones(len(positions), bool) if reporting is None else np.asarray(reporting, bool)
    pos = state[..., POSITION]
    block = np.zeros(pos.shape[:-1] + (2, 2))
    for i in np.flatnonzero(use):
        z = range_bearing(pos, positions[i])
        _, cov = one_point_start(z, positions[i], sig[i, 0], sig[i, 1], velocity_std)
        block = block + np.linalg.inv(cov[..., [[X], [Y]], POSITION])
    out = _embed_position(block)
    out[..., VX, VX] = out[..., VY, VY] = 1.0 / velocity_std**2
    return out


def pcrb_information(
    true_states: ArrayLike,
    sensor_positions: ArrayLike,
    sigmas: ArrayLike,
    reports: ArrayLike,
    sample_time: float,
    accel_std: float,
    initial_info: ArrayLike,
) -> Array:
    """J (..., K, 4, 4) of range-bearing sensors along ``true_states`` (K, 4) or (M, K, 4).

    ``reports`` (K, N) bool says which sensor measures at each step; row 0 is not used (the
    detections of k = 0 are the start, ``initial_info`` = J(0), see ``initial_information``).
    Steps with a non-finite true state (a run over) add no information.
    """
    states = np.asarray(true_states, dtype=float)
    positions = np.asarray(sensor_positions, dtype=float).reshape(-1, 2)
    sig = np.asarray(sigmas, dtype=float).reshape(-1, 2)
    rep = np.asarray(reports, dtype=bool)
    steps = states.shape[-2]
    if rep.shape != (steps, len(positions)):
        raise ValueError(f"reports must be (K, N) = ({steps}, {len(positions)}), got {rep.shape}")
    block = np.zeros(states.shape[:-1] + (2, 2))
    for i in range(len(positions)):
        info_i = range_bearing_position_information(
            states[..., POSITION], positions[i], sig[i, 0], sig[i, 1]
        )
        block = block + np.where(rep[:, i, None, None], info_i, 0.0)
    info = _embed_position(block)
    info[..., 0, :, :] = 0.0
    return pcrb_information_recursion(
        transition_matrix(sample_time), process_noise(sample_time, accel_std), info, initial_info
    )


def pcrb(
    true_states: ArrayLike,
    sensor_positions: ArrayLike,
    sigmas: ArrayLike,
    reports: ArrayLike,
    sample_time: float,
    accel_std: float,
    initial_info: ArrayLike,
) -> Array:
    """The bound covariance J^-1 (..., K, 4, 4) of ``pcrb_information`` (same arguments)."""
    information = pcrb_information(
        true_states, sensor_positions, sigmas, reports, sample_time, accel_std, initial_info
    )
    return _symmetric(np.asarray(np.linalg.inv(information), dtype=np.float64))  # no copy


def report_schedule(scenario: Scenario, steps: int) -> NDArray[np.bool_]:
    """(K, N) bool: sensor i reports at the steps k with k % period_i == 0 (from k = 0)."""
    periods = np.array([scenario.sensor_period_steps(s) for s in scenario.sensors])
    return np.arange(steps)[:, None] % periods[None, :] == 0


def filter_sigmas(config: ObserverConfig) -> Array:
    """(N, 2) [sigma_range, sigma_bearing] the filters assume (floored)."""
    return np.array([[s.sigma_range, s.sigma_bearing] for s in config.sensors])


def scenario_pcrb(
    scenario: Scenario, true_states: ArrayLike, track: str, sensors: Sequence[int] | None = None
) -> Array:
    """Bound covariance (..., K, 4, 4) of the filters' model of ``scenario`` for ``track``
    ("target" or "robot") along ``true_states``, with all sensors or only ``sensors``."""
    if track not in TRACKS:
        raise ValueError(f"track must be one of {TRACKS}, got {track!r}")
    config = ObserverConfig.from_scenario(scenario)
    states = np.asarray(true_states, dtype=float)
    use = list(range(len(config.sensors))) if sensors is None else list(sensors)
    positions = np.array([config.sensors[i].position for i in use], dtype=float).reshape(-1, 2)
    sig = filter_sigmas(config)[use]
    reports = report_schedule(scenario, states.shape[-2])[:, use]
    accel = config.target_accel_std if track == "target" else config.robot_accel_std
    j0 = initial_information(
        states[..., 0, :], positions, sig, config.estimation.initial_velocity_std, reports[0]
    )
    return pcrb(states, positions, sig, reports, config.sample_time, accel, j0)


# --------------------------------------------------------------------------------------- NEES


def nees(errors: ArrayLike, covariances: ArrayLike) -> Array:
    """e^T P^-1 e (...) by a linear solve; NaN where e or P is not finite or P is singular."""
    e = np.asarray(errors, dtype=float)
    p = np.asarray(covariances, dtype=float)
    shape = np.broadcast_shapes(e.shape[:-1], p.shape[:-2])
    e = np.broadcast_to(e, shape + e.shape[-1:]).reshape(-1, e.shape[-1])
    p = np.broadcast_to(p, shape + p.shape[-2:]).reshape(-1, *p.shape[-2:])
    out = np.full(len(e), np.nan)
    valid = np.all(np.isfinite(e), axis=-1) & np.all(np.isfinite(p), axis=(-1, -2))
    idx = np.flatnonzero(valid)
    if idx.size:
        try:
            x = np.linalg.solve(p[idx], e[idx][..., None])[..., 0]
            out[idx] = np.einsum("ni,ni->n", e[idx], x)
        except np.linalg.LinAlgError:
            for n in idx:
                try:
                    out[n] = float(e[n] @ np.linalg.solve(p[n], e[n]))
                except np.linalg.LinAlgError:
                    pass
    return out.reshape(shape)


def _chi2_quantile(p: float, dof: Any) -> Any:
    """chi2.ppf(p, dof) as scipy.stats computes it (2 gammaincinv(dof / 2, p)), without
    importing scipy.stats (1.3 s at every los_evaluate start)."""
    return 2.0 * gammaincinv(np.asarray(dof, dtype=float) / 2.0, p)


def nees_interval(dof: int, runs: int | ArrayLike, confidence: float = 0.95) -> tuple[Any, Any]:
    """Two-sided interval of the AVERAGE NEES over ``runs`` independent samples of a consistent
    filter: chi2.ppf([(1-c)/2, (1+c)/2], runs * dof) / runs. ``runs`` may be an array (one
    interval per entry; NaN where runs is 0)."""
    n = np.asarray(runs, dtype=float)
    alpha = 0.5 * (1.0 - confidence)
    with np.errstate(divide="ignore", invalid="ignore"):
        low = np.where(n > 0, _chi2_quantile(alpha, n * dof) / n, np.nan)
        high = np.where(n > 0, _chi2_quantile(1.0 - alpha, n * dof) / n, np.nan)
    if low.ndim == 0:
        return float(low), float(high)
    return low, high


def nees_time_average_interval(
    dof: int, runs: int, steps: int, confidence: float = 0.95
) -> tuple[float, float]:
    """Interval of the NEES averaged over runs AND steps, treating the runs * steps samples as
    independent. They are correlated in time, so this interval is too narrow: indicative only."""
    return nees_interval(dof, runs * steps, confidence)


# ------------------------------------------------------------------------------------ metrics


@overload
def _rms(values: Array, mask: NDArray[np.bool_], axis: None = None) -> float: ...
@overload
def _rms(values: Array, mask: NDArray[np.bool_], axis: int) -> Array: ...
def _rms(values: Array, mask: NDArray[np.bool_], axis: int | None = None) -> Array | float:
    """sqrt(mean of ``values`` over ``mask``) along axis; NaN where nothing is selected."""
    count = mask.sum(axis=axis)
    total = np.where(mask, values, 0.0).sum(axis=axis)
    with np.errstate(divide="ignore", invalid="ignore"):
        out = np.sqrt(np.where(count > 0, total / np.maximum(count, 1), np.nan))
    return float(out) if axis is None else out


@overload
def _mean(values: Array, mask: NDArray[np.bool_], axis: None = None) -> float: ...
@overload
def _mean(values: Array, mask: NDArray[np.bool_], axis: int) -> Array: ...
def _mean(values: Array, mask: NDArray[np.bool_], axis: int | None = None) -> Array | float:
    count = mask.sum(axis=axis)
    total = np.where(mask, values, 0.0).sum(axis=axis)
    out = np.where(count > 0, total / np.maximum(count, 1), np.nan)
    return float(out) if axis is None else out


def _ratio(a: float, b: float) -> float:
    return a / b if np.isfinite(a) and np.isfinite(b) and b > 0 else math.nan


@dataclass(frozen=True)
class EstimatorMetrics:
    """One estimator of one track over M runs and K steps. Time series (K,) use every active
    run with an estimate; the overall numbers also drop the first ``skip_steps`` steps."""

    name: str
    samples_t: NDArray[np.int64]  # (K,) runs averaged at step k
    position_rmse_t: Array  # (K,)
    velocity_rmse_t: Array  # (K,)
    nees_t: Array  # (K,) average 4-dof NEES over the runs
    nees_position_t: Array  # (K,) average 2-dof position NEES
    pcrb_position_t: Array  # (K,) sqrt tr of the position bound of this estimator's sensors
    position_rmse: float
    velocity_rmse: float
    nees: float
    nees_position: float
    nees_in_interval: float  # fraction of steps k >= skip whose nees_t is in its 95 % interval
    pcrb_position: float  # sqrt(mean tr position bound) over the same samples as the RMSE
    pcrb_velocity: float
    samples: int

    @property
    def rmse_to_pcrb(self) -> float:
        return _ratio(self.position_rmse, self.pcrb_position)

    @property
    def velocity_rmse_to_pcrb(self) -> float:
        return _ratio(self.velocity_rmse, self.pcrb_velocity)

    def summary(self, series: bool = False) -> EstimatorSummary:
        """The overall numbers (NaN -> None); ``series`` adds the (K,) arrays."""
        return EstimatorSummary(
            position_rmse=finite(self.position_rmse),
            velocity_rmse=finite(self.velocity_rmse),
            nees=finite(self.nees),
            nees_position=finite(self.nees_position),
            nees_in_interval=finite(self.nees_in_interval),
            pcrb_position=finite(self.pcrb_position),
            pcrb_velocity=finite(self.pcrb_velocity),
            rmse_to_pcrb=finite(self.rmse_to_pcrb),
            velocity_rmse_to_pcrb=finite(self.velocity_rmse_to_pcrb),
            samples=self.samples,
            samples_t=self.samples_t if series else None,
            position_rmse_t=self.position_rmse_t if series else None,
            velocity_rmse_t=self.velocity_rmse_t if series else None,
            nees_t=self.nees_t if series else None,
            nees_position_t=self.nees_position_t if series else None,
            pcrb_position_t=self.pcrb_position_t if series else None,
        )


@dataclass(frozen=True)
class TrackMetrics:
    """Every estimator of one track ("target" or "robot"): the local EKFs by sensor name,
    "fused" and (when it ran) "centralised"; the all-sensor bound of the track."""

    track: str
    estimators: dict[str, EstimatorMetrics]
    local_names: tuple[str, ...]
    pcrb_position_t: Array  # (K,) sqrt tr position bound, all sensors (RMS over active runs)
    pcrb_velocity_t: Array  # (K,)
    pcrb_position: float  # over the active samples, k >= skip
    # sensor -> the fraction of its reports (active samples, k >= skip) at which the health
    # monitor had it out of this track's fusion; 0 without a monitor
    left_out: dict[str, float] = field(default_factory=dict)

    @property
    def best_local(self) -> str:
        return min(self.local_names, key=lambda n: _nan_last(self.estimators[n].position_rmse))

    def _overall_ratio(self, a: str, b: str | None, attribute: str) -> float:
        if a not in self.estimators or b is None or b not in self.estimators:
            return math.nan
        return _ratio(
            getattr(self.estimators[a], attribute), getattr(self.estimators[b], attribute)
        )

    @property
    def fused_to_centralised(self) -> float:
        """Overall position RMSE fused / centralised."""
        return self._overall_ratio("fused", "centralised", "position_rmse")

    @property
    def fused_to_best_local(self) -> float:
        """Overall position RMSE fused / the best local EKF's."""
        return self._overall_ratio("fused", self.best_local, "position_rmse")

    def summary(self, series: bool = False) -> TrackSummary:
        return TrackSummary(
            estimators={name: m.summary(series) for name, m in self.estimators.items()},
            pcrb_position=finite(self.pcrb_position),
            best_local=self.best_local,
            fused_to_centralised=finite(self.fused_to_centralised),
            fused_to_best_local=finite(self.fused_to_best_local),
            fused_to_centralised_velocity=finite(
                self._overall_ratio("fused", "centralised", "velocity_rmse")
            ),
            fused_to_best_local_velocity=finite(
                self._overall_ratio("fused", self.best_local, "velocity_rmse")
            ),
            pcrb_position_t=self.pcrb_position_t if series else None,
            pcrb_velocity_t=self.pcrb_velocity_t if series else None,
            left_out={name: finite(value) for name, value in self.left_out.items()},
        )


def left_out_fractions(
    result: BatchResult, track: str, counted: NDArray[np.bool_]
) -> dict[str, float]:
    """Each sensor's fraction of its reports at the samples ``counted`` (M, K) at which the
    health monitor had it out of ``track``'s fusion (0 without a monitor; NaN: no report)."""
    in_fusion = getattr(result.history, track).in_fusion
    reports = report_schedule(result.scenario, counted.shape[1])[None] & counted[..., None]
    fractions = {}
    for i, name in enumerate(result.sensor_names):
        total = int(reports[..., i].sum())
        out = 0 if in_fusion is None else int((reports[..., i] & (in_fusion[..., i] < 0.5)).sum())
        fractions[name] = out / total if total else math.nan
    return fractions


def _nan_last(value: float) -> float:
    return value if np.isfinite(value) else math.inf


@dataclass(frozen=True)
class EstimationMetrics:
    """Estimation metrics of a batch: ``tracks["target"]``, ``tracks["robot"]``."""

    t: Array
    runs: int
    skip_steps: int
    tracks: dict[str, TrackMetrics]
    confidence: float = 0.95
    intervals: dict[str, tuple[float, float]] = field(default_factory=dict)

    def summary(self, series: bool = False) -> EstimationSummary:
        """The overall numbers of both tracks (NaN -> None); ``series`` adds the (K,) arrays
        (``to_json()`` writes them as lists)."""
        return EstimationSummary(
            runs=self.runs,
            steps=len(self.t),
            skip_steps=self.skip_steps,
            confidence=self.confidence,
            nees_intervals={name: interval(pair) for name, pair in self.intervals.items()},
            target=self.tracks["target"].summary(series),
            robot=self.tracks["robot"].summary(series),
        )


def _track_estimates(
    result: BatchResult, track: str
) -> tuple[Array, dict[str, tuple[Array, Array, list[int]]]]:
    """Truth (M, K, 4) and {estimator: (states (M, K, 4), covariances (M, K, 4, 4), sensors)}."""
    h = result.history
    truth, estimated = h.truth(track), getattr(h, track)
    estimates = {
        name: (estimated.local[:, :, i], estimated.local_cov[:, :, i], [i])
        for i, name in enumerate(result.sensor_names)
    }
    all_sensors = list(range(len(result.sensor_names)))
    estimates["fused"] = (estimated.fused, estimated.fused_cov, all_sensors)
    if np.any(np.isfinite(estimated.centralised)):
        estimates["centralised"] = (estimated.centralised, estimated.centralised_cov, all_sensors)
    return truth, estimates


def _bound_traces(
    result: BatchResult, track: str, truth: Array, sensors: list[int]
) -> tuple[Array, Array]:
    """tr of the position and velocity bound (M, K) along the true path."""
    h = result.history
    shape = truth.shape[:2]
    position, velocity = np.full(shape, np.nan), np.full(shape, np.nan)
    recorded = np.flatnonzero(np.asarray(h.active).any(axis=0))
    if recorded.size == 0:
        return position, velocity
    end = int(recorded[-1]) + 1  # no bound needed after the last run stopped
    states = (
        h.target_true[:end] if track == "target" else truth[:, :end]
    )  # the target's path: one for all runs
    bound = scenario_pcrb(result.scenario, states, track, sensors)
    position[:, :end] = bound[..., X, X] + bound[..., Y, Y]
    velocity[:, :end] = bound[..., VX, VX] + bound[..., VY, VY]
    return position, velocity


def _estimator_metrics(
    name: str,
    truth: Array,
    states: Array,
    covariances: Array,
    active: NDArray[np.bool_],
    overall: NDArray[np.bool_],
    bound_position: Array,
    bound_velocity: Array,
    confidence: float,
) -> EstimatorMetrics:
    error = states - truth
    position_sq = error[..., X] ** 2 + error[..., Y] ** 2
    velocity_sq = error[..., VX] ** 2 + error[..., VY] ** 2
    full = nees(error, covariances)
    position = nees(error[..., POSITION], covariances[..., POSITION, :][..., POSITION])
    valid = active & np.isfinite(position_sq) & np.isfinite(velocity_sq)
    valid_nees = valid & np.isfinite(full)
    valid_pos_nees = valid & np.isfinite(position)
    chosen, chosen_nees = valid & overall, valid_nees & overall
    counts_nees = valid_nees.sum(axis=0)
    nees_t = _mean(full, valid_nees, axis=0)
    low, high = nees_interval(STATE_DOF, counts_nees, confidence)
    considered = overall[0] & (counts_nees > 0)
    inside = considered & (nees_t >= low) & (nees_t <= high)
    return EstimatorMetrics(
        name=name,
        samples_t=valid.sum(axis=0),
        position_rmse_t=_rms(position_sq, valid, 0),
        velocity_rmse_t=_rms(velocity_sq, valid, 0),
        nees_t=nees_t,
        nees_position_t=_mean(position, valid_pos_nees, 0),
        pcrb_position_t=_rms(bound_position, valid, 0),
        position_rmse=_rms(position_sq, chosen),
        velocity_rmse=_rms(velocity_sq, chosen),
        nees=_mean(full, chosen_nees),
        nees_position=_mean(position, valid_pos_nees & overall),
        nees_in_interval=float(inside.sum() / considered.sum()) if considered.any() else math.nan,
        pcrb_position=_rms(bound_position, chosen),
        pcrb_velocity=_rms(bound_velocity, chosen),
        samples=int(chosen.sum()),
    )


def estimation_metrics(
    result: BatchResult, skip_steps: int = 0, confidence: float = 0.95
) -> EstimationMetrics:
    """Position/velocity RMSE, NEES and PCRB of every estimator of both tracks (module doc)."""
    h = result.history
    active = np.asarray(h.active, dtype=bool)
    runs, steps = active.shape
    overall = np.broadcast_to(np.arange(steps)[None, :] >= int(skip_steps), active.shape)
    tracks = {}
    for track in TRACKS:
        truth, estimates = _track_estimates(result, track)
        all_sensors = list(range(len(result.sensor_names)))
        bound_pos, bound_vel = _bound_traces(result, track, truth, all_sensors)
        metrics = {}
        for name, (states, covariances, sensors) in estimates.items():
            own_pos, own_vel = (
                (bound_pos, bound_vel)
                if sensors == all_sensors
                else _bound_traces(result, track, truth, sensors)
            )
            metrics[name] = _estimator_metrics(
                name, truth, states, covariances, active, overall, own_pos, own_vel, confidence
            )
        tracks[track] = TrackMetrics(
            track,
            metrics,
            tuple(result.sensor_names),
            _rms(bound_pos, active, 0),
            _rms(bound_vel, active, 0),
            _rms(bound_pos, active & overall),
            left_out_fractions(result, track, active & overall),
        )
    total = int((active & overall).sum())
    intervals = {
        "per_step_all_runs_4dof": nees_interval(STATE_DOF, runs, confidence),
        "per_step_all_runs_2dof": nees_interval(POSITION_DOF, runs, confidence),
        "overall_4dof_indicative": nees_interval(STATE_DOF, total, confidence)
        if total
        else (math.nan,) * 2,
        "overall_2dof_indicative": (
            nees_interval(POSITION_DOF, total, confidence) if total else (math.nan,) * 2
        ),
    }
    return EstimationMetrics(
        np.asarray(h.t, dtype=float), runs, int(skip_steps), tracks, confidence, intervals
    )


def evaluate_estimation(result: BatchResult, skip_steps: int = 0) -> EstimationSummary:
    """``estimation_metrics(result, skip_steps).summary()``: the overall numbers."""
    return estimation_metrics(result, skip_steps).summary()


def evaluate_guidance(result: BatchResult) -> GuidanceSummary:
    """``guidance_summary`` of a batch's runs."""
    return guidance_summary(
        result.captured,
        result.capture_time,
        result.miss_distance,
        result.los_deviation_rms,
        result.los_deviation_max,
        result.history.saturated,
        result.history.active,
    )


def guidance_summary(
    captured: ArrayLike,
    capture_time: ArrayLike,
    miss_distance: ArrayLike,
    los_deviation_rms: ArrayLike,
    los_deviation_max: ArrayLike,
    saturated: ArrayLike,
    active: ArrayLike,
) -> GuidanceSummary:
    """Capture rate, capture time (over captured runs; std with ddof = 1, None below two),
    miss distance (closest approach, all runs), LOS deviation: ``los_deviation_rms`` is the mean
    over runs of each run's rms, ``los_deviation_max`` the largest over all runs; and the
    fraction of active steps where the law clipped its argument. Per run (M,), and per run
    and step (M, K) for ``saturated`` and ``active``."""
    captured = np.asarray(captured, dtype=bool)
    times = np.asarray(capture_time, dtype=float)[captured]
    miss = np.asarray(miss_distance, dtype=float)
    rms = np.asarray(los_deviation_rms, dtype=float)
    peak = np.asarray(los_deviation_max, dtype=float)

    def stat(fn: Any, values: Array, least: int = 1) -> float:
        values = values[np.isfinite(values)]
        return float(fn(values)) if values.size >= least else math.nan

    return GuidanceSummary(
        runs=int(captured.size),
        captured=int(captured.sum()),
        capture_rate=float(captured.mean()) if captured.size else None,
        capture_time_mean=finite(stat(np.mean, times)),
        capture_time_std=finite(stat(lambda v: np.std(v, ddof=1), times, 2)),
        capture_time_min=finite(stat(np.min, times)),
        capture_time_max=finite(stat(np.max, times)),
        miss_distance_mean=finite(stat(np.mean, miss)),
        miss_distance_max=finite(stat(np.max, miss)),
        los_deviation_rms=finite(stat(np.mean, rms)),
        los_deviation_max=finite(stat(np.max, peak)),
        saturated_fraction=finite(
            _mean(np.asarray(saturated, dtype=float), np.asarray(active, dtype=bool))
        ),
    )
