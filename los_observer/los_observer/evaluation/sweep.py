"""Monte Carlo sweeps on every core and past one machine (pure: numpy, the batched simulator;
dask only where a cluster is asked for).

A sweep is a grid of cases (``grid``: scenario x estimator x fusion rule x delay), each of R
runs on the seeds first_seed .. first_seed + R - 1. The runs of a case are split into chunks
of seeds (``plan``); each chunk is one task (``run_chunk``): ``simulate_batch`` of its seeds
and each run's numbers (``RunRecords``). ``sweep`` runs the tasks in this process
(``client=None``) or on a dask.distributed cluster (``cluster_client``: a LocalCluster of one
single-threaded worker process per core, or the scheduler at an address), and puts the
records of each case back in seed order, whichever task finished first.

**The same numbers, whatever the chunks.** Every run draws its noise from its own seed (each
sensor from default_rng(sensor_seed(sensor seed, run seed)), the link's jitter from
default_rng([run seed, link seed])), and the tasks run the batch ``paired``: no run is
computed alone, so its arithmetic does not depend on the runs that share its batch (numpy
multiplies a single row through another BLAS kernel than several rows; see
``simulate_batch``). A run's records are therefore the same, bit for bit, in a chunk of 1,
of 3 or of all the runs, serially or on any number of workers, provided every worker has the
same numpy on the same kind of CPU.
"""

from __future__ import annotations

import logging
import math
import os
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import asdict, dataclass, fields
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from los_interfaces_py.scenario import Scenario
from los_observer.evaluation.cases import (
    EvaluationInputError,
    history_steps,
    skip_steps,
    with_estimator,
)
from los_observer.evaluation.estimation import guidance_summary
from los_observer.evaluation.summaries import SweepSummary, to_json
from los_observer.simulation.batch import BatchResult, simulate_batch
from los_observer.simulation.metrics import position_rmse

if TYPE_CHECKING:
    from distributed import Client

Array = NDArray[np.float64]
MAX_CHUNK = 500  # seeds per task at most: a task holds its runs' history (6.3a: ~1 MB a run)
CONNECT_TIMEOUT = 30.0  # [s] to reach a --scheduler and for its first worker
#: Each run's position RMSE of an estimate from t = SKIP_SECONDS (``RunRecords.of``).
RMSE_FIELDS = ("target_fused_rmse", "target_centralised_rmse", "robot_fused_rmse")
#: The per-run numbers a BatchResult holds; with RMSE_FIELDS the (M,) floats of RunRecords.
RESULT_FIELDS = ("capture_time", "miss_distance", "los_deviation_rms", "los_deviation_max")
PER_RUN_FIELDS = RESULT_FIELDS + RMSE_FIELDS


@dataclass(frozen=True)
class Case:
    """One cell of the grid: the scenario as run (estimator and fusion applied) and the
    delay override (None: the file's)."""

    scenario: Scenario
    estimator: str  # the --estimator that chose the estimation (file, paper, default)
    delay_steps: int | None = None
    predictor: bool | None = None

    @property
    def delay(self) -> int:
        return self.scenario.delay.steps if self.delay_steps is None else self.delay_steps

    @property
    def uses_predictor(self) -> bool:
        return self.scenario.delay.predictor if self.predictor is None else self.predictor

    def label(self) -> str:
        return (
            f"{self.scenario.name} {self.estimator} {self.scenario.estimation.fusion} "
            f"n={self.delay}{'' if self.uses_predictor or not self.delay else ' no predictor'}"
        )


def grid(
    scenarios: Sequence[Scenario],
    estimators: Sequence[str] = ("file",),
    rules: Sequence[str | None] = (None,),
    delays: Sequence[int | None] = (None,),
    predictor: bool | None = None,
) -> list[Case]:
    """Every scenario x estimator x fusion rule (None: the estimator's) x delay (None: the
    file's), in that order."""
    cases = []
    for base in scenarios:
        for estimator in estimators:
            chosen = with_estimator(base, estimator)
            for rule in rules:
                scenario = chosen if rule is None else chosen.with_estimation(fusion=rule)
                cases += [Case(scenario, estimator, n, predictor) for n in delays]
    return cases


@dataclass(frozen=True)
class Task:
    """One chunk: seeds of one case."""

    case: int  # index into the cases
    seeds: tuple[int, ...]


def auto_chunk(runs: int, workers: int) -> int:
    """Seeds per task unless chosen: a case's runs over the workers, one chunk each, at most
    ``MAX_CHUNK``. Numpy's cost of a step is mostly per operation, shared by the runs of a
    batch, so few large chunks beat many small ones (docs/evaluation.md, "Sweeps")."""
    return max(1, min(MAX_CHUNK, math.ceil(runs / max(workers, 1))))


def threads(client: Client | None) -> int:
    """The worker threads of the client's cluster (1: this process)."""
    if client is None:
        return 1
    workers = client.scheduler_info().get("workers", {}).values()
    return max(1, sum(int(w.get("nthreads", 0)) for w in workers))


def plan(cases: Sequence[Case], runs: int, first_seed: int, chunk: int) -> list[Task]:
    """The tasks: each case's seeds first_seed .. first_seed + runs - 1 in chunks of
    ``chunk`` (the last one shorter)."""
    seeds = range(first_seed, first_seed + runs)
    starts = range(0, runs, chunk)
    return [Task(c, tuple(seeds[i : i + chunk])) for c in range(len(cases)) for i in starts]


@dataclass(frozen=True)
class RunRecords:
    """Per run of some runs of one case, in seed order: what a task returns."""

    seeds: NDArray[np.int64]
    captured: NDArray[np.bool_]
    capture_time: Array  # NaN when not captured
    miss_distance: Array
    los_deviation_rms: Array
    los_deviation_max: Array
    target_fused_rmse: Array  # each run's position RMSE from t = SKIP_SECONDS (RMSE_FIELDS)
    target_centralised_rmse: Array
    robot_fused_rmse: Array
    saturated: NDArray[np.bool_]  # (M, K) the law clipped its argument at step k
    active: NDArray[np.bool_]  # (M, K) the run recorded step k

    @classmethod
    def of(cls, result: BatchResult, skip: int) -> RunRecords:
        """The records of a batch; each RMSE over the run's own recorded steps from ``skip``
        (the same steps whichever runs shared its batch)."""
        h = result.history
        rmse = np.full((len(RMSE_FIELDS), result.runs), np.nan)
        for m in range(result.runs):
            steps = np.flatnonzero(h.active[m])
            steps = steps[steps >= skip]
            truth = h.target_true[steps]
            rmse[0, m] = position_rmse(h.target.fused[m, steps], truth)
            rmse[1, m] = position_rmse(h.target.centralised[m, steps], truth)
            rmse[2, m] = position_rmse(h.robot.fused[m, steps], h.robot_true[m, steps])
        return cls(
            seeds=np.asarray(result.run_seeds, dtype=np.int64),
            captured=np.asarray(result.captured, dtype=bool),
            saturated=np.asarray(h.saturated, dtype=bool),
            active=np.asarray(h.active, dtype=bool),
            **{n: np.asarray(getattr(result, n), dtype=float) for n in RESULT_FIELDS},
            **dict(zip(RMSE_FIELDS, rmse, strict=True)),
        )

    @classmethod
    def concatenate(cls, parts: Sequence[RunRecords]) -> RunRecords:
        """The runs of ``parts`` one after the other; the step flags padded with False to the
        longest history (a batch records steps until its last run stops)."""
        steps = max(p.active.shape[1] for p in parts)

        def padded(a: NDArray[np.bool_]) -> NDArray[np.bool_]:
            return np.pad(a, ((0, 0), (0, steps - a.shape[1])), constant_values=False)

        joined: dict[str, Any] = {
            f.name: np.concatenate(
                [padded(a) if a.ndim == 2 else a for a in (getattr(p, f.name) for p in parts)]
            )
            for f in fields(cls)
        }
        return cls(**joined)

    def per_run(self) -> dict[str, Any]:
        """The (M,) fields as lists: the JSON of each run's numbers (``los_sweep --json``)."""
        return to_json({n: getattr(self, n) for n in ("seeds", "captured", *PER_RUN_FIELDS)})

    def summary(self) -> SweepSummary:
        """``guidance_summary`` of the runs and the mean over runs of each run's RMSE."""
        guidance = guidance_summary(
            self.captured,
            self.capture_time,
            self.miss_distance,
            self.los_deviation_rms,
            self.los_deviation_max,
            self.saturated,
            self.active,
        )
        return SweepSummary(
            **asdict(guidance),
            target_fused_rmse_mean=_finite_mean(self.target_fused_rmse),
            target_centralised_rmse_mean=_finite_mean(self.target_centralised_rmse),
            robot_fused_rmse_mean=_finite_mean(self.robot_fused_rmse),
        )


def _finite_mean(values: Array) -> float | None:
    finite = values[np.isfinite(values)]
    return float(np.mean(finite)) if finite.size else None


def run_chunk(case: Case, seeds: Sequence[int]) -> RunRecords:
    """One task: the runs of ``seeds`` of ``case``, batched and paired (module doc)."""
    result = simulate_batch(
        case.scenario,
        list(seeds),
        delay_steps=case.delay_steps,
        predictor=case.predictor,
        history_steps=history_steps(case.scenario),
        paired=True,
    )
    return RunRecords.of(result, skip_steps(case.scenario))


Progress = Callable[[int, int, Task], None]  # (tasks done, tasks in all, the task just done)


def sweep(
    cases: Sequence[Case],
    runs: int,
    first_seed: int = 0,
    chunk: int | None = None,
    client: Client | None = None,
    progress: Progress | None = None,
) -> list[RunRecords]:
    """The records of every case (in the order of ``cases``), its runs in seed order; the
    tasks (``chunk`` seeds each, default ``auto_chunk``) in this process (``client`` None) or
    on the client's cluster."""
    chunk = chunk or auto_chunk(runs, threads(client))
    tasks = plan(cases, runs, first_seed, chunk)
    done = _serial(cases, tasks) if client is None else _on_cluster(client, cases, tasks)
    parts: list[RunRecords | None] = [None] * len(tasks)
    for finished, (index, records) in enumerate(done, start=1):
        parts[index] = records
        if progress is not None:
            progress(finished, len(tasks), tasks[index])
    return [
        RunRecords.concatenate([p for t, p in zip(tasks, parts) if t.case == c and p is not None])
        for c in range(len(cases))
    ]


def _serial(cases: Sequence[Case], tasks: Sequence[Task]) -> Iterator[tuple[int, RunRecords]]:
    for index, task in enumerate(tasks):
        yield index, run_chunk(cases[task.case], task.seeds)


def _on_cluster(
    client: Client, cases: Sequence[Case], tasks: Sequence[Task]
) -> Iterator[tuple[int, RunRecords]]:
    """The tasks' records as they finish (index into ``tasks``, records)."""
    from distributed import as_completed

    futures = {
        client.submit(run_chunk, cases[t.case], t.seeds, pure=False): i
        for i, t in enumerate(tasks)
    }
    for future, records in as_completed(futures, with_results=True):
        yield futures[future], records


class ClusterError(RuntimeError):
    """The cluster could not be reached or had no worker; the message says which."""


@contextmanager
def cluster_client(
    scheduler: str | None = None, workers: int | None = None, timeout: float = CONNECT_TIMEOUT
) -> Iterator[Client]:
    """A dask client: of the scheduler at ``scheduler`` (waiting up to ``timeout`` for it and
    for one worker; ``ClusterError`` if not, ``EvaluationInputError`` for what is not an
    address), or of a LocalCluster of ``workers`` (default: one per core) worker
    processes with one thread each, closed on exit."""
    from distributed import Client, LocalCluster

    if scheduler is None:
        environ = dict(os.environ)
        with LocalCluster(
            n_workers=workers or os.cpu_count() or 1,
            threads_per_worker=1,
            processes=True,
            dashboard_address="127.0.0.1:0",
            silence_logs=logging.ERROR,
        ) as cluster:
            _restore_environ(environ)
            with Client(cluster) as client:
                yield client
        return
    try:
        client = Client(scheduler, timeout=timeout)
    except ValueError as error:  # not an address
        raise EvaluationInputError(f"--scheduler {scheduler}: {error}") from error
    except (OSError, TimeoutError) as error:
        raise ClusterError(f"--scheduler {scheduler}: cannot connect ({error})") from error
    try:
        try:
            client.wait_for_workers(1, timeout=timeout)
        except TimeoutError as error:
            raise ClusterError(
                f"--scheduler {scheduler}: no worker joined within {timeout:g} s"
            ) from error
        yield client
    finally:
        client.close()


def _restore_environ(before: dict[str, str]) -> None:
    """Undo what dask's nanny set in this process's environment to spawn its workers (one
    thread for OpenMP, MKL and OpenBLAS, a malloc setting): it holds for the workers, not for
    this process, whose BLAS had started already (its machine line would report them)."""
    import dask

    for name in dask.config.get("distributed.nanny.pre-spawn-environ", {}):
        if name in before:
            os.environ[name] = before[name]
        else:
            os.environ.pop(name, None)


def describe(client: Client | None, scheduler: str | None = None) -> str:
    """Where the tasks ran, in words."""
    if client is None:
        return "serially in this process"
    workers = client.scheduler_info().get("workers", {})
    kind = f"on the dask scheduler {scheduler}" if scheduler else "on a dask LocalCluster"
    return f"{kind}: {len(workers)} worker processes, {threads(client)} threads in all"
