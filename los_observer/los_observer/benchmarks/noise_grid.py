"""The default estimator against itself with the target's process noise hand-picked per
scenario: the fused target RMSE with the file's noise (as a user runs it) and with each value
of a grid of ``imm_accel_std`` (the prior of the adaptive noise), on the same seeds; the goal
of issue 20 is default / best of the grid <= 1.2 in every scenario. A folder stands for its
*.yaml files.

    python -m los_observer.benchmarks.noise_grid runs/heldout hard_zigzag --runs 30
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence

from los_interfaces_py import scenario as scenarios
from los_observer import reporting
from los_observer.evaluation.cases import load_scenarios, scenario_files, skip_steps
from los_observer.evaluation.estimation import estimation_metrics
from los_observer.simulation.batch import simulate_batch

GRID = (0.1, 0.3, 1.0, 3.0)  # m/s^2
GOAL = 1.2


def fused_rmse(scenario: scenarios.Scenario, runs: int) -> float:
    """The fused target position RMSE over seeds 0 .. runs - 1 (from the skip on)."""
    result = simulate_batch(scenario, list(range(runs)))
    summary = estimation_metrics(result, skip_steps=skip_steps(scenario)).summary()
    return float(summary.target.estimators["fused"].position_rmse)


def row(scenario: scenarios.Scenario, grid: Sequence[float], runs: int) -> list[str]:
    """One scenario's cells: the file's RMSE, each grid value's, the best and the ratio."""
    base = scenario.with_default_estimator()
    own = fused_rmse(base, runs)
    picked = [fused_rmse(base.with_estimation(imm_accel_std=a), runs) for a in grid]
    best = min(picked)
    ratio = own / best
    return [
        scenario.name,
        reporting.fmt(own),
        *(reporting.fmt(v) for v in picked),
        f"{reporting.fmt(ratio, 2)} {'yes' if ratio <= GOAL else '**no**'}",
    ]


def main(argv: Sequence[str] | None = None) -> None:
    parser = argparse.ArgumentParser(prog="noise_grid", description=__doc__, allow_abbrev=False)
    parser.add_argument("scenarios", nargs="+", help="scenario names, files or folders")
    parser.add_argument("--runs", type=int, default=30)
    parser.add_argument("--grid", type=float, nargs="+", default=list(GRID))
    args = parser.parse_args(argv)
    command = reporting.command_line("python -m los_observer.benchmarks.noise_grid", argv)
    print(reporting.header("The file's process noise against a grid", command))
    columns = [
        "scenario",
        "fused RMSE, the file's noise [m]",
        *(f"imm_accel_std {a:g}" for a in args.grid),
        f"file / best (<= {GOAL:g})",
    ]
    rows = [row(s, args.grid, args.runs) for s in load_scenarios(scenario_files(args.scenarios))]
    met = sum(1 for r in rows if r[-1].endswith("yes"))
    print(f"{args.runs} runs per case, seeds 0 .. {args.runs - 1}; {met} of {len(rows)} meet it\n")
    print(reporting.markdown_table(columns, rows))


if __name__ == "__main__":
    main()
