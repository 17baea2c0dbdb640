"""Monte Carlo runs of the offline simulator batched over runs: every array has a leading
runs axis M, and one numpy operation advances all runs by one step. ``simulate`` (one run)
is this loop with M = 1.

Per sample step k (t_k = k T_s): the target's true state from its motion model; each due
sensor's noisy [range, bearing] of target and robot (``noisy_range_bearing``, the sensor
node's function); the observer (``Observer``, the node's core) fuses them and commands;
the command acts n steps later (``effect_steps``); the robot moves by (27) (``advance``,
``turn_limited_heading``, the robot node's functions); capture is checked on the segment
between t_k and t_{k+1} (``closest_approach_batch``). Which filters have started, and when
commands exist, depends only on the sensors' report schedule, so it is the same for every
run; what differs per run is the noise, and through it the estimates, the commands and the
robot's path.

A run stops at its capture: ``BatchHistory.active[m, k]`` says whether run m recorded step
k. Beyond the paper, ``jitter`` adds the command link's uniform jitter (``effect_steps``), and
``corruptions`` replaces sensors' detections in intervals by plausible wrong values (the
range_sensor node's ``Corruptor``).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, replace
from typing import Any, cast

import numpy as np
from numpy.typing import NDArray

from los_interfaces_py.measurement import STATE_DIM, X, Y, range_bearing
from los_interfaces_py.scenario import Scenario
from los_observer.observer.core.commander import CommandBatch
from los_observer.observer.core.config import ObserverConfig
from los_observer.observer.core.observer import Observer, ObserverStep
from los_observer.simulation.capture import CaptureBatch
from los_observer.simulation.metrics import line_distance_batch
from los_robot_sim.core.kinematics import advance, turn_limited_heading
from los_target_sim.core.corruption import CorruptionError, CorruptionSpec, Corruptor
from los_target_sim.core.motion import TargetMotion, make_motion
from los_target_sim.core.sensor import noisy_range_bearing, sensor_seed

Array = NDArray[np.float64]
AnyArray = NDArray[Any]  # a history array of any dtype (flags or numbers)


@dataclass(frozen=True)
class TrackHistory:
    """One track's estimates per step, (M, K, ...) in a ``BatchHistory`` and (K, ...) in one
    run's ``simulation.offline.History``; NaN where a run had no value (a filter not started,
    a run over)."""

    local: Array  # (M, K, N, 4) each sensor's local EKF
    local_cov: Array  # (M, K, N, 4, 4)
    fused: Array  # (M, K, 4) the fusion (36)
    fused_cov: Array  # (M, K, 4, 4) (37)
    centralised: Array  # (M, K, 4) NaN without the centralised EKF
    centralised_cov: Array  # (M, K, 4, 4)
    weights: Array  # (M, K, N) the fusion weights
    in_fusion: Array | None = None  # (M, K, N) 1: the health monitor kept the sensor in

    def map(self, fn: Callable[[AnyArray], AnyArray]) -> TrackHistory:
        """Every array of the track through ``fn`` (``in_fusion`` None stays None)."""
        return TrackHistory(
            fn(self.local),
            fn(self.local_cov),
            fn(self.fused),
            fn(self.fused_cov),
            fn(self.centralised),
            fn(self.centralised_cov),
            fn(self.weights),
            None if self.in_fusion is None else fn(self.in_fusion),
        )

    def run(self, m: int, steps: int) -> TrackHistory:
        """Run m's first ``steps`` steps (K, ...)."""
        return self.map(lambda a: a[m, :steps])


#: The track histories a BatchHistory holds, by name (``getattr(history, track)``).
TRACKS = ("target", "robot")


@dataclass(frozen=True)
class BatchHistory:
    """Per step k of M runs; NaN where a run had no value (a filter not started, a run over)."""

    t: Array  # (K,) sample times t_k
    active: NDArray[np.bool_]  # (M, K) run m recorded step k (it had not captured before)
    target_true: Array  # (K, 4) [x, vx, y, vy], the same for every run
    robot_true: Array  # (M, K, 4)
    target: TrackHistory  # the target track's estimates
    robot: TrackHistory  # the robot track's estimates
    commanded_heading: Array  # (M, K) NaN before the first command
    applied_heading: Array  # (M, K) the heading the robot moved with (NaN: waiting)
    saturated: NDArray[np.bool_]  # (M, K) the law clipped its argument (Assumption 3.1)
    los_deviation: Array  # (M, K) distance of the robot from the line observer-target
    distance: Array  # (M, K) robot-target distance

    def truth(self, track: str) -> Array:
        """The true states (M, K, 4) of ``track`` ("target" or "robot")."""
        if track == "target":
            return np.broadcast_to(self.target_true, self.robot_true.shape)
        return self.robot_true

    def map(
        self, per_run: Callable[[AnyArray], AnyArray], shared: Callable[[AnyArray], AnyArray]
    ) -> BatchHistory:
        """Every array through ``per_run``, those without a runs axis (``t``, ``target_true``)
        through ``shared``."""
        return BatchHistory(
            t=shared(self.t),
            active=per_run(self.active),
            target_true=shared(self.target_true),
            robot_true=per_run(self.robot_true),
            target=self.target.map(per_run),
            robot=self.robot.map(per_run),
            commanded_heading=per_run(self.commanded_heading),
            applied_heading=per_run(self.applied_heading),
            saturated=per_run(self.saturated),
            los_deviation=per_run(self.los_deviation),
            distance=per_run(self.distance),
        )


@dataclass(frozen=True)
class BatchResult:
    scenario: Scenario  # as run (delay overrides applied)
    run_seeds: tuple[int | None, ...]
    sensor_names: tuple[str, ...]
    captured: NDArray[np.bool_]  # (M,)
    capture_time: Array  # (M,) NaN when not captured
    miss_distance: Array  # (M,) closest approach [m]
    los_deviation_rms: Array  # (M,) over the steps before the capture
    los_deviation_max: Array  # (M,)
    history: BatchHistory

    @property
    def runs(self) -> int:
        return len(self.run_seeds)


def effect_steps(
    k: int, delay_steps: int, predictor: bool, jitter_draw: Array, sample_time: float
) -> NDArray[np.int64]:
    """The step at which the command computed at step k acts, per run, with link jitter.

    The graph's link delays a command by (n - 1) T_s + u, u ~ U(-J, J); the robot applies it
    at its first tick after it arrived (an arrival right after a tick waits for the next),
    and with the predictor never before its stamp t_{k+n}; without the predictor never
    before t_{k+1}. With u = 0 this is k + n, the delay ``simulate`` models.
    """
    n = delay_steps
    arrival_tick = k + n + np.floor(jitter_draw / sample_time).astype(np.int64)
    earliest = k + n if predictor else k + 1
    return (
        np.maximum(arrival_tick, earliest)
        if n > 0
        else np.full(jitter_draw.shape, k + n, dtype=np.int64)
    )


class _SensorNoise:
    """Per sensor, the standard normals (2 objects, 2) of each report that every run's
    RangeBearingSensor draws, in its order (target then robot at every report), drawn in
    blocks of ``BLOCK`` reports as the runs reach them: a generator's draws in blocks are its
    draws at once, bit for bit, and runs that stop early never draw the rest."""

    BLOCK = 256

    def __init__(self, scenario: Scenario, run_seeds: Sequence[int | None]) -> None:
        self.generators = [
            [np.random.default_rng(sensor_seed(spec.seed, s)) for s in run_seeds]
            for spec in scenario.sensors
        ]
        self.blocks: list[list[Array]] = [[] for _ in scenario.sensors]

    def draw(self, i: int, report: int) -> Array:
        """(M, 2, 2): sensor i's normals of its report ``report`` for every running run."""
        block, within = divmod(report, self.BLOCK)
        blocks = self.blocks[i]
        while len(blocks) <= block:
            blocks.append(
                np.stack([g.standard_normal((self.BLOCK, 2, 2)) for g in self.generators[i]])
            )
        return blocks[block][:, within]

    def keep(self, mask: NDArray[np.bool_]) -> None:
        self.generators = [[g for g, kept in zip(gs, mask) if kept] for gs in self.generators]
        self.blocks = [[b[mask] for b in blocks] for blocks in self.blocks]


class _Runs:
    """What the still-running runs carry from step to step; ``keep`` drops finished runs."""

    def __init__(
        self,
        scenario: Scenario,
        seeds: tuple[int | None, ...],
        with_centralised: bool,
        link_seed: int,
        corruptions: Mapping[str, CorruptionSpec] | None = None,
    ) -> None:
        runs = len(seeds)
        self.scenario = scenario
        self.live = np.arange(runs)  # original indices of the running runs
        self.whole = True  # live is still arange(runs): its rows are a slice
        self.observer = Observer(ObserverConfig.from_scenario(scenario), with_centralised, runs)
        self.noise = _SensorNoise(scenario, seeds)
        self.jitter_rng = [
            np.random.default_rng([0 if s is None else int(s), int(link_seed)]) for s in seeds
        ]
        self.xy = np.tile(np.asarray(scenario.robot.start, dtype=float), (runs, 1))
        self.heading = np.full(runs, float(scenario.robot_initial_heading))
        self.has_command = np.zeros(runs, dtype=bool)
        self.applied_from = np.full(runs, -1)  # step at which the command in force was computed
        self.pending: list[list] = []  # [effect step per run, computed at, heading per run]
        self.periods = [scenario.sensor_period_steps(s) for s in scenario.sensors]
        self.corruptors = _corruptors(scenario, seeds, corruptions or {})

    @property
    def rows(self) -> slice | NDArray[np.int64]:
        """What selects the running runs' rows of the history: ``live``, as a slice while
        that is every run (a slice writes without fancy indexing)."""
        return slice(0, len(self.live)) if self.whole else self.live

    def keep(self, mask: NDArray[np.bool_]) -> None:
        self.live, self.whole = self.live[mask], False
        self.xy, self.heading = self.xy[mask], self.heading[mask]
        self.has_command, self.applied_from = self.has_command[mask], self.applied_from[mask]
        self.noise.keep(mask)
        for corruptor in self.corruptors.values():
            corruptor.keep(mask)
        self.jitter_rng = [g for g, kept in zip(self.jitter_rng, mask) if kept]
        self.pending = [[effect[mask], at, heading[mask]] for effect, at, heading in self.pending]
        self.observer.keep(mask)

    def robot_true(self) -> Array:
        """[x, vx, y, vy] (M, 4) of the robots; speed 0 until the first command."""
        speed = np.where(self.has_command, float(self.scenario.robot.speed), 0.0)
        return np.stack(
            [
                self.xy[:, 0],
                speed * np.cos(self.heading),
                self.xy[:, 1],
                speed * np.sin(self.heading),
            ],
            axis=1,
        )


def _detections(
    runs: _Runs, k: int, target_true: Array, periods: list[int]
) -> tuple[Array, Array, NDArray[np.bool_]]:
    """(z_target, z_robot (M, N, 2), reported (N,)) of step k."""
    scenario, m = runs.scenario, len(runs.live)
    n = len(scenario.sensors)
    reported = np.array([k % period == 0 for period in periods])
    z_target, z_robot = np.zeros((m, n, 2)), np.zeros((m, n, 2))
    for i, spec in enumerate(scenario.sensors):
        if reported[i]:
            draw = runs.noise.draw(i, k // periods[i])
            truth = np.broadcast_to(range_bearing(target_true[[X, Y]], spec.position), (m, 2))
            z_target[:, i] = noisy_range_bearing(
                truth, draw[:, 0], spec.sigma_range, spec.sigma_bearing
            )
            z_robot[:, i] = noisy_range_bearing(
                range_bearing(runs.xy, spec.position),
                draw[:, 1],
                spec.sigma_range,
                spec.sigma_bearing,
            )
            if i in runs.corruptors:
                clean = np.stack([z_target[:, i], z_robot[:, i]], axis=1)
                published = runs.corruptors[i].apply(k, clean)
                z_target[:, i], z_robot[:, i] = published[:, 0], published[:, 1]
    return z_target, z_robot, reported


def _corruptors(
    scenario: Scenario, seeds: tuple[int | None, ...], corruptions: Mapping[str, CorruptionSpec]
) -> dict[int, Corruptor]:
    """Sensor index -> its Corruptor, seeded per run as the range_sensor node seeds it."""
    names = [s.name for s in scenario.sensors]
    unknown = sorted(set(corruptions) - set(names))
    if unknown:
        raise CorruptionError(
            f"corruptions: no sensor {unknown[0]!r} in scenario {scenario.name} "
            f"(sensors: {', '.join(names)})"
        )
    corruptors = {}
    for name, spec in corruptions.items():
        i = names.index(name)
        run_seeds = [sensor_seed(scenario.sensors[i].seed, s) for s in seeds]
        corruptors[i] = Corruptor(spec, scenario.sample_time, run_seeds)
    return corruptors


def _command(
    runs: _Runs, t: float, target_true: Array, robot_true: Array, step: ObserverStep[CommandBatch]
) -> tuple[Array, NDArray[np.bool_]] | None:
    """(heading, saturated) (M,) that the observer commands at t, or None (no estimate yet)."""
    batch = step.command
    if runs.scenario.guidance.source == "truth":
        m = len(runs.live)
        commander = runs.observer.commander
        state, cov = commander.target_models.embed_start(
            np.broadcast_to(target_true, (m, STATE_DIM)), np.zeros((m, STATE_DIM, STATE_DIM))
        )
        batch = commander.command(t, state, np.zeros_like(cov), robot_true)
    return None if batch is None else (batch.guidance.heading, batch.guidance.saturated)


def _apply_due(runs: _Runs, k: int) -> None:
    """Apply what is due, oldest first: per run the newest due command is in force; an older
    one that becomes due after a newer one acted is superseded."""
    robot, ts = runs.scenario.robot, runs.scenario.sample_time
    for effect, computed_at, command_heading in runs.pending:
        apply = (effect <= k) & (computed_at > runs.applied_from)
        if apply.any():
            new_heading = turn_limited_heading(
                runs.heading, command_heading, robot.max_turn_rate, ts, runs.has_command
            )
            runs.heading = np.where(apply, new_heading, runs.heading)
            runs.applied_from = np.where(apply, computed_at, runs.applied_from)
            runs.has_command = runs.has_command | apply
    runs.pending = [
        entry
        for entry in runs.pending
        if not np.all((entry[0] <= k) | (runs.applied_from >= entry[1]))
    ]


def _record(
    rows: BatchHistory, runs: _Runs, k: int, step: ObserverStep[CommandBatch], target_xy: Array
) -> None:
    live = runs.rows
    for track, estimate in ((rows.target, step.target), (rows.robot, step.robot)):
        if estimate is None:
            continue
        track.local[live, k] = estimate.local_states
        track.local_cov[live, k] = estimate.local_covariances
        track.fused[live, k] = estimate.fused_state
        track.fused_cov[live, k] = estimate.fused_covariance
        if estimate.centralised_state is not None:
            track.centralised[live, k] = estimate.centralised_state
            track.centralised_cov[live, k] = estimate.centralised_covariance
        track.weights[live, k] = estimate.weights
        if estimate.in_fusion is not None and track.in_fusion is not None:
            track.in_fusion[live, k] = estimate.in_fusion
    rows.applied_heading[live, k] = np.where(runs.has_command, runs.heading, np.nan)
    rows.los_deviation[live, k] = line_distance_batch(runs.scenario.observer, target_xy, runs.xy)
    rows.distance[live, k] = np.linalg.norm(target_xy - runs.xy, axis=1)


def _advance_and_capture(
    runs: _Runs, capture: CaptureBatch, t: float, next_target_xy: Array
) -> NDArray[np.bool_]:
    """Move the robots one step and test capture on the segment to t_{k+1}; returns which of
    the running runs captured."""
    scenario = runs.scenario
    speed = np.where(runs.has_command, float(scenario.robot.speed), 0.0)
    runs.xy = advance(runs.xy, runs.heading, speed, scenario.sample_time)
    now, _ = capture.add(t + scenario.sample_time, next_target_xy, runs.xy, runs.live)
    return now


def _with_delay(scenario: Scenario, delay_steps: int | None, predictor: bool | None) -> Scenario:
    if delay_steps is None and predictor is None:
        return scenario
    return replace(
        scenario,
        delay=replace(
            scenario.delay,
            steps=scenario.delay.steps if delay_steps is None else int(delay_steps),
            predictor=scenario.delay.predictor if predictor is None else bool(predictor),
        ),
    )


def _step(
    runs: _Runs,
    rows: BatchHistory,
    capture: CaptureBatch,
    k: int,
    jitter: float,
    motion,
    sink: int | None = None,
) -> None:
    """One sample step of every running run (``sink``: see ``_kept``)."""
    scenario = runs.scenario
    t, ts, live = k * scenario.sample_time, scenario.sample_time, runs.rows
    rows.active[live, k] = True
    target_true = motion.state(t).as_state_vector()
    rows.target_true[k] = target_true
    robot_true = runs.robot_true()
    rows.robot_true[live, k] = robot_true
    z_target, z_robot, reported = _detections(runs, k, target_true, runs.periods)
    step = runs.observer.step(t, z_target, z_robot, reported, reported)
    commanded = _command(runs, t, target_true, robot_true, step)
    if commanded is not None:
        n_delay, m = scenario.delay.steps, len(runs.live)
        u = (
            np.array([g.uniform(-jitter, jitter) for g in runs.jitter_rng])
            if jitter > 0.0 and n_delay > 0
            else np.zeros(m)
        )
        runs.pending.append(
            [effect_steps(k, n_delay, scenario.delay.predictor, u, ts), k, commanded[0]]
        )
        rows.commanded_heading[live, k], rows.saturated[live, k] = commanded
    _apply_due(runs, k)
    target_xy = target_true[[X, Y]]
    _record(rows, runs, k, step, target_xy)
    if k == 0:
        capture.add(t, target_xy, runs.xy, runs.live)
    now = _advance_and_capture(runs, capture, t, motion.state(t + ts).as_state_vector()[[X, Y]])
    if now.any():
        runs.keep(_kept(runs, now, sink))


def _kept(runs: _Runs, now: NDArray[np.bool_], sink: int | None) -> NDArray[np.bool_]:
    """Which rows go on after the captures ``now``. With a ``sink`` row (``paired``), one run
    never goes on alone: when one real run would be left, a row that stops now goes along as
    a passenger, recorded into the sink row (dropped from the result), until the real run
    stops too."""
    keep = ~now
    if sink is None:
        return keep
    keep &= runs.live != sink  # the passenger goes along only while it is needed
    if keep.sum() == 1 and len(keep) >= 2:
        passenger = int(np.flatnonzero(~keep)[0])
        keep[passenger] = True
        runs.live[passenger] = sink
    return keep


def simulate_batch(
    scenario: Scenario,
    run_seeds: Sequence[int | None],
    delay_steps: int | None = None,
    predictor: bool | None = None,
    with_centralised: bool = True,
    jitter: float = 0.0,
    link_seed: int = 0,
    history_steps: int | None = None,
    corruptions: Mapping[str, CorruptionSpec] | None = None,
    paired: bool = False,
) -> BatchResult:
    """The offline simulation for every seed of ``run_seeds`` at once.

    ``history_steps`` limits the recorded history to the first steps (default: all); the runs
    still go on to the scenario's duration, and the capture numbers cover all of it. (A run
    that misses never stops before the duration: recording it to the end would hold M x K
    covariances for the sake of a few runs.)

    ``jitter`` [s] adds the command link's uniform jitter U(-jitter, jitter) to each command's
    delay (``effect_steps``), drawn per run from default_rng([run seed, link_seed]); 0 gives
    the paper's delay of exactly n steps. Runs that have captured drop out of the arrays (the
    work per step follows the runs still going).

    ``corruptions`` (sensor name -> ``CorruptionSpec``) replaces those sensors' detections in
    the spec's intervals as the range_sensor node does (``Corruptor``, seeded per run alike).

    ``paired`` makes each run's numbers independent of how many runs share the batch, bit for
    bit: numpy multiplies a (1, d) row by a (d, d) matrix through BLAS's matrix-vector
    kernel and (M >= 2, d) rows through its matrix-matrix one, which round differently. So no
    run is ever computed alone: a single seed runs with a twin, and the last run still going
    keeps a finished one alongside (``_kept``); their extra rows are left out of the result.
    A study split into chunks of seeds then gives every run the numbers it gets unsplit.
    Without it (the default) one run is computed as the node and ``simulate`` compute it.
    """
    scenario = _with_delay(scenario, delay_steps, predictor)
    if jitter < 0 or not math.isfinite(jitter):
        raise ValueError(f"jitter must be finite and >= 0, got {jitter!r}")
    seeds = tuple(run_seeds)
    sink = len(seeds) if paired and seeds else None  # the extra row of twins and passengers
    rows_seeds = seeds + seeds[-1:] if sink is not None and len(seeds) == 1 else seeds
    runs = _Runs(scenario, rows_seeds, with_centralised, link_seed, corruptions)
    width = len(seeds) + (sink is not None)
    motion = make_motion(scenario.target.motion)
    history_limit = None if history_steps is None else max(int(history_steps), 1)
    recorded = min(scenario.steps, history_limit or scenario.steps)
    buffers = _HistoryBuffers(
        width, len(scenario.sensors), capacity=min(recorded, 256), limit=recorded
    )
    capture = CaptureBatch(scenario.observer, scenario.capture_radius, width)
    _run_steps(scenario, runs, buffers, capture, jitter, motion, sink, history_limit)
    return _result(scenario, seeds, buffers, capture)


def _run_steps(
    scenario: Scenario,
    runs: _Runs,
    buffers: _HistoryBuffers,
    capture: CaptureBatch,
    jitter: float,
    motion: TargetMotion,
    sink: int | None,
    history_limit: int | None,
) -> None:
    """Step every run still going to the scenario's duration, recording the first steps."""
    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
        for k in range(scenario.steps):
            if not len(runs.live):
                break
            if history_limit is None or k < history_limit:
                buffers.reserve(k)
                rows = buffers.arrays
            else:
                rows = buffers.discard
            _step(runs, rows, capture, k, jitter, motion, sink)


def _result(
    scenario: Scenario,
    seeds: tuple[int | None, ...],
    buffers: _HistoryBuffers,
    capture: CaptureBatch,
) -> BatchResult:
    t = np.asarray(np.arange(buffers.used) * scenario.sample_time, dtype=np.float64)  # no copy
    m = len(seeds)  # the rows of the seeds; a paired batch's sink row after them is dropped
    history = replace(buffers.trimmed(m), t=t)
    return BatchResult(
        scenario=scenario,
        run_seeds=seeds,
        sensor_names=tuple(s.name for s in scenario.sensors),
        captured=capture.captured[:m],
        capture_time=capture.capture_time[:m],
        miss_distance=capture.miss_distance[:m],
        los_deviation_rms=capture.los_deviation_rms[:m],
        los_deviation_max=capture.los_deviation_max[:m],
        history=history,
    )


#: The history buffers' growth factor: each growth fills the new arrays and copies the old, so
#: few large steps cost less (6.3a's 600 steps of history: 256 -> 600, not 256 -> 512 -> 600).
GROWTH = 4


class _HistoryBuffers:
    """The BatchHistory arrays, grown along the steps axis as the runs go on (a study whose
    runs all capture early never holds the scenario's whole duration), to at most ``limit``
    steps (the steps recorded at most). The steps write into ``arrays``, a BatchHistory."""

    def __init__(self, runs: int, n_sensors: int, capacity: int, limit: int) -> None:
        self.runs, self.used, self.limit = runs, 0, max(limit, 1)
        self.capacity = max(capacity, 1)
        self.arrays = _blank(runs, n_sensors, self.capacity)

    def _grow(self, capacity: int) -> None:
        def per_run(old: AnyArray) -> AnyArray:
            array = np.full((old.shape[0], capacity, *old.shape[2:]), _fill(old), old.dtype)
            array[:, : old.shape[1]] = old
            return array

        def shared(old: AnyArray) -> AnyArray:
            array = np.full((capacity, *old.shape[1:]), _fill(old), old.dtype)
            array[: old.shape[0]] = old
            return array

        self.arrays = self.arrays.map(per_run, shared)
        self.capacity = capacity

    @property
    def discard(self) -> BatchHistory:
        return _DISCARD

    def reserve(self, k: int) -> None:
        """Make room for step k."""
        if k >= self.capacity:
            self._grow(max(min(GROWTH * self.capacity, self.limit), k + 1))
        self.used = max(self.used, k + 1)

    def trimmed(self, runs: int) -> BatchHistory:
        """The recorded steps of the first ``runs`` rows: the arrays themselves where they
        are all recorded (the buffers are not used after), else copies of their parts."""
        if self.used == self.capacity and runs == self.runs:
            return self.arrays
        used = self.used
        return self.arrays.map(lambda a: a[:runs, :used].copy(), lambda a: a[:used].copy())


def _fill(array: AnyArray) -> object:
    """What a history array holds where nothing was recorded: False for flags, else NaN."""
    return False if array.dtype == np.bool_ else np.nan


def _blank(runs: int, n_sensors: int, steps: int) -> BatchHistory:
    """A BatchHistory of ``steps`` unrecorded steps (NaN, flags False) of ``runs`` runs."""

    def full(*trailing: int, per_run: bool = True, flag: bool = False) -> AnyArray:
        lead = (runs, steps) if per_run else (steps,)
        return np.full(lead + trailing, False if flag else np.nan, bool if flag else float)

    vec, n = STATE_DIM, n_sensors

    def track() -> TrackHistory:
        return TrackHistory(
            local=full(n, vec),
            local_cov=full(n, vec, vec),
            fused=full(vec),
            fused_cov=full(vec, vec),
            centralised=full(vec),
            centralised_cov=full(vec, vec),
            weights=full(n),
            in_fusion=full(n),
        )

    return BatchHistory(
        t=full(per_run=False),
        active=full(flag=True),
        target_true=full(vec, per_run=False),
        robot_true=full(vec),
        target=track(),
        robot=track(),
        commanded_heading=full(),
        applied_heading=full(),
        saturated=full(flag=True),
        los_deviation=full(),
        distance=full(),
    )


class _Sink:
    """Stands in for a history array past ``history_steps``: every write is dropped."""

    def __setitem__(self, key: object, value: object) -> None:
        pass


def _discarding() -> BatchHistory:
    sink = cast(AnyArray, _Sink())
    track = TrackHistory(sink, sink, sink, sink, sink, sink, sink, sink)
    return BatchHistory(sink, sink, sink, sink, track, track, sink, sink, sink, sink, sink)


_DISCARD = _discarding()
