"""``los_bench_rate``: the real-time factor of the graph: the highest sim-clock rate at which
scenario 6.4 (n = 2, predictor) runs with no late command and no sample fused without a sensor,
the clock holding the rate.

    los_bench_rate                           # doubling from x4, then bisection to 10 %
    los_bench_rate --start 8 --max-rate 64 --repeats 2

Each try is one ``los_graph 6.4 --rate R --no-record`` run (every node its own process); it
passes when result.json says ``robot commands_late == 0`` and ``observer
fused_with_missing_sensor == 0``, the clock's achieved rate factor is at least 95 % of the rate
(sim_clock slows down rather than jump when the machine falls behind), the run did not fail
and the robot applied commands.
Beside the search, the lockstep clock's real-time factor: one ``los_graph S --rate max`` run
(lockstep, the default) of 6.4 and of 6.2a, its achieved rate and whether it equals the
offline simulator (capture time, miss distance, LOS deviation and RMSE at the printed digits);
printed, never asserted (``--no-lockstep`` leaves it out).
The table also shows superseded commands, robot command timeouts and whether the capture
equals the offline simulator's: the test is necessary for an exact run, not sufficient. With
``--repeats k`` a rate passes only if all k runs pass. The search (benchmarks.stats.RateSearch)
doubles the rate while it passes, then bisects between the highest pass and the lowest fail until
they are within ``--tolerance`` of each other or ``--max-runs`` rates were tried. Printed: every
tried rate with its counters, and the answer.
"""

from __future__ import annotations

import argparse
import math
import sys
import tempfile
from pathlib import Path

from los_interfaces_py import scenario as scenarios
from los_observer import reporting
from los_observer.benchmarks import common, stats

PROG = "los_bench_rate"


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        allow_abbrev=False, prog=PROG, description=__doc__.split("\n")[0]
    )
    parser.add_argument("--scenario", default="6.4")
    parser.add_argument("--start", type=float, default=4.0, help="first rate factor tried")
    parser.add_argument("--max-rate", type=float, default=128.0, help="highest rate tried")
    parser.add_argument(
        "--min-rate", type=float, default=0.5, help="lowest rate tried (when the start fails)"
    )
    parser.add_argument(
        "--tolerance", type=float, default=0.1, help="relative width at which bisection stops"
    )
    parser.add_argument("--max-runs", type=int, default=9, help="most rates tried")
    parser.add_argument(
        "--repeats", type=int, default=1, help="runs per rate; a rate passes if all pass"
    )
    parser.add_argument(
        "--time-limit",
        type=float,
        default=40.0,
        help=(
            "sim seconds per run (6.4 captures at 23.84 s; a run that does not capture stops here)"
        ),
    )
    parser.add_argument(
        "--domain-id", type=int, default=None, help="ROS_DOMAIN_ID (default: the environment's)"
    )
    parser.add_argument(
        "--no-lockstep", action="store_true", help="leave out the lockstep --rate max runs"
    )
    return parser


LOCKSTEP_SCENARIOS = ("6.4", "6.2a")


def _printed(capture, miss, rms, peak, rmse: dict) -> tuple:
    return (f"{capture:.2f}", f"{miss:.3f}", f"{rms:.3f}", f"{peak:.3f}") + tuple(
        f"{rmse[k]:.3f}" for k in sorted(rmse)
    )


def lockstep_lines(
    env: dict, work: Path, time_limit: float, answer: float | None, strict: list[float]
) -> list[str]:
    """The lockstep part of the printout: a heading beside the free-running answer, the table."""
    rows = lockstep_rows(env, work, max(time_limit, 60.0))
    beside = (
        f" beside the highest free-running rate above (x{answer:g}"
        + (f", exact up to x{max(strict):g})" if strict else ", none exact)")
        if answer is not None
        else ""
    )
    return [
        "",
        f"Lockstep (the default clock) at `--rate max`: its real-time factor{beside}.",
        "",
        reporting.markdown_table(
            ["scenario", "achieved rate", "captured", "= offline", "wall [s]", "failure"], rows
        ),
    ]


def lockstep_rows(env: dict, work: Path, time_limit: float) -> list[list]:
    """One lockstep ``--rate max`` run of each of LOCKSTEP_SCENARIOS: its achieved real-time
    factor, capture, wall time and whether it equals the offline simulator."""
    from los_observer.simulation.offline import simulate

    rows = []
    for name in LOCKSTEP_SCENARIOS:
        offline = simulate(scenarios.load(name), with_centralised=False)
        args = [name, "--rate", "max", "--no-record", "--time-limit", f"{time_limit:g}"]
        run = common.run_graph(args, env, work / f"lockstep_{name}")
        r = run.result or {}
        exact = (
            bool(r.get("captured"))
            and offline.captured
            and _printed(
                r["capture_time"],
                r["miss_distance"],
                r["los_deviation_rms"],
                r["los_deviation_max"],
                r["target_rmse"],
            )
            == _printed(
                offline.capture_time,
                offline.miss_distance,
                offline.los_deviation_rms,
                offline.los_deviation_max,
                {k: offline.target_rmse[k] for k in r["target_rmse"]},
            )
        )
        achieved = float((r.get("clock") or {}).get("achieved_rate_factor", "nan"))
        rows.append(
            [
                name,
                reporting.fmt(achieved, 2),
                f"{r['capture_time']:.2f} s" if r.get("captured") else "no",
                "yes" if exact else "no",
                reporting.fmt(r.get("wall_seconds", math.nan), 1),
                r.get("failure") or (f"exit {run.returncode}" if run.returncode else ""),
            ]
        )
    return rows


#: The clock must have run at least this fraction of the asked rate (it slows down rather than
#: jump when the machine falls behind: a run at a rate the machine cannot hold is no pass).
MIN_ACHIEVED_FRACTION = 0.95


def judge(
    result: dict | None,
    returncode: int,
    offline_capture: float | None = None,
    rate: float | None = None,
) -> tuple[bool, dict]:
    """Whether one run passed (no late command, no sample fused with a missing sensor, the clock
    at >= 95 % of ``rate``, no failure), and the counters shown for it (with whether it captured
    exactly when the offline simulator does: the test is necessary for that, not sufficient)."""
    if result is None:
        return False, {"failure": f"no result (exit {returncode})"}
    robot, observer, link = (
        result.get("robot", {}),
        result.get("observer", {}),
        result.get("link", {}),
    )
    late = int(robot.get("commands_late", -1))
    missing = int(observer.get("fused_with_missing_sensor", -1))
    clock = result.get("clock") or {}
    achieved = float(clock.get("achieved_rate_factor", "nan"))
    counters = {
        "late": late,
        "missing": missing,
        "early": robot.get("commands_early", "-"),
        "applied": robot.get("commands_applied", "-"),
        "age": robot.get("max_command_age_ms", "-"),
        "link_max": link.get("applied_delay_max_ms", "-"),
        "superseded": robot.get("commands_superseded", "-"),
        "timeouts": robot.get("command_timeouts", "-"),
        "captured": f"{result['capture_time']:.2f} s" if result.get("captured") else "no",
        "exact": (
            offline_capture is not None
            and bool(result.get("captured"))
            and abs(result["capture_time"] - offline_capture) < 1e-6
        ),
        "achieved": achieved,
        "slipped": clock.get("slipped_steps", "-"),
        "wall": result.get("wall_seconds", math.nan),
        "failure": result.get("failure"),
    }
    # A run in which nothing reached the robot passes no test (it happened: no detection at all).
    moved = int(robot.get("commands_applied", 0)) > 0 and int(observer.get("samples_fused", 0)) > 0
    if not moved:
        counters["failure"] = counters["failure"] or "no command applied"
    held_rate = rate is None or achieved >= MIN_ACHIEVED_FRACTION * rate
    if not held_rate:
        counters["failure"] = counters["failure"] or f"clock ran at x{achieved:.2f}"
    return late == 0 and missing == 0 and moved and held_rate and not result.get(
        "failure"
    ), counters


TABLE_COLUMNS = [
    "rate",
    "run",
    "verdict",
    "clock achieved",
    "slipped_steps",
    "commands_late",
    "fused_with_missing_sensor",
    "commands_early",
    "commands_applied",
    "commands_superseded",
    "command_timeouts",
    "max_command_age_ms",
    "link applied_delay_max_ms",
    "captured",
    "= offline",
    "wall [s]",
    "failure",
]


def rate_search(args: argparse.Namespace) -> stats.RateSearch:
    """The search of the command line; ScenarioError or ValueError on a bad option."""
    scenarios.load(args.scenario)
    search = stats.RateSearch(
        start=args.start,
        max_rate=args.max_rate,
        min_rate=args.min_rate,
        rel_tol=args.tolerance,
        max_runs=args.max_runs,
    )
    if args.repeats < 1:
        raise ValueError("--repeats must be >= 1")
    return search


def try_row(rate: float, repeat: int, ok: bool, c: dict) -> list:
    """One table row: a try's verdict and counters."""
    return [
        f"x{rate:g}",
        repeat + 1,
        "pass" if ok else "FAIL",
        reporting.fmt(c.get("achieved"), 2),
        c.get("slipped", "-"),
        c["late"],
        c["missing"],
        c.get("early", "-"),
        c.get("applied", "-"),
        c.get("superseded", "-"),
        c.get("timeouts", "-"),
        c.get("age", "-"),
        c.get("link_max", "-"),
        c.get("captured", "-"),
        "yes" if c.get("exact") else "no",
        reporting.fmt(c.get("wall"), 1),
        c.get("failure") or "",
    ]


def is_strict(ok: bool, c: dict) -> bool:
    """A pass that is also exact: the offline capture, no superseded command, no timeout."""
    return bool(
        ok
        and c.get("exact")
        and c.get("superseded") in ("0", "-")
        and c.get("timeouts") in ("0", "-")
    )


def run_search(
    args: argparse.Namespace,
    env: dict[str, str],
    work: Path,
    search: stats.RateSearch,
    offline_capture: float | None,
) -> tuple[list[list], list[float]]:
    """Try rates until the search ends: the table rows and the strictly passing rates."""
    rows: list[list] = []
    strict: list[float] = []
    while (rate := search.next_rate()) is not None:
        passed = True
        for repeat in range(args.repeats):
            run = common.run_graph(
                [
                    args.scenario,
                    "--rate",
                    f"{rate:g}",
                    "--free-running",
                    "--no-record",
                    "--time-limit",
                    f"{args.time_limit:g}",
                ],
                env,
                work / f"x{rate:g}_{repeat}",
            )
            ok, c = judge(run.result, run.returncode, offline_capture, rate)
            passed = passed and ok
            rows.append(try_row(rate, repeat, ok, c))
            if is_strict(ok, c):
                strict.append(rate)
            print(
                f"  x{rate:g} run {repeat + 1}: {'pass' if ok else 'FAIL'} (late {c['late']}, "
                f"missing {c['missing']})",
                file=sys.stderr,
                flush=True,
            )
            if not ok:
                break
        search.record(rate, passed)
    return rows, strict


def search_lines(
    args: argparse.Namespace,
    argv,
    search: stats.RateSearch,
    rows: list[list],
    strict: list[float],
    offline_capture: float | None,
) -> list[str]:
    """The header, the setup, the table of tries and the answer."""
    answer = search.answer
    exact_text = (
        f" Also exact (capture at the offline simulator's {offline_capture:.2f} s, no superseded "
        f"command, no command timeout) up to x{max(strict):g} among the rates tried."
        if strict and offline_capture
        else " No passing run was also exact (the offline simulator's capture, no superseded "
        "command, no command timeout)."
    )
    bracket = (
        f"the lowest failing rate tried was x{search.lowest_fail:g}"
        if search.lowest_fail is not None
        else f"no rate up to x{args.max_rate:g} failed"
    )
    setup = (
        f"Scenario {args.scenario} (n = 2, predictor) through `los_graph --no-record`; doubling "
        f"from x{args.start:g}, then bisection to {args.tolerance:.0%}; {args.repeats} run(s) per "
        f"rate."
    )
    return [
        reporting.header(
            f"{PROG}: highest sim-clock rate with no late command and no missing sensor",
            reporting.command_line(PROG, argv),
        ),
        setup,
        "",
        reporting.markdown_table(TABLE_COLUMNS, rows),
        "",
        (
            f"Answer: x{answer:g} ({bracket})."
            if answer is not None
            else f"Answer: none (every rate down to x{args.min_rate:g} failed)."
        )
        + exact_text,
    ]


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        search = rate_search(args)
    except (scenarios.ScenarioError, ValueError) as error:
        print(f"{PROG}: error: {error}", file=sys.stderr)
        return 2
    env = common.ros_environment(args.domain_id)
    work = Path(tempfile.mkdtemp(prefix="los_bench_rate_"))
    from los_observer.simulation.offline import simulate

    offline = simulate(scenarios.load(args.scenario))
    offline_capture = offline.capture_time if offline.captured else None
    rows, strict = run_search(args, env, work, search, offline_capture)
    lines = search_lines(args, argv, search, rows, strict, offline_capture)
    if not args.no_lockstep:
        lines += lockstep_lines(env, work, args.time_limit, search.answer, strict)
    print("\n".join(lines), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
