"""``los_evaluate``: the Monte Carlo evaluation of estimation and guidance, against the limits.

    los_evaluate                                  # the paper report, 200 runs per case
    los_evaluate 6.3a hard_zigzag my.yaml --estimator default --fusion matrix scalar
    los_evaluate 6.4 --delays 1 2 3 5 10 --runs 100 --out /tmp/eval
    los_evaluate runs/families/sharp --runs 100   # a folder: every *.yaml, a family table
    los_evaluate --quick                          # 50 runs per case, a smoke run
    los_evaluate --speed-only --no-plots          # the speed comparison alone

It runs the batched simulator (``los_observer.simulation.batch``) on seeds 0 .. runs-1 (or
from ``--first-seed``) and
prints, as markdown, then writes ``evaluation.md`` (or ``--markdown PATH``: when that file
holds the lines BEGIN_MARK and END_MARK, only the text between them is replaced),
``evaluation.json`` and the PNG plots into ``--out``. Every table has above it the command that
regenerates it, the date and the machine.

With scenarios (bundled names, ``los_offline_sim --list``, YAML files, or folders: every
``*.yaml`` in one, sorted by name with numbers by value), for each scenario and each
``--fusion`` rule:

1. goals: fused / centralised and fused / best local position RMSE, the average NEES of the
   fused and the centralised estimate (target 4 dof, robot position 2 dof) against the 95 %
   interval, fused RMSE / sqrt(PCRB), capture rate and time;
2. the LOS deviation with the predictor and without it at every ``--delays`` n > 0;
3. estimation per track and estimator (each local filter, the fusion, the centralised one);
4. guidance: no noise (the innovation gate off: noise-free sensors make the filters' noise
   floors fail any gate where the model does not follow the motion), the scenario as filed,
   each delay n with the predictor on and off, and the link's jitter (half the delay) at n = 2
   and 5;
5. with more than one scenario, last, the family table of each ``--fusion`` rule: the goals
   table's row of every scenario and a last row with the fraction of the scenarios that meet
   each goal (and whose every run captured), e.g. over a family of ``los_scenario generate``.

Without scenarios, the paper report: a speed comparison (1,000 runs of 6.3a batched in one
process and in chunks on a dask LocalCluster of ``--speed-workers`` processes, against the
per-run core looped), estimation on 6.3a and on 6.3a with equal sensors and a matched
process noise (``consistent_6_3a``), guidance on 6.4 and 6.3a.

``--estimator`` chooses what estimates: ``file`` (the default) what each scenario file says
(the paper's files pin the paper's estimator: scalar fusion, NCV models, no gate; a file that
says nothing gets the project's default), ``paper`` the paper's estimator on every scenario,
``default`` the project's default estimator (``Scenario.with_default_estimator``: matrix
fusion, IMM target, commanded robot, the gate on) with each file's own tuning of it.
``--fusion`` replaces the fusion rule of that estimator by each rule given, side by side.

Exit status: 0 done, 2 invalid input (one line on stderr: an unknown scenario name, a bad
file naming its key, a folder without a ``*.yaml`` file, a bad option).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from los_interfaces_py import scenario as scenarios
from los_observer.evaluation import estimation as evaluation
from los_observer.evaluation import lost_track, report, sweep
from los_observer.evaluation.cases import (
    ESTIMATORS,
    SKIP_SECONDS,
    EvaluationInputError,
    OneLineParser,
    load_scenarios,
    run,
    scenario_files,
    skip_steps,
    with_estimator,
)
from los_observer.evaluation.summaries import (
    EstimationCase,
    FamilySummary,
    GoalRow,
    GuidanceRow,
    LosRow,
    to_json,
)
from los_observer.reporting import command_line, header, machine_line
from los_observer.simulation.batch import BatchResult

PROG = "los_evaluate"
DELAYS = (0, 1, 2, 3, 5, 10)
JITTER_DELAYS = (2, 5)  # the delays also run with the link's jitter of half the delay
CONSISTENT_TARGET_Q = 0.3  # m/s^2: the white-acceleration std that matches 6.3a's manoeuvre
NOISE_FREE_RUNS = 2  # noise-free runs are all alike
#: A markdown file that holds these two lines gets the generated text between them; the rest
#: of the file (hand-written text around the tables) is kept.
BEGIN_MARK = "<!-- los_evaluate: generated text begins; it is replaced when the command runs -->"
END_MARK = "<!-- los_evaluate: generated text ends -->"
PAPER_GUIDANCE = ("6.4", "6.3a")
BOUND_NOTE = (
    "sqrt PCRB: the posterior Cramer-Rao bound of the NCV model (29) with the scenario's "
    "target.process_noise_std (robot: robot.process_noise_std), evaluated along the true path. "
    "It is not a bound for the IMM or for the commanded robot model (which knows the robot's "
    "velocity), and every bundled noisy scenario's target turns, so the true motion leaves "
    "the NCV model: the ratio compares with that reference, it is not a limit."
)
FAMILY_NOTE = (
    "Each scenario's row is its row of the goals table; the last row counts the scenarios "
    "that meet each goal, of those where it was measured (capture: where the law on the true "
    "states captures at least 0.99)."
)
GOALS_NOTE = (
    f"NEES < 1.5 dof: all four averages below {report.NEES_BOUND_FACTOR} x their degrees of "
    f"freedom. capture: the rate, at the mean capture time, and in brackets the rate of the "
    f"law on the true states at the file's delay; the goal (>= {report.CAPTURE_GOAL}) applies "
    f"where that one captures so. lost target tracks: runs whose fused position error stayed "
    f"above {lost_track.LOST_SIGMAS:g} sqrt(tr P_pos) or {lost_track.LOST_METRES:g} m for more "
    f"than {lost_track.LOST_SECONDS:g} s."
)
DOMINANCE_NOTE = (
    f"fused / best local: the goal is < 1, and <= {report.FUSED_TO_BEST_LOCAL_GOAL} where no "
    f"single sensor dominates; a sensor dominates when the bound of all sensors together is "
    f"above {report.DOMINANCE_BOUND_RATIO} of the best single sensor's own bound (column "
    f"'bound all / best sensor'): then no fusion can gain 15 %."
)


# ------------------------------------------------------------------------------ scenarios


def consistent_6_3a() -> scenarios.Scenario:
    """6.3a with two sensors of equal quality (sigma_range 1 m, sigma_bearing 0.01 rad) and the
    target filter's process noise q = 0.3 m/s^2, which matches the target's turning (its
    file's q = 0.2 makes every NCV filter over-confident: average NEES about 7 for 4 dof)."""
    base = scenarios.load("6.3a")
    sensors = tuple(
        dataclasses.replace(s, sigma_range=1.0, sigma_bearing=0.01) for s in base.sensors
    )
    target = dataclasses.replace(base.target, process_noise_std=CONSISTENT_TARGET_Q)
    return dataclasses.replace(base, name="6.3a-equal", sensors=sensors, target=target)


def noise_free(scenario: scenarios.Scenario) -> scenarios.Scenario:
    """The scenario with noise-free sensors and the innovation gate off (see the module doc)."""
    sensors = tuple(
        dataclasses.replace(s, sigma_range=0.0, sigma_bearing=0.0) for s in scenario.sensors
    )
    quiet = dataclasses.replace(scenario, name=f"{scenario.name} no noise", sensors=sensors)
    return quiet.with_estimation(innovation_gate=0.0)


def other_compensation(scenario: scenarios.Scenario) -> scenarios.Scenario:
    """The scenario with the delay compensation it does not use (full <-> adaptive)."""
    used = scenario.estimation.delay_compensation
    other = next(c for c in scenarios.COMPENSATIONS if c != used)
    return scenario.with_estimation(delay_compensation=other)


def truth_guided(scenario: scenarios.Scenario) -> scenarios.Scenario:
    """The law on the true states, predicted as the estimates are (the delay's floor: what the
    predictor leaves when the estimate is exact)."""
    return dataclasses.replace(
        scenario, guidance=dataclasses.replace(scenario.guidance, source="truth")
    )


def estimator_label(scenario: scenarios.Scenario) -> str:
    e = scenario.estimation
    gate = f"gate {e.innovation_gate:.2f}" if e.innovation_gate > 0 else "no gate"
    health = f"health window {e.health_window}" if e.health_window else "no health monitor"
    return (
        f"{e.fusion} fusion, {e.target_model} target, {e.robot_model} robot, {gate}, {health}, "
        f"{e.delay_compensation} delay compensation"
    )


# ----------------------------------------------------------------------------------- speed


def speed(
    runs: int = 1000,
    per_run_samples: int = 5,
    workers: int | None = None,
    chunk: int | None = None,
) -> dict[str, float]:
    """Wall time of a ``runs``-run study of 6.3a, all in this run: batched in this process
    (one core); batched in chunks of ``chunk`` seeds on a LocalCluster of ``workers`` worker
    processes (default one per core; ``chunk`` default ``sweep.auto_chunk``), the tasks of
    ``los_sweep`` (the cluster's start timed apart); and the per-run core looped
    (``per_run_samples`` runs timed, times ``runs``)."""
    from los_observer.simulation.offline import simulate

    scenario = scenarios.load("6.3a")
    start = time.perf_counter()
    run(scenario, runs)
    batched = time.perf_counter() - start
    start = time.perf_counter()
    with sweep.cluster_client(workers=workers) as client:
        cluster_start = time.perf_counter() - start
        cores = sweep.threads(client)
        chunk = chunk or sweep.auto_chunk(runs, cores)
        started = time.perf_counter()
        sweep.sweep([sweep.Case(scenario, "file")], runs, 0, chunk, client)
        parallel = time.perf_counter() - started
    start = time.perf_counter()
    for seed in range(per_run_samples):
        simulate(scenario, run_seed=seed)
    per_run = (time.perf_counter() - start) / per_run_samples
    return {
        "runs": runs,
        "batched_s": batched,
        "per_run_s": per_run,
        "looped_s": per_run * runs,
        "speed_up": per_run * runs / batched,
        "per_run_samples": per_run_samples,
        "workers": cores,
        "chunk": chunk,
        "cluster_start_s": cluster_start,
        "parallel_s": parallel,
        "parallel_speed_up": per_run * runs / parallel,
        "parallel_over_batched": batched / parallel,
    }


# ------------------------------------------------------------------------------ the cases


@dataclass
class Settings:
    """What one evaluation runs, resolved from the command line."""

    runs: int
    first_seed: int
    speed_runs: int
    speed_workers: int
    speed_only: bool
    delays: tuple[int, ...]
    rules: tuple[str | None, ...]  # None: the estimator's own rule
    estimator: str
    out: Path
    markdown: Path
    plots: bool
    command: str
    scenarios: list[scenarios.Scenario] = field(default_factory=list)
    goals_only: bool = False  # no guidance sweep: the goals (and family) tables


@dataclass
class Report:
    """The markdown sections and the results of one evaluation, filled as the cases run."""

    sections: list[str] = field(default_factory=list)
    speed: dict[str, float] | None = None
    estimation: dict[str, dict[str, EstimationCase]] | None = None  # scenario -> rule -> case
    guidance: list[GuidanceRow] | None = None
    goals: list[GoalRow] | None = None
    los_deviation: list[LosRow] | None = None
    family: list[FamilySummary] | None = None  # one per --fusion rule, with several scenarios

    def data(self) -> dict[str, Any]:
        """The results as written to evaluation.json (what did not run left out)."""
        parts = {
            "speed": self.speed,
            "estimation": self.estimation,
            "guidance": self.guidance,
            "goals": self.goals,
            "los_deviation": self.los_deviation,
            "family": self.family,
        }
        return {key: to_json(value) for key, value in parts.items() if value is not None}

    def image_links(self, settings: Settings, *names: str) -> str:
        if not settings.plots:
            return ""
        folder = Path(os.path.relpath(settings.out, settings.markdown.parent))
        return "\n\n" + " ".join(f"![{Path(n).stem}]({(folder / n).as_posix()})" for n in names)


def _stem(name: str) -> str:
    return "".join(c if c.isalnum() or c in "-_" else "_" for c in name)


def case_scenario(
    scenario: scenarios.Scenario, settings: Settings, rule: str | None
) -> scenarios.Scenario:
    chosen = with_estimator(scenario, settings.estimator)
    return chosen if rule is None else chosen.with_estimation(fusion=rule)


def estimation_case(
    scenario: scenarios.Scenario, settings: Settings
) -> tuple[EstimationCase, BatchResult, evaluation.EstimationMetrics]:
    """The estimation case of one scenario with its estimator: ``summary()`` with the
    bound ratio of each track and the capture numbers of the same runs."""
    result = run(scenario, settings.runs, settings.first_seed)
    skip = skip_steps(scenario)
    metrics = evaluation.estimation_metrics(result, skip_steps=skip)
    summary = metrics.summary()
    names = list(result.sensor_names)
    truth = run(truth_guided(scenario), NOISE_FREE_RUNS, settings.first_seed)
    case = EstimationCase(
        estimation=summary,
        bound_ratio={
            track: report.bound_ratio(getattr(summary, track), names)
            for track in ("target", "robot")
        },
        capture=evaluation.evaluate_guidance(result),
        estimator=estimator_label(scenario),
        lost_runs=lost_track.lost_runs(result, skip),
        truth_capture_rate=evaluation.evaluate_guidance(truth).capture_rate,
    )
    return case, result, metrics


def estimation_section(
    scenario: scenarios.Scenario, rule: str, settings: Settings, out: Report
) -> tuple[EstimationCase, BatchResult]:
    """Run one estimation case, plot it, add its section; returns its summary and result."""
    case, result, metrics = estimation_case(scenario, settings)
    stem = f"{_stem(scenario.name)}_{rule}"
    title = f"{scenario.name}, {rule} fusion, {settings.runs} runs"
    if settings.plots:
        from los_observer.evaluation import plots

        plots.plot_position_rmse(metrics, settings.out / f"rmse_{stem}.png", title=title)
        plots.plot_nees(metrics, settings.out / f"nees_{stem}.png", title=title)
    out.sections.append(
        header(
            f"Estimation, {scenario.name}, {rule} fusion ({settings.runs} runs, overall "
            f"numbers from t = {SKIP_SECONDS:g} s)",
            settings.command,
        )
        + f"\nEstimator: {case.estimator}.\n\n{report.estimation_table(case)}"
        + out.image_links(settings, f"rmse_{stem}.png", f"nees_{stem}.png")
    )
    return case, result


def guidance_rows(
    scenario: scenarios.Scenario,
    rule: str,
    settings: Settings,
    as_filed: BatchResult | None = None,
) -> list[GuidanceRow]:
    """The guidance cases of one scenario and rule: no noise, as filed (``as_filed``: runs
    already made of it), each delay with the predictor on and off, the link's jitter."""
    rows: list[GuidanceRow] = []
    runs, seed = settings.runs, settings.first_seed

    def add(label: str, result: BatchResult, jitter: float = 0.0) -> None:
        delay = result.scenario.delay
        rows.append(
            GuidanceRow(
                scenario=scenario.name,
                fusion=rule,
                case=label,
                n=delay.steps,
                predictor=delay.predictor,
                compensation=result.scenario.estimation.delay_compensation,
                jitter=jitter,
                guidance=evaluation.evaluate_guidance(result),
            )
        )

    add("no noise (no gate)", run(noise_free(scenario), min(runs, NOISE_FREE_RUNS), seed))
    add("noise (the file)", run(scenario, runs, seed) if as_filed is None else as_filed)
    other = other_compensation(scenario)
    for n in settings.delays:
        for predictor in (True, False) if n > 0 else (True,):
            add("delay", run(scenario, runs, seed, delay_steps=n, predictor=predictor))
        if n > 0:
            add(report.OTHER_CASE, run(other, runs, seed, delay_steps=n, predictor=True))
        add(report.TRUTH_CASE, run(truth_guided(scenario), NOISE_FREE_RUNS, seed, delay_steps=n))
    for n in (n for n in JITTER_DELAYS if n in settings.delays):
        jitter = 0.5 * n * scenario.sample_time
        add(
            "delay + link jitter",
            run(scenario, runs, seed, delay_steps=n, predictor=True, jitter=jitter),
            jitter,
        )
    return rows


def guidance_section(
    scenario: scenarios.Scenario,
    rule: str,
    settings: Settings,
    out: Report,
    as_filed: BatchResult | None = None,
) -> list[GuidanceRow]:
    """Run the guidance cases of one scenario and rule, plot the delay sweep, add a section."""
    from los_observer.evaluation.plots import predictor_stops_helping

    rows = guidance_rows(scenario, rule, settings, as_filed)
    sweep = report.delay_sweep(rows, scenario.name, rule)
    stem = f"delay_sweep_{_stem(scenario.name)}_{rule}"
    if settings.plots and sweep:
        from los_observer.evaluation import plots

        plots.plot_delay_sweep(
            sweep,
            settings.out / f"{stem}.png",
            title=f"{scenario.name}, {rule} fusion, {settings.runs} runs",
        )
    verdict = report.predictor_verdict(
        sweep, f"{scenario.name} ({rule})", predictor_stops_helping(sweep)
    )
    out.sections.append(
        header(
            f"Guidance, {scenario.name}, {rule} fusion ({settings.runs} runs per case)",
            settings.command,
        )
        + f"\n{report.guidance_table(rows)}\n\n{verdict}"
        + (out.image_links(settings, f"{stem}.png") if sweep else "")
    )
    return rows


# --------------------------------------------------------------------------------- reports


def scenario_report(settings: Settings, out: Report) -> None:
    """Goals, LOS deviation, estimation and guidance of every scenario given, per rule."""
    goals: list[GoalRow] = []
    by_rule: dict[str | None, list[GoalRow]] = {rule: [] for rule in settings.rules}
    guidance: list[GuidanceRow] = []
    estimation: dict[str, dict[str, EstimationCase]] = {}
    details = Report()
    for base in settings.scenarios:
        estimation[base.name] = {}
        for rule in settings.rules:
            scenario = case_scenario(base, settings, rule)
            used = scenario.estimation.fusion
            case, result = estimation_section(scenario, used, settings, details)
            estimation[base.name][used] = case
            goals.append(report.goal_row(base.name, used, case))
            by_rule[rule].append(goals[-1])
            if not settings.goals_only:
                guidance += guidance_section(scenario, used, settings, details, as_filed=result)
    los = report.los_rows(guidance)
    out.estimation, out.guidance, out.goals, out.los_deviation = estimation, guidance, goals, los
    out.sections.append(
        header(f"Goals ({settings.runs} runs per case)", settings.command)
        + f"\n{report.goals_table(goals)}\n\n{BOUND_NOTE}\n\n{DOMINANCE_NOTE}\n\n{GOALS_NOTE}"
    )
    if not settings.goals_only:
        out.sections.append(
            header(
                f"LOS deviation with and without the predictor ({settings.runs} runs per case)",
                settings.command,
            )
            + f"\n{report.los_table(los)}"
        )
    out.sections += details.sections
    if len(settings.scenarios) > 1:
        family_sections(by_rule, settings, out)


def family_sections(
    by_rule: dict[str | None, list[GoalRow]], settings: Settings, out: Report
) -> None:
    """The family table of each --fusion rule (None: each estimator's own), last."""
    out.family = []
    for rule, rows in by_rule.items():
        summary = report.family_summary(rows, rule)
        out.family.append(summary)
        title = "Family table" + (f", {rule} fusion" if rule else "")
        out.sections.append(
            header(
                f"{title} ({len(rows)} scenarios, {settings.runs} runs per case)",
                settings.command,
            )
            + f"\n{report.family_table(rows, summary)}\n\n{FAMILY_NOTE}"
        )


def speed_section(settings: Settings, out: Report) -> None:
    timing = speed(settings.speed_runs, workers=settings.speed_workers)
    out.speed = timing
    out.sections.append(
        header("Speed", settings.command)
        + f"\n{timing['runs']} runs of 6.3a: batched in one process {timing['batched_s']:.1f} s;"
        f" batched in chunks of {timing['chunk']} seeds on a dask LocalCluster of "
        f"{timing['workers']} worker processes (los_sweep's tasks) {timing['parallel_s']:.1f} s "
        f"(x{timing['parallel_over_batched']:.2f} over one process; the cluster's start, "
        f"{timing['cluster_start_s']:.1f} s, not counted); the per-run core "
        f"{timing['per_run_s']:.2f} s a run (mean of {timing['per_run_samples']}), "
        f"{timing['looped_s']:.0f} s looped: batched x{timing['speed_up']:.0f}, on "
        f"{timing['workers']} workers x{timing['parallel_speed_up']:.0f}."
    )


def paper_report(settings: Settings, out: Report) -> None:
    """The report of the paper's scenarios (no scenario given): speed, estimation on 6.3a and
    6.3a-equal, guidance on 6.4 and 6.3a."""
    speed_section(settings, out)
    estimation: dict[str, dict[str, EstimationCase]] = {}
    for base in (scenarios.load("6.3a"), consistent_6_3a()):
        estimation[base.name] = {}
        for rule in settings.rules:
            scenario = case_scenario(base, settings, rule)
            case, _ = estimation_section(scenario, scenario.estimation.fusion, settings, out)
            estimation[base.name][scenario.estimation.fusion] = case
    guidance: list[GuidanceRow] = []
    for name in PAPER_GUIDANCE:
        for rule in settings.rules:
            scenario = case_scenario(scenarios.load(name), settings, rule)
            guidance += guidance_section(scenario, scenario.estimation.fusion, settings, out)
    out.estimation, out.guidance = estimation, guidance
    out.los_deviation = report.los_rows(guidance)


# ------------------------------------------------------------------------------------ main


def add_case_options(add) -> None:
    """The cases: scenarios, runs and seeds, the delays, fusion rules and estimator."""
    add(
        "scenarios",
        nargs="*",
        metavar="SCENARIO",
        help="bundled scenario names, YAML files or folders of them (every *.yaml; "
        "none: the paper report)",
    )
    add("--runs", type=int, default=200, help="Monte Carlo runs per case")
    add(
        "--first-seed",
        type=int,
        default=0,
        help="the runs' seeds are FIRST_SEED .. FIRST_SEED + RUNS - 1 (default 0)",
    )
    add(
        "--delays",
        type=int,
        nargs="+",
        default=list(DELAYS),
        metavar="N",
        help=f"the delays n [samples] of the predictor sweep (default "
        f"{' '.join(map(str, DELAYS))})",
    )
    add(
        "--fusion",
        nargs="+",
        choices=scenarios.FUSION_RULES,
        default=None,
        help="fusion rules, reported side by side (default: the estimator's)",
    )
    add(
        "--estimator",
        choices=ESTIMATORS,
        default="file",
        help="file: as each scenario file says (default); paper: the paper's; "
        "default: the project's default estimator",
    )


def add_speed_options(add) -> None:
    """The speed comparison's runs and workers."""
    add("--speed-runs", type=int, default=1000, help="runs of the speed comparison (paper report)")
    add(
        "--speed-workers",
        type=int,
        default=os.cpu_count() or 1,
        help="worker processes of the speed comparison's LocalCluster (default: one per core)",
    )


def add_output_options(add) -> None:
    """Where the report goes, and the shortcuts (--quick, --speed-only)."""
    add(
        "--out",
        type=Path,
        default=Path("runs") / "evaluation",
        help="folder of evaluation.json and the plots",
    )
    add(
        "--markdown",
        type=Path,
        default=None,
        help="where to write the markdown (default OUT/evaluation.md)",
    )
    add("--no-plots", action="store_true", help="write no PNG")
    add("--quick", action="store_true", help="50 runs per case, 200 for the speed comparison")
    add("--speed-only", action="store_true", help="only the speed comparison (no scenarios)")
    add(
        "--goals-only",
        action="store_true",
        help="only the goals (and family) tables: no guidance sweep over --delays",
    )


def build_parser() -> argparse.ArgumentParser:
    parser = OneLineParser(allow_abbrev=False, prog=PROG, description=__doc__.split("\n")[0])
    for add_options in (add_case_options, add_speed_options, add_output_options):
        add_options(parser.add_argument)
    return parser


def settings_from(args: argparse.Namespace, argv: list[str] | None) -> Settings:
    """Check the options and load the scenarios (EvaluationInputError, ScenarioError)."""
    if args.quick:
        args.runs, args.speed_runs = 50, 200
    if args.runs < 2 or args.speed_runs < 1:
        raise EvaluationInputError("--runs must be >= 2 and --speed-runs >= 1")
    if args.speed_workers < 1:
        raise EvaluationInputError(f"--speed-workers must be >= 1, got {args.speed_workers}")
    if args.speed_only and args.scenarios:
        raise EvaluationInputError("--speed-only takes no scenarios")
    if args.first_seed < 0:
        raise EvaluationInputError(f"--first-seed must be >= 0, got {args.first_seed}")
    if any(n < 0 for n in args.delays):
        raise EvaluationInputError(f"--delays: every n must be >= 0, got {args.delays}")
    for path, option in ((args.out, "--out"), (args.markdown, "--markdown")):
        if path is not None and path.exists() and path.is_dir() != (option == "--out"):
            kind = "a file" if option == "--out" else "a folder"
            raise EvaluationInputError(f"{option}: {path} is {kind}")
    rules = tuple(dict.fromkeys(args.fusion)) if args.fusion else (None,)
    unique = load_scenarios(scenario_files(args.scenarios))
    return Settings(
        runs=args.runs,
        first_seed=args.first_seed,
        speed_runs=args.speed_runs,
        speed_workers=args.speed_workers,
        speed_only=args.speed_only,
        delays=tuple(dict.fromkeys(args.delays)),
        rules=rules,
        estimator=args.estimator,
        out=args.out,
        markdown=args.markdown or args.out / "evaluation.md",
        plots=not args.no_plots,
        command=command_line(PROG, argv),
        scenarios=unique,
        goals_only=args.goals_only,
    )


def splice(existing: str, generated: str) -> str:
    """``generated`` in place of what stands between BEGIN_MARK and END_MARK of ``existing``;
    ``generated`` alone when ``existing`` lacks the marks."""
    begin, end = existing.find(BEGIN_MARK), existing.find(END_MARK)
    if begin < 0 or end < begin:
        return generated
    return existing[: begin + len(BEGIN_MARK)] + "\n\n" + generated + "\n" + existing[end:]


def write(settings: Settings, out: Report, started: float) -> None:
    title = (
        "Monte Carlo evaluation: " + ", ".join(s.name for s in settings.scenarios)
        if settings.scenarios
        else "Monte Carlo evaluation"
    )
    intro = (
        f"## {title}\n\n`{settings.command}` -- {machine_line()}\n\nEstimator: "
        f"{settings.estimator} (--estimator); seeds {settings.first_seed} .. "
        f"{settings.first_seed + settings.runs - 1}; took "
        f"{time.perf_counter() - started:.0f} s."
    )
    text = "\n\n".join([intro, *out.sections]) + "\n"
    settings.markdown.parent.mkdir(parents=True, exist_ok=True)
    existing = settings.markdown.read_text() if settings.markdown.is_file() else ""
    settings.markdown.write_text(splice(existing, text))
    data = {
        "command": settings.command,
        "machine": machine_line(),
        "runs": settings.runs,
        "first_seed": settings.first_seed,
        "estimator": settings.estimator,
        "delays": list(settings.delays),
        "fusion": [r for r in settings.rules if r is not None],
        **out.data(),
    }
    (settings.out / "evaluation.json").write_text(json.dumps(to_json(data), indent=2))
    print(text)
    print(f"{PROG}: wrote {settings.markdown} and {settings.out / 'evaluation.json'}")


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        settings = settings_from(args, argv)
        settings.out.mkdir(parents=True, exist_ok=True)
    except (EvaluationInputError, scenarios.ScenarioError, OSError) as error:
        print(f"{PROG}: error: {error}", file=sys.stderr)
        return 2
    started = time.perf_counter()
    out = Report()
    if settings.speed_only:
        speed_section(settings, out)
    else:
        (scenario_report if settings.scenarios else paper_report)(settings, out)
    write(settings, out, started)
    return 0


if __name__ == "__main__":
    sys.exit(main())
