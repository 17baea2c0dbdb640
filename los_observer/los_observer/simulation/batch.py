"""Monte Carlo runs of the offline simulator batched over runs: every array has a leading
runs axis M, and one numpy operation advances all runs by one step.

It computes what ``los_observer.simulation.offline.simulate`` computes, run by run, with the same seeds
and in the same order (sensor noise, one-point starts, local EKFs (30)-(33) in filterpy's
Joseph form, cross-covariances (34), scalar-weighted fusion (35)-(37), the centralised EKF,
the n-step predictor (40)-(41), the robot predicted by its kinematics under the commands
already sent (42), the LOS law (12)/(26), the robot (27) and the capture test); a test
holds the two equal to 1e-9. Which filters have started, and when commands exist, depends
only on the sensors' report schedule, so it is the same for every run; what differs per run
is the noise, and through it the estimates, the commands and the robot's path.

A run stops at its capture, as ``simulate`` does: ``BatchHistory.active[m, k]`` says whether
run m recorded step k. Beyond what ``simulate`` models, ``jitter`` adds the command link's
uniform jitter (``effect_steps`` states the rule).
"""
from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, replace
from typing import Sequence

import numpy as np
from numpy.typing import NDArray

from los_interfaces_py.measurement import STATE_DIM, VX, VY, X, Y, wrap_angle
from los_interfaces_py.scenario import Scenario
from los_observer.observer.core.fusion import FusionError, fuse
from los_observer.observer.core.ncv import process_noise, transition_matrix
from los_observer.observer.core.config import ObserverConfig
from los_target_sim.core.motion import make_motion

Array = NDArray[np.float64]
MIN_RANGE = 1e-6            # the Jacobian's range clamp (measurement.state_range_bearing_jacobian)
AT_OBSERVER_RADIUS = 1e-6   # guidance.AT_OBSERVER_RADIUS


@dataclass(frozen=True)
class BatchHistory:
    """Per step k of M runs; NaN where a run had no value (a filter not started, a run over)."""
    t: Array                         # (K,) sample times t_k
    active: NDArray[np.bool_]        # (M, K) run m recorded step k (it had not captured before)
    target_true: Array               # (K, 4) [x, vx, y, vy], the same for every run
    robot_true: Array                # (M, K, 4)
    target_local: Array              # (M, K, N, 4) each sensor's local EKF
    target_local_cov: Array          # (M, K, N, 4, 4)
    target_fused: Array              # (M, K, 4) scalar-weighted fusion (36)
    target_fused_cov: Array          # (M, K, 4, 4) (37)
    target_centralised: Array        # (M, K, 4) NaN without the centralised EKF
    target_centralised_cov: Array    # (M, K, 4, 4)
    robot_local: Array               # (M, K, N, 4)
    robot_local_cov: Array           # (M, K, N, 4, 4)
    robot_fused: Array               # (M, K, 4)
    robot_fused_cov: Array           # (M, K, 4, 4)
    robot_centralised: Array         # (M, K, 4)
    robot_centralised_cov: Array     # (M, K, 4, 4)
    commanded_heading: Array         # (M, K) NaN before the first command
    saturated: NDArray[np.bool_]     # (M, K) the law clipped its argument (Assumption 3.1)
    los_deviation: Array             # (M, K) distance of the robot from the line observer-target
    distance: Array                  # (M, K) robot-target distance


@dataclass(frozen=True)
class BatchResult:
    scenario: Scenario               # as run (delay overrides applied)
    run_seeds: tuple[int | None, ...]
    sensor_names: tuple[str, ...]
    captured: NDArray[np.bool_]      # (M,)
    capture_time: Array              # (M,) NaN when not captured
    miss_distance: Array             # (M,) closest approach [m]
    los_deviation_rms: Array         # (M,) over the steps before the capture
    los_deviation_max: Array         # (M,)
    history: BatchHistory

    @property
    def runs(self) -> int:
        return len(self.run_seeds)


def effect_steps(k: int, delay_steps: int, predictor: bool, jitter_draw: Array, sample_time: float) -> NDArray[np.int64]:
    """The step at which the command computed at step k acts, per run, with link jitter.

    The graph's link delays a command by (n - 1) T_s + u, u ~ U(-J, J); the robot applies it
    at its first tick after it arrived (an arrival right after a tick waits for the next),
    and with the predictor never before its stamp t_{k+n}; without the predictor never
    before t_{k+1}. With u = 0 this is k + n, the delay ``simulate`` models.
    """
    n = delay_steps
    arrival_tick = k + n + np.floor(jitter_draw / sample_time).astype(np.int64)
    earliest = k + n if predictor else k + 1
    return np.maximum(arrival_tick, earliest) if n > 0 else np.full(jitter_draw.shape, k + n, dtype=np.int64)


# ------------------------------------------------------------------------------ measurements

def _range_bearing(positions: Array, sensor_position: Array) -> tuple[Array, Array]:
    """True range and bearing of (..., 2) positions from one sensor."""
    dx, dy = positions[..., 0] - sensor_position[0], positions[..., 1] - sensor_position[1]
    return np.hypot(dx, dy), np.arctan2(dy, dx)


def _measure(true_range: Array, true_bearing: Array, noise: Array, sigma_range: float,
             sigma_bearing: float) -> Array:
    """sensor.RangeBearingSensor.measure on (M,) true values and (M, 2) standard normals."""
    rng = true_range + sigma_range * noise[..., 0]
    bearing = true_bearing + sigma_bearing * noise[..., 1]
    negative = rng < 0.0
    rng = np.where(negative, -rng, rng)
    bearing = np.where(negative, bearing + math.pi, bearing)
    return np.stack([rng, wrap_angle(bearing)], axis=-1)


def _h_and_jacobian(x: Array, sensor_positions: Array) -> tuple[Array, Array]:
    """h(X) (..., 2) and dh/dX (..., 2, 4) for states (..., 4) and positions broadcastable (..., 2)."""
    dx, dy = x[..., X] - sensor_positions[..., 0], x[..., Y] - sensor_positions[..., 1]
    rng = np.hypot(dx, dy)
    clamped = np.maximum(rng, MIN_RANGE)
    jac = np.zeros(dx.shape + (2, STATE_DIM))
    jac[..., 0, X] = dx / clamped
    jac[..., 0, Y] = dy / clamped
    jac[..., 1, X] = -dy / clamped**2
    jac[..., 1, Y] = dx / clamped**2
    return np.stack([rng, np.arctan2(dy, dx)], axis=-1), jac


def _one_point_start(z: Array, sensor_position: Array, sigma_range: float, sigma_bearing: float,
                     velocity_std: float) -> tuple[Array, Array]:
    """local_ekf.initial_state_from_detection for (M, 2) detections."""
    rng, bearing = z[:, 0], z[:, 1]
    c, s = np.cos(bearing), np.sin(bearing)
    m = z.shape[0]
    state = np.zeros((m, STATE_DIM))
    state[:, X] = sensor_position[0] + rng * c
    state[:, Y] = sensor_position[1] + rng * s
    jac = np.zeros((m, 2, 2))
    jac[:, 0, 0], jac[:, 0, 1], jac[:, 1, 0], jac[:, 1, 1] = c, -rng * s, s, rng * c
    position_cov = jac @ np.diag([sigma_range**2, sigma_bearing**2]) @ np.swapaxes(jac, -1, -2)
    position_cov = position_cov + sigma_range**2 * np.eye(2)
    cov = np.zeros((m, STATE_DIM, STATE_DIM))
    cov[:, [[X], [Y]], [X, Y]] = position_cov
    cov[:, VX, VX] = cov[:, VY, VY] = velocity_std**2
    return state, cov


def _innovation_distance(x: Array, p: Array, z: Array, sensor_positions: Array, r: Array) -> Array:
    """local_ekf.innovation_distance for (..., 4) states and (..., 2) measurements of one sensor each."""
    hx, jac = _h_and_jacobian(x, sensor_positions)
    residual = z - hx
    residual[..., 1] = wrap_angle(residual[..., 1])
    s = jac @ p @ np.swapaxes(jac, -1, -2) + r
    return np.einsum("...i,...i->...", residual, np.linalg.solve(s, residual[..., None])[..., 0])


def _ekf_update(x: Array, p: Array, z: Array, sensor_positions: Array, r: Array) -> tuple[Array, Array, Array]:
    """filterpy's ExtendedKalmanFilter.update, batched: (x, P, I - K H) after the update.

    Shapes: x (..., 4), P (..., 4, 4), z (..., d), positions (..., s, 2) with d = 2 s stacked
    sensors, R (..., d, d)."""
    hx_parts, jac_parts = _h_and_jacobian(x[..., None, :], sensor_positions)
    hx = hx_parts.reshape(x.shape[:-1] + (-1,))
    jac = jac_parts.reshape(x.shape[:-1] + (-1, STATE_DIM))
    jac_t = np.swapaxes(jac, -1, -2)
    pht = p @ jac_t
    s = jac @ pht + r
    gain = pht @ np.linalg.inv(s)
    residual = z - hx
    residual[..., 1::2] = wrap_angle(residual[..., 1::2])
    x = x + (gain @ residual[..., None])[..., 0]
    i_kh = np.eye(STATE_DIM) - gain @ jac
    p = i_kh @ p @ np.swapaxes(i_kh, -1, -2) + gain @ r @ np.swapaxes(gain, -1, -2)
    return x, p, i_kh


# ---------------------------------------------------------------------------------- tracking

class _BatchTracker:
    """tracker.FusionTracker for M runs at once (which filters run is the same in every run)."""

    def __init__(self, runs: int, positions: Array, sigmas: Array, accel_std: float, velocity_std: float,
                 with_centralised: bool, innovation_gate: float = 0.0) -> None:
        self.gate = float(innovation_gate)
        n = len(positions)
        self.n, self.positions, self.sigmas = n, positions, sigmas
        self.noise = np.stack([np.diag(s**2) for s in sigmas])          # (N, 2, 2)
        self.accel_std, self.velocity_std = accel_std, velocity_std
        self.x = np.full((runs, n, STATE_DIM), np.nan)
        self.p = np.full((runs, n, STATE_DIM, STATE_DIM), np.nan)
        self.started = np.zeros(n, dtype=bool)
        self.cross = np.zeros((runs, n, n, STATE_DIM, STATE_DIM))
        self.with_centralised = with_centralised
        self.cx = np.full((runs, STATE_DIM), np.nan)
        self.cp = np.full((runs, STATE_DIM, STATE_DIM), np.nan)
        self.central_started = False
        self.last_time: float | None = None

    def step(self, t: float, z: Array, reported: NDArray[np.bool_]) -> tuple[Array, Array] | None:
        """z: (M, N, 2) detections (rows of sensors that did not report are ignored).
        Returns (fused state (M, 4), fused covariance (M, 4, 4)), or None before the first start."""
        runs = z.shape[0]
        if self.last_time is not None:
            dt = t - self.last_time
            f, q = transition_matrix(dt), process_noise(dt, self.accel_std)
            active = np.flatnonzero(self.started)
            self.x[:, active] = self.x[:, active] @ f.T
            self.p[:, active] = f @ self.p[:, active] @ f.T + q
            factors = np.broadcast_to(np.eye(STATE_DIM), (runs, self.n, STATE_DIM, STATE_DIM)).copy()
            updated = np.flatnonzero(self.started & reported)
            if len(updated):
                x, p, zu = self.x[:, updated], self.p[:, updated], z[:, updated]
                x_new, p_new, f_new = _ekf_update(x, p, zu, self.positions[updated][:, None, :], self.noise[updated])
                if self.gate > 0.0:   # a gated measurement leaves its filter as predicted
                    accept = _innovation_distance(x, p, zu, self.positions[updated], self.noise[updated]) <= self.gate
                    x_new = np.where(accept[..., None], x_new, x)
                    p_new = np.where(accept[..., None, None], p_new, p)
                    f_new = np.where(accept[..., None, None], f_new, factors[:, updated])
                self.x[:, updated], self.p[:, updated], factors[:, updated] = x_new, p_new, f_new
            for a, i in enumerate(active):
                for j in active[a + 1:]:
                    predicted = f @ self.cross[:, i, j] @ f.T + q
                    self.cross[:, i, j] = factors[:, i] @ predicted @ np.swapaxes(factors[:, j], -1, -2)
                    self.cross[:, j, i] = np.swapaxes(self.cross[:, i, j], -1, -2)
        self._start(z, reported)
        if self.with_centralised:
            if not self.central_started and reported.any():
                self._start_centralised(z, reported)
            elif self.central_started and self.last_time is not None:
                dt = t - self.last_time
                f, q = transition_matrix(dt), process_noise(dt, self.accel_std)
                self.cx = self.cx @ f.T
                self.cp = f @ self.cp @ f.T + q
                order = np.flatnonzero(reported)
                if len(order):
                    self._update_centralised(z, order)
        if not self.started.any():
            return None
        self.last_time = t
        return self._fuse()

    def _update_centralised(self, z: Array, order: NDArray[np.int64]) -> None:
        """The stacked update over the reporting sensors that pass the gate, per run: runs are
        grouped by which sensors passed (nearly always all of them)."""
        runs = z.shape[0]
        accept = np.ones((runs, len(order)), dtype=bool)
        if self.gate > 0.0:
            for a, i in enumerate(order):
                accept[:, a] = _innovation_distance(self.cx, self.cp, z[:, i], self.positions[i], self.noise[i]) \
                    <= self.gate
        for pattern in np.unique(accept, axis=0):
            members = np.flatnonzero(np.all(accept == pattern, axis=1))
            sensors = order[pattern]
            if not len(sensors):
                continue
            r = np.zeros((2 * len(sensors), 2 * len(sensors)))
            for a, i in enumerate(sensors):
                r[2 * a:2 * a + 2, 2 * a:2 * a + 2] = self.noise[i]
            self.cx[members], self.cp[members], _ = _ekf_update(
                self.cx[members], self.cp[members], z[members][:, sensors].reshape(len(members), -1),
                self.positions[sensors], r)

    def keep(self, mask: NDArray[np.bool_]) -> None:
        """Drop the runs where ``mask`` is False."""
        self.x, self.p, self.cross = self.x[mask], self.p[mask], self.cross[mask]
        self.cx, self.cp = self.cx[mask], self.cp[mask]

    def _start(self, z: Array, reported: NDArray[np.bool_]) -> None:
        starting = np.flatnonzero(reported & ~self.started)
        for i in starting:
            self.x[:, i], self.p[:, i] = _one_point_start(z[:, i], self.positions[i], *self.sigmas[i],
                                                          self.velocity_std)
        shared = np.zeros((STATE_DIM, STATE_DIM))
        shared[VX, VX] = shared[VY, VY] = self.velocity_std**2
        for i in starting:
            for j in range(self.n):
                if j != i:
                    value = shared if j in starting else 0.0
                    self.cross[:, i, j] = value
                    self.cross[:, j, i] = value
        self.started[starting] = True

    def _start_centralised(self, z: Array, reported: NDArray[np.bool_]) -> None:
        runs = z.shape[0]
        information = np.zeros((runs, 2, 2))
        weighted = np.zeros((runs, 2))
        for i in np.flatnonzero(reported):
            state, cov = _one_point_start(z[:, i], self.positions[i], *self.sigmas[i], self.velocity_std)
            cov_inv = np.linalg.inv(cov[:, [[X], [Y]], [X, Y]])
            information += cov_inv
            weighted += (cov_inv @ state[:, [X, Y]][..., None])[..., 0]
        self.cx = np.zeros((runs, STATE_DIM))
        self.cp = np.zeros((runs, STATE_DIM, STATE_DIM))
        position_cov = np.linalg.inv(information)
        self.cp[:, [[X], [Y]], [X, Y]] = position_cov
        self.cx[:, [X, Y]] = (position_cov @ weighted[..., None])[..., 0]
        self.cp[:, VX, VX] = self.cp[:, VY, VY] = self.velocity_std**2
        self.central_started = True

    def _fuse(self) -> tuple[Array, Array]:
        """fusion.fuse over the started filters, per run; a run whose Sigma is singular or not
        finite goes through the per-run ``fuse`` (and its fallback), as the tracker does."""
        active = np.flatnonzero(self.started)
        states = self.x[:, active]
        blocks = self.cross[:, active][:, :, active].copy()
        for a, i in enumerate(active):
            blocks[:, a, a] = self.p[:, i]
        sigma = np.trace(blocks, axis1=-2, axis2=-1)                     # (M, A, A)
        ones = np.ones(len(active))
        fused_x = np.empty((states.shape[0], STATE_DIM))
        fused_p = np.empty((states.shape[0], STATE_DIM, STATE_DIM))
        good = np.all(np.isfinite(sigma), axis=(1, 2)) & np.all(np.isfinite(states), axis=(1, 2))
        good &= np.abs(np.linalg.det(sigma)) > 0.0
        if good.any():
            try:
                solved = np.linalg.solve(sigma[good], np.broadcast_to(ones, (int(good.sum()), len(active)))[..., None])
                solved = solved[..., 0]
                weights = solved / solved.sum(axis=1, keepdims=True)
                fused_x[good] = np.einsum("ma,mab->mb", weights, states[good])
                cov = np.einsum("mi,mj,mijab->mab", weights, weights, blocks[good])
                fused_p[good] = 0.5 * (cov + np.swapaxes(cov, -1, -2))
            except np.linalg.LinAlgError:
                good[:] = False
        for m in np.flatnonzero(~good):
            try:
                estimate = fuse(states[m], blocks[m])
                fused_x[m], fused_p[m] = estimate.state, estimate.covariance
            except FusionError:
                best = active[int(np.argmin(np.trace(self.p[m, active], axis1=-2, axis2=-1)))]
                fused_x[m], fused_p[m] = self.x[m, best], self.p[m, best]
        return fused_x, fused_p


# ---------------------------------------------------------------------------------- guidance

def _los_heading(observer: Array, robot_position: Array, target_state: Array, robot_speed: float,
                 correction_gain: float) -> tuple[Array, NDArray[np.bool_]]:
    """guidance.los_heading for (M,) runs: (theta_R, saturated)."""
    tx, ty = target_state[:, X] - observer[0], target_state[:, Y] - observer[1]
    rx, ry = robot_position[:, 0] - observer[0], robot_position[:, 1] - observer[1]
    range_target, range_robot = np.hypot(tx, ty), np.hypot(rx, ry)
    sigma_target = np.arctan2(ty, tx)
    sigma_robot = np.where(range_robot > AT_OBSERVER_RADIUS, np.arctan2(ry, rx), sigma_target)
    speed = np.hypot(target_state[:, VX], target_state[:, VY])
    heading = np.arctan2(target_state[:, VY], target_state[:, VX])
    los_rate = speed * np.sin(heading - sigma_target) / range_target
    argument = range_robot * (los_rate + correction_gain * wrap_angle(sigma_target - sigma_robot)) / robot_speed
    clipped = np.clip(argument, -1.0, 1.0)
    if robot_speed > 0.0:
        theta = sigma_robot + np.arcsin(clipped)
    else:
        theta = sigma_robot + math.pi - np.arcsin(clipped)
    return np.asarray(wrap_angle(theta), dtype=float).reshape(-1), np.abs(argument) > 1.0


class _BatchCommander:
    """observer.Observer.command for M runs: the n-step predictor, the robot predicted under
    the commands already sent, and the LOS law."""

    def __init__(self, config: ObserverConfig) -> None:
        self.config = config
        self.observer = np.asarray(config.observer_position, dtype=float)
        n = config.prediction_steps
        self.f_n = np.linalg.matrix_power(transition_matrix(config.sample_time), n)
        self.issued: deque[tuple[float, Array]] = deque()

    def predict_robot_position(self, t: float, robot_position: Array) -> Array:
        position = robot_position.copy()
        horizon_end = t + self.config.prediction_steps * self.config.sample_time
        while len(self.issued) > 1 and self.issued[1][0] <= t + 1e-9:
            self.issued.popleft()
        for i, (stamp, heading) in enumerate(self.issued):
            begin = max(stamp, t)
            end = self.issued[i + 1][0] if i + 1 < len(self.issued) else horizon_end
            duration = min(end, horizon_end) - begin
            if duration > 0.0:
                position[:, 0] += self.config.robot_speed * duration * np.cos(heading)
                position[:, 1] += self.config.robot_speed * duration * np.sin(heading)
        return position

    def command(self, t: float, target_state: Array, robot_state: Array) -> tuple[Array, NDArray[np.bool_]]:
        predicted_target = target_state @ self.f_n.T
        robot_position = self.predict_robot_position(t, robot_state[:, [X, Y]])
        heading, saturated = _los_heading(self.observer, robot_position, predicted_target, self.config.robot_speed,
                                          self.config.correction_gain)
        self.issued.append((t + self.config.prediction_steps * self.config.sample_time, heading))
        return heading, saturated


# -------------------------------------------------------------------------------- simulation

def _closest_approach(d0: Array, d1: Array) -> tuple[Array, Array]:
    """metrics.closest_approach for (M, 2) relative positions."""
    delta = d1 - d0
    denom = np.einsum("mi,mi->m", delta, delta)
    with np.errstate(divide="ignore", invalid="ignore"):
        s = np.where(denom == 0.0, 0.0, np.clip(-np.einsum("mi,mi->m", d0, delta) / denom, 0.0, 1.0))
    return np.linalg.norm(d0 + s[:, None] * delta, axis=1), s


def _line_distance(observer: Array, target: Array, points: Array) -> Array:
    """metrics.line_distance: distance of (M, 2) points from the line observer-target."""
    direction = target - observer
    norm = float(np.linalg.norm(direction))
    offset = points - observer
    if norm == 0.0:
        return np.linalg.norm(offset, axis=1)
    return np.abs(direction[0] * offset[:, 1] - direction[1] * offset[:, 0]) / norm


def _sensor_noise(scenario: Scenario, run_seeds: Sequence[int | None], steps: int) -> list[Array]:
    """Per sensor, (M, reports, 2 objects, 2) standard normals: the draws each run's
    RangeBearingSensor makes, in its order (target then robot at every report)."""
    noise = []
    for spec in scenario.sensors:
        reports = len(range(0, steps, scenario.sensor_period_steps(spec)))
        draws = np.empty((len(run_seeds), reports, 2, 2))
        for m, run_seed in enumerate(run_seeds):
            seed = spec.seed if run_seed is None else [int(run_seed), spec.seed]
            draws[m] = np.random.default_rng(seed).standard_normal((reports, 2, 2))
        noise.append(draws)
    return noise


def simulate_batch(scenario: Scenario, run_seeds: Sequence[int | None], delay_steps: int | None = None,
                   predictor: bool | None = None, with_centralised: bool = True, jitter: float = 0.0,
                   link_seed: int = 0, history_steps: int | None = None) -> BatchResult:
    """``offline.simulate`` for every seed of ``run_seeds`` at once.

    ``history_steps`` limits the recorded history to the first steps (default: all); the runs
    still go on to the scenario's duration, and the capture numbers cover all of it. (A run
    that misses never stops before the duration: recording it to the end would hold M x K
    covariances for the sake of a few runs.)

    ``jitter`` [s] adds the command link's uniform jitter U(-jitter, jitter) to each command's
    delay (``effect_steps``), drawn per run from default_rng([run seed, link_seed]); 0 gives
    exactly ``simulate``. Runs that have captured drop out of the arrays (the work per step
    follows the runs still going).
    """
    if delay_steps is not None or predictor is not None:
        scenario = replace(scenario, delay=replace(
            scenario.delay, steps=scenario.delay.steps if delay_steps is None else int(delay_steps),
            predictor=scenario.delay.predictor if predictor is None else bool(predictor)))
    if jitter < 0 or not math.isfinite(jitter):
        raise ValueError(f"jitter must be finite and >= 0, got {jitter!r}")
    seeds = tuple(run_seeds)
    runs, ts, steps = len(seeds), scenario.sample_time, scenario.steps
    config = ObserverConfig.from_scenario(scenario)
    n_sensors = len(scenario.sensors)
    positions = np.array([s.position for s in config.sensors], dtype=float)
    filter_sigmas = np.array([[s.sigma_range, s.sigma_bearing] for s in config.sensors], dtype=float)
    state = _RunState(
        runs, scenario, trackers=[_BatchTracker(runs, positions, filter_sigmas, accel, config.initial_velocity_std,
                                                with_centralised, config.innovation_gate)
                                  for accel in (config.target_accel_std, config.robot_accel_std)],
        noise=_sensor_noise(scenario, seeds, steps),
        jitter_rng=[np.random.default_rng([0 if s is None else int(s), int(link_seed)]) for s in seeds])
    commander = _BatchCommander(config)
    motion = make_motion(scenario.target.motion)
    periods = [scenario.sensor_period_steps(s) for s in scenario.sensors]
    sensor_positions = [np.asarray(spec.position, dtype=float) for spec in scenario.sensors]
    observer = np.asarray(scenario.observer, dtype=float)
    speed, max_turn, n_delay = float(scenario.robot.speed), scenario.robot.max_turn_rate, scenario.delay.steps

    history_limit = None if history_steps is None else max(int(history_steps), 1)
    buffers = _HistoryBuffers(runs, n_sensors, capacity=min(steps, history_limit or steps, 256))
    rows = buffers.arrays
    captured = np.zeros(runs, dtype=bool)
    capture_time = np.full(runs, np.nan)
    miss = np.full(runs, np.inf)
    dev_sum_sq, dev_max, dev_count = np.zeros(runs), np.full(runs, -np.inf), np.zeros(runs)

    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
        for k in range(steps):
            live = state.live
            if not len(live):
                break
            t = k * ts
            m = len(live)
            record = history_limit is None or k < history_limit
            if record:
                buffers.reserve(k)
                rows = buffers.arrays
            else:
                rows = buffers.discard
            rows["active"][live, k] = True
            target_true = motion.state(t).as_state_vector()
            rows["target_true"][k] = target_true
            directions = np.stack([np.cos(state.heading), np.sin(state.heading)], axis=1)
            velocity = np.where(state.has_command, speed, 0.0)[:, None] * directions
            robot_true = np.stack([state.xy[:, 0], velocity[:, 0], state.xy[:, 1], velocity[:, 1]], axis=1)
            rows["robot_true"][live, k] = robot_true

            reported = np.array([k % period == 0 for period in periods])
            z_target = np.zeros((m, n_sensors, 2))
            z_robot = np.zeros((m, n_sensors, 2))
            for i, spec in enumerate(scenario.sensors):
                if reported[i]:
                    draw = state.noise[i][:, k // periods[i]]
                    tr, tb = _range_bearing(target_true[[X, Y]], sensor_positions[i])
                    z_target[:, i] = _measure(np.full(m, tr), np.full(m, tb), draw[:, 0], spec.sigma_range,
                                              spec.sigma_bearing)
                    rr, rb = _range_bearing(state.xy, sensor_positions[i])
                    z_robot[:, i] = _measure(rr, rb, draw[:, 1], spec.sigma_range, spec.sigma_bearing)
            target_tracker, robot_tracker = state.trackers
            target_estimate = target_tracker.step(t, z_target, reported)
            robot_estimate = robot_tracker.step(t, z_robot, reported)

            heading = sat = None
            if target_estimate is not None and robot_estimate is not None:
                heading, sat = commander.command(t, target_estimate[0], robot_estimate[0])
            if scenario.guidance.source == "truth":
                heading, sat = commander.command(t, np.broadcast_to(target_true, (m, STATE_DIM)), robot_true)
            if heading is not None:
                u = (np.array([g.uniform(-jitter, jitter) for g in state.jitter_rng]) if jitter > 0.0 and n_delay > 0
                     else np.zeros(m))
                state.pending.append([effect_steps(k, n_delay, scenario.delay.predictor, u, ts), k, heading])
                rows["commanded_heading"][live, k], rows["saturated"][live, k] = heading, sat
            # Apply what is due, oldest first: per run the newest due command is in force; an
            # older one that becomes due after a newer one acted is superseded.
            for effect, computed_at, command_heading in state.pending:
                apply = (effect <= k) & (computed_at > state.applied_from)
                if apply.any():
                    new_heading = command_heading
                    if max_turn is not None:
                        turn = wrap_angle(command_heading - state.heading)
                        limited = state.heading + np.clip(turn, -max_turn * ts, max_turn * ts)
                        new_heading = np.where(state.has_command, limited, command_heading)
                    state.heading = np.where(apply, wrap_angle(new_heading), state.heading)
                    state.applied_from = np.where(apply, computed_at, state.applied_from)
                    state.has_command = state.has_command | apply
            state.pending = [entry for entry in state.pending
                             if not np.all((entry[0] <= k) | (state.applied_from >= entry[1]))]

            for name, estimate, tracker in (("target", target_estimate, target_tracker),
                                            ("robot", robot_estimate, robot_tracker)):
                if estimate is None:
                    continue
                rows[f"{name}_local"][live, k] = np.where(tracker.started[None, :, None], tracker.x, np.nan)
                rows[f"{name}_local_cov"][live, k] = np.where(tracker.started[None, :, None, None], tracker.p, np.nan)
                rows[f"{name}_fused"][live, k], rows[f"{name}_fused_cov"][live, k] = estimate
                if tracker.central_started:
                    rows[f"{name}_centralised"][live, k] = tracker.cx
                    rows[f"{name}_centralised_cov"][live, k] = tracker.cp
            target_xy = target_true[[X, Y]]
            rows["los_deviation"][live, k] = _line_distance(observer, target_xy, state.xy)
            rows["distance"][live, k] = np.linalg.norm(target_xy - state.xy, axis=1)

            # Capture on the segment to the next sample (CaptureMonitor).
            if k == 0:
                dev = _line_distance(observer, target_xy, state.xy)
                dev_sum_sq[live] += dev**2
                dev_max[live] = np.maximum(dev_max[live], dev)
                dev_count[live] += 1
            previous_xy = state.xy
            state.xy = state.xy + (np.where(state.has_command, speed * ts, 0.0)[:, None]
                                   * np.stack([np.cos(state.heading), np.sin(state.heading)], axis=1))
            next_target = motion.state(t + ts).as_state_vector()[[X, Y]]
            closest, fraction = _closest_approach(target_xy - previous_xy, next_target - state.xy)
            miss[live] = np.minimum(miss[live], closest)
            now_captured = closest <= scenario.capture_radius
            capture_time[live[now_captured]] = t + fraction[now_captured] * ts
            captured[live[now_captured]] = True
            still = live[~now_captured]
            dev = _line_distance(observer, next_target, state.xy[~now_captured])
            dev_sum_sq[still] += dev**2
            dev_max[still] = np.maximum(dev_max[still], dev)
            dev_count[still] += 1
            if now_captured.any():
                state.keep(~now_captured, commander)

    history = BatchHistory(t=np.arange(buffers.used) * ts, **buffers.trimmed())
    rms = np.full(runs, np.nan)
    counted = dev_count > 0
    rms[counted] = np.sqrt(dev_sum_sq[counted] / dev_count[counted])
    return BatchResult(scenario=scenario, run_seeds=seeds, sensor_names=tuple(s.name for s in scenario.sensors),
                       captured=captured, capture_time=capture_time, miss_distance=miss,
                       los_deviation_rms=rms, los_deviation_max=np.where(counted, dev_max, np.nan),
                       history=history)


class _HistoryBuffers:
    """The BatchHistory arrays, grown along the steps axis as the runs go on (a study whose
    runs all capture early never holds the scenario's whole duration)."""

    def __init__(self, runs: int, n_sensors: int, capacity: int) -> None:
        vec, cov = (STATE_DIM,), (STATE_DIM, STATE_DIM)
        self.trailing: dict[str, tuple[tuple[int, ...], object, bool]] = {   # name: (shape after k, fill, per run)
            "active": ((), False, True), "target_true": (vec, np.nan, False),
            "commanded_heading": ((), np.nan, True), "saturated": ((), False, True),
            "los_deviation": ((), np.nan, True), "distance": ((), np.nan, True)}
        for name in ("robot_true", "target_fused", "target_centralised", "robot_fused", "robot_centralised"):
            self.trailing[name] = (vec, np.nan, True)
        for name in ("target_fused_cov", "target_centralised_cov", "robot_fused_cov", "robot_centralised_cov"):
            self.trailing[name] = (cov, np.nan, True)
        for track in ("target", "robot"):
            self.trailing[f"{track}_local"] = ((n_sensors, *vec), np.nan, True)
            self.trailing[f"{track}_local_cov"] = ((n_sensors, *cov), np.nan, True)
        self.runs, self.capacity, self.used = runs, 0, 0
        self.arrays: dict[str, np.ndarray] = {}
        self._grow(max(capacity, 1))

    def _grow(self, capacity: int) -> None:
        for name, (trailing, fill, per_run) in self.trailing.items():
            lead = (self.runs, capacity) if per_run else (capacity,)
            array = np.full(lead + trailing, fill, dtype=bool if isinstance(fill, bool) else float)
            if name in self.arrays:
                old = self.arrays[name]
                array[:, :old.shape[1]] = old if per_run else None
                if not per_run:
                    array[:old.shape[0]] = old
            self.arrays[name] = array
        self.capacity = capacity

    @property
    def discard(self) -> "_Discard":
        return _DISCARD

    def reserve(self, k: int) -> None:
        """Make room for step k."""
        if k >= self.capacity:
            self._grow(2 * self.capacity)
        self.used = max(self.used, k + 1)

    def trimmed(self) -> dict[str, np.ndarray]:
        return {name: (a[:, :self.used] if self.trailing[name][2] else a[:self.used]).copy()
                for name, a in self.arrays.items()}


class _Discard(dict):
    """Stands in for the history arrays past ``history_steps``: every write is dropped."""

    class _Sink:
        def __setitem__(self, key, value) -> None:
            pass

    def __missing__(self, key):
        return self._Sink()


_DISCARD = _Discard()


class _RunState:
    """What each still-running run carries from step to step; ``keep`` drops finished runs."""

    def __init__(self, runs: int, scenario: Scenario, trackers: list[_BatchTracker], noise: list[Array],
                 jitter_rng: list[np.random.Generator]) -> None:
        self.live = np.arange(runs)                         # original indices of the running runs
        self.trackers, self.noise, self.jitter_rng = trackers, noise, jitter_rng
        self.xy = np.tile(np.asarray(scenario.robot.start, dtype=float), (runs, 1))
        self.heading = np.full(runs, float(scenario.robot_initial_heading))
        self.has_command = np.zeros(runs, dtype=bool)
        self.applied_from = np.full(runs, -1)               # step at which the command in force was computed
        self.pending: list[list] = []                        # [effect step per run, computed at, heading per run]

    def keep(self, mask: NDArray[np.bool_], commander: _BatchCommander) -> None:
        self.live = self.live[mask]
        self.xy, self.heading = self.xy[mask], self.heading[mask]
        self.has_command, self.applied_from = self.has_command[mask], self.applied_from[mask]
        self.noise = [draws[mask] for draws in self.noise]
        self.jitter_rng = [g for g, kept in zip(self.jitter_rng, mask) if kept]
        self.pending = [[effect[mask], at, heading[mask]] for effect, at, heading in self.pending]
        commander.issued = deque((stamp, heading[mask]) for stamp, heading in commander.issued)
        for tracker in self.trackers:
            tracker.keep(mask)
