"""``los_sweep``: a Monte Carlo sweep over every core, or over a dask cluster.

    los_sweep 6.3a 6.4 --runs 1000                      # a LocalCluster, one worker per core
    los_sweep 6.4 --estimator file default --fusion matrix scalar --delays 0 2 5
    los_sweep 6.3a --runs 10000 --scheduler tcp://10.0.0.5:8786   # an existing cluster
    los_sweep 6.3a --runs 200 --serial                  # in this process, the same numbers

The grid is every scenario x ``--estimator`` x ``--fusion`` rule x ``--delays`` n; each case
runs ``--runs`` seeds from ``--first-seed``, in chunks of ``--chunk`` seeds, one task each
(``los_observer.evaluation.sweep``; by default a case's runs spread over the workers, one
chunk each, at most 500 seeds). A run's numbers are the same bit for bit whatever the
chunks and wherever they run. It prints a markdown table of each case (capture rate and
time, miss distance, LOS deviation, each run's position RMSE of the fused and centralised
target track and of the fused robot track, averaged over runs) with the command, the date and
the machine above it; ``--json PATH`` writes the same numbers and every run's. Progress goes
to stderr, a line per finished chunk (``--quiet``: none).

Exit status: 0 done, 2 invalid input (one line on stderr: an unknown scenario, a bad file
naming its key, a bad option), 3 the cluster could not be used (one line: ``--scheduler``
unreachable, or no worker joined it).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from dataclasses import dataclass
from pathlib import Path

from los_interfaces_py import scenario as scenarios
from los_observer.evaluation import sweep as engine
from los_observer.evaluation.cases import (
    ESTIMATORS,
    SKIP_SECONDS,
    EvaluationInputError,
    OneLineParser,
    load_scenarios,
)
from los_observer.evaluation.summaries import SweepSummary, to_json
from los_observer.reporting import command_line, fmt, header, markdown_table

PROG = "los_sweep"
COLUMNS = (
    "scenario",
    "estimator",
    "fusion",
    "n",
    "predictor",
    "runs",
    "capture rate",
    "capture time mean [s]",
    "miss distance mean [m]",
    "LOS dev rms [m]",
    "LOS dev max [m]",
    "target RMSE fused [m]",
    "target RMSE centralised [m]",
    "robot RMSE fused [m]",
    "law saturated",
)
NOTE = (
    f"LOS dev rms: the mean over runs of each run's rms distance from the line observer-target "
    f"before its capture; LOS dev max: the largest over all runs. RMSE: each run's position "
    f"RMSE from t = {SKIP_SECONDS:g} s over its recorded steps, averaged over runs. Law "
    f"saturated: the fraction of steps where the LOS law clipped its argument."
)


@dataclass(frozen=True)
class Options:
    """One sweep, resolved from the command line."""

    cases: list[engine.Case]
    runs: int
    first_seed: int
    chunk: int | None  # None: engine.auto_chunk
    workers: int
    scheduler: str | None
    serial: bool
    quiet: bool
    json: Path | None
    command: str


def build_parser() -> argparse.ArgumentParser:
    parser = OneLineParser(allow_abbrev=False, prog=PROG, description=__doc__.split("\n")[0])
    add = parser.add_argument
    add("scenarios", nargs="+", metavar="SCENARIO", help="bundled scenario names or YAML files")
    add("--runs", type=int, default=200, help="Monte Carlo runs per case (default 200)")
    add("--first-seed", type=int, default=0, help="the runs' first seed (default 0)")
    add("--estimator", nargs="+", choices=ESTIMATORS, default=["file"], help="default: file")
    add("--fusion", nargs="+", choices=scenarios.FUSION_RULES, help="default: the estimator's")
    add("--delays", type=int, nargs="+", metavar="N", help="delays n [samples]; default: files'")
    add("--no-predictor", action="store_true", help="run the delays without the predictor")
    add(
        "--chunk", type=int, help="seeds per task; default: a case's runs over the workers, <= 500"
    )
    add("--workers", type=int, default=os.cpu_count() or 1, help="LocalCluster worker processes")
    where = parser.add_mutually_exclusive_group()
    where.add_argument("--scheduler", metavar="ADDRESS", help="an existing dask scheduler")
    where.add_argument("--serial", action="store_true", help="in this process, no dask")
    add("--json", type=Path, metavar="PATH", help="also write the numbers, every run's, here")
    add("--quiet", action="store_true", help="no progress lines on stderr")
    return parser


def options_from(args: argparse.Namespace, argv: list[str] | None) -> Options:
    """Check the options and build the grid (EvaluationInputError, ScenarioError)."""
    for name, least in (("runs", 1), ("first_seed", 0), ("chunk", 1), ("workers", 1)):
        if getattr(args, name) is not None and getattr(args, name) < least:
            option = "--" + name.replace("_", "-")
            raise EvaluationInputError(f"{option} must be >= {least}, got {getattr(args, name)}")
    if args.delays is not None and any(n < 0 for n in args.delays):
        raise EvaluationInputError(f"--delays: every n must be >= 0, got {args.delays}")
    if args.json is not None and args.json.is_dir():
        raise EvaluationInputError(f"--json: {args.json} is a folder")
    cases = engine.grid(
        load_scenarios(args.scenarios),
        tuple(dict.fromkeys(args.estimator)),
        tuple(dict.fromkeys(args.fusion)) if args.fusion else (None,),
        tuple(dict.fromkeys(args.delays)) if args.delays else (None,),
        False if args.no_predictor else None,
    )
    return Options(
        cases=cases,
        runs=args.runs,
        first_seed=args.first_seed,
        chunk=args.chunk,
        workers=args.workers,
        scheduler=args.scheduler,
        serial=args.serial,
        quiet=args.quiet,
        json=args.json,
        command=command_line(PROG, argv),
    )


def progress_line(cases: list[engine.Case], started: float) -> engine.Progress:
    """A line on stderr per finished chunk: how many, which, the time so far."""

    def show(done: int, total: int, task: engine.Task) -> None:
        seeds = f"seeds {task.seeds[0]} .. {task.seeds[-1]}"
        print(
            f"{PROG}: chunk {done}/{total} done ({cases[task.case].label()}, {seeds}), "
            f"{time.perf_counter() - started:.1f} s",
            file=sys.stderr,
            flush=True,
        )

    return show


@dataclass(frozen=True)
class Outcome:
    records: list[engine.RunRecords]  # per case
    where: str  # where the tasks ran, in words
    chunk: int  # seeds per task
    took: float  # [s] wall time, the cluster's start included


def execute(options: Options) -> Outcome:
    """Run the sweep where the options say."""
    started = time.perf_counter()
    progress = None if options.quiet else progress_line(options.cases, started)
    if options.serial:
        chunk = options.chunk or engine.auto_chunk(options.runs, 1)
        records = engine.sweep(
            options.cases, options.runs, options.first_seed, chunk, None, progress
        )
        return Outcome(records, engine.describe(None), chunk, time.perf_counter() - started)
    with engine.cluster_client(options.scheduler, options.workers) as client:
        where = engine.describe(client, options.scheduler)
        chunk = options.chunk or engine.auto_chunk(options.runs, engine.threads(client))
        records = engine.sweep(
            options.cases, options.runs, options.first_seed, chunk, client, progress
        )
    return Outcome(records, where, chunk, time.perf_counter() - started)


def case_row(case: engine.Case, summary: SweepSummary) -> list[object]:
    return [
        case.scenario.name,
        case.estimator,
        case.scenario.estimation.fusion,
        case.delay,
        "yes" if case.uses_predictor else "no",
        summary.runs,
        fmt(summary.capture_rate),
        fmt(summary.capture_time_mean, 2),
        fmt(summary.miss_distance_mean),
        fmt(summary.los_deviation_rms),
        fmt(summary.los_deviation_max),
        fmt(summary.target_fused_rmse_mean),
        fmt(summary.target_centralised_rmse_mean),
        fmt(summary.robot_fused_rmse_mean),
        fmt(summary.saturated_fraction),
    ]


def render(options: Options, outcome: Outcome) -> str:
    names = ", ".join(dict.fromkeys(c.scenario.name for c in options.cases))
    tasks = len(engine.plan(options.cases, options.runs, options.first_seed, outcome.chunk))
    summaries = [r.summary() for r in outcome.records]
    rows = [case_row(c, s) for c, s in zip(options.cases, summaries, strict=True)]
    return (
        header(f"Monte Carlo sweep: {names}", options.command)
        + f"\n{len(options.cases)} cases of {options.runs} runs, seeds {options.first_seed} .. "
        f"{options.first_seed + options.runs - 1}, in chunks of {outcome.chunk} seeds "
        f"({tasks} tasks), {outcome.where}; took {outcome.took:.1f} s.\n\n"
        + markdown_table(COLUMNS, rows)
        + f"\n\n{NOTE}\n"
    )


def write_json(path: Path, options: Options, outcome: Outcome, text: str) -> None:
    cases = [
        {"case": c.label(), **r.summary().to_json(), "per_run": r.per_run()}
        for c, r in zip(options.cases, outcome.records, strict=True)
    ]
    path.parent.mkdir(parents=True, exist_ok=True)
    data = {
        "command": options.command,
        "report": text,
        "chunk": outcome.chunk,
        "took_s": outcome.took,
        "cases": cases,
    }
    path.write_text(json.dumps(to_json(data), indent=2))


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        options = options_from(args, argv)
    except (EvaluationInputError, scenarios.ScenarioError, OSError) as error:
        print(f"{PROG}: error: {error}", file=sys.stderr)
        return 2
    try:
        outcome = execute(options)
    except (EvaluationInputError, engine.ClusterError) as error:  # a bad or useless address
        print(f"{PROG}: error: {error}", file=sys.stderr)
        return 2 if isinstance(error, EvaluationInputError) else 3
    text = render(options, outcome)
    print(text)
    if options.json is not None:
        write_json(options.json, options, outcome, text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
