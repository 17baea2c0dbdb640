"""The adaptive process noise (``estimation.noise_window``) against the file's noise, side by
side on the same seeds: the target track's fused RMSE and NEES, the centralised NEES and the
largest share of a healthy sensor's reports left out, per scenario (the default estimator).

    python -m los_observer.benchmarks.noise_bench tests/data/dodging.yaml hard_zigzag
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from dataclasses import dataclass

from los_interfaces_py import scenario as scenarios
from los_observer import reporting
from los_observer.evaluation.estimation import estimation_metrics
from los_observer.simulation.batch import simulate_batch


@dataclass(frozen=True)
class Row:
    rmse: float
    nees: float
    centralised_nees: float
    left_out: float
    interval: tuple[float, float]


def measure(name: str, window: int, runs: int) -> Row:
    """One scenario with ``noise_window`` = window over seeds 0 .. runs - 1."""
    scenario = scenarios.load(name).with_default_estimator().with_estimation(noise_window=window)
    result = simulate_batch(scenario, list(range(runs)))
    summary = estimation_metrics(result, skip_steps=int(round(2.0 / scenario.sample_time)))
    target = summary.summary().target
    fused, central = target.estimators["fused"], target.estimators["centralised"]
    interval = summary.summary().nees_intervals["per_step_all_runs_4dof"]
    left_out = max((v or 0.0) for v in target.left_out.values())
    return Row(fused.position_rmse, fused.nees, central.nees, left_out, tuple(interval))


def main(argv: Sequence[str] | None = None) -> None:
    parser = argparse.ArgumentParser(prog="noise_bench", description=__doc__, allow_abbrev=False)
    parser.add_argument("scenarios", nargs="+", help="scenario names or files")
    parser.add_argument("--runs", type=int, default=10)
    parser.add_argument(
        "--window",
        type=int,
        default=scenarios.EstimationSpec().noise_window,
        help="noise_window when on (default: the schema's)",
    )
    args = parser.parse_args(argv)
    command = reporting.command_line("python -m los_observer.benchmarks.noise_bench", argv)
    print(reporting.header("Adaptive process noise, off / on", command.replace(".venv/bin/", "")))
    rows = []
    for name in args.scenarios:
        off, on = (measure(name, w, args.runs) for w in (0, args.window))
        rows.append(
            [
                scenarios.load(name).name,
                f"{off.rmse:.3f} / {on.rmse:.3f}",
                f"{off.nees:.2f} / {on.nees:.2f}",
                f"{off.centralised_nees:.2f} / {on.centralised_nees:.2f}",
                f"{100 * off.left_out:.1f} / {100 * on.left_out:.1f}",
                f"{on.interval[0]:.2f} to {on.interval[1]:.2f}",
            ]
        )
    columns = [
        "scenario",
        "fused RMSE [m]",
        "fused NEES",
        "centralised NEES",
        "healthy sensor left out [%]",
        "95 % NEES interval",
    ]
    print(f"{args.runs} runs, W = {args.window}\n")
    print(reporting.markdown_table(columns, rows))


if __name__ == "__main__":
    main()
