"""``los_evaluate``: the Monte Carlo evaluation of estimation and guidance, against the limits.

    los_evaluate                       # 200 runs per case, tables to stdout and runs/evaluation/
    los_evaluate --runs 1000 --out /tmp/eval
    los_evaluate --quick               # 50 runs per case, a smoke run

It runs the batched simulator (``los_observer.simulation.batch``) and prints, as markdown, then
writes ``evaluation.md``, ``evaluation.json`` and the PNG plots into the output folder:

1. speed: a 1,000-run study of 6.3a batched, against looping the per-run core (timed on a
   few runs and scaled to 1,000);
2. estimation, per track and estimator (each local EKF, the scalar-weighted fusion, the
   centralised EKF): position and velocity RMSE, the average NEES with its 95 % interval,
   sqrt(PCRB) along the true trajectory, and the ratios fused / centralised, fused / best
   local, RMSE / sqrt(PCRB); for 6.3a as in its file, and for 6.3a with two sensors of equal
   quality and the target's process noise matched to its manoeuvre (``consistent_6_3a``);
3. guidance: capture rate, capture time, miss distance and LOS deviation without noise, with
   noise, for a delay of n in {0, 1, 2, 5, 10} samples with the predictor on and off, and
   with the link's jitter, on 6.4 and 6.3a; where the predictor stops helping.
"""
from __future__ import annotations

import argparse
import dataclasses
import json
import math
import sys
import time
from pathlib import Path
from typing import Any


from los_interfaces_py import scenario as scenarios
from los_observer.benchmarks.common import fmt, machine_line, markdown_table
from los_observer.evaluation import estimation as evaluation
from los_observer.simulation.batch import BatchResult, simulate_batch

DELAYS = (0, 1, 2, 5, 10)
HISTORY_SECONDS = 60.0   # history kept per run (the runs themselves go on to the scenario's duration)
CONSISTENT_TARGET_Q = 0.3  # m/s^2: the white-acceleration std that matches 6.3a's manoeuvre (measured)
SKIP_SECONDS = 2.0       # the one-point start transient left out of the overall estimation numbers


def consistent_6_3a() -> scenarios.Scenario:
    """6.3a with two sensors of equal quality (sigma_range 1 m, sigma_bearing 0.01 rad) and the
    target filter's process noise q = 0.3 m/s^2, which matches the target's turning (its file's
    q = 0.2 makes every filter over-confident: average NEES about 7 for 4 degrees of freedom)."""
    base = scenarios.load("6.3a")
    sensors = tuple(dataclasses.replace(s, sigma_range=1.0, sigma_bearing=0.01) for s in base.sensors)
    return dataclasses.replace(base, name="6.3a-equal", sensors=sensors,
                               target=dataclasses.replace(base.target, process_noise_std=CONSISTENT_TARGET_Q))


def noise_free(scenario: scenarios.Scenario) -> scenarios.Scenario:
    sensors = tuple(dataclasses.replace(s, sigma_range=0.0, sigma_bearing=0.0) for s in scenario.sensors)
    return dataclasses.replace(scenario, name=f"{scenario.name} no noise", sensors=sensors)


def run(scenario: scenarios.Scenario, runs: int, **kwargs: Any) -> BatchResult:
    history = int(math.ceil(HISTORY_SECONDS / scenario.sample_time))
    return simulate_batch(scenario, list(range(runs)), history_steps=history, **kwargs)


# ------------------------------------------------------------------------------------ speed

def speed(runs: int = 1000, per_run_samples: int = 5) -> dict[str, float]:
    """Wall time of a ``runs``-run study of 6.3a: batched, and the per-run core looped."""
    from los_observer.simulation.offline import simulate

    scenario = scenarios.load("6.3a")
    start = time.perf_counter()
    run(scenario, runs)
    batched = time.perf_counter() - start
    start = time.perf_counter()
    for seed in range(per_run_samples):
        simulate(scenario, run_seed=seed)
    per_run = (time.perf_counter() - start) / per_run_samples
    return {"runs": runs, "batched_s": batched, "per_run_s": per_run, "looped_s": per_run * runs,
            "speed_up": per_run * runs / batched, "per_run_samples": per_run_samples}


# ------------------------------------------------------------------------------- estimation

def estimation_table(metrics: evaluation.EstimationMetrics) -> str:
    low, high = metrics.intervals.get("per_step_all_runs_4dof", (None, None))
    rows = []
    for track_name, track in metrics.tracks.items():
        for name, e in track.estimators.items():
            rows.append([track_name, name, fmt(e.position_rmse), fmt(e.velocity_rmse), fmt(e.pcrb_position),
                         fmt(e.rmse_to_pcrb, 2), fmt(e.nees, 2), fmt(e.nees_position, 2)])
    table = markdown_table(["track", "estimator", "pos RMSE [m]", "vel RMSE [m/s]", "sqrt PCRB pos [m]",
                            "RMSE / sqrt PCRB", "avg NEES (4 dof)", "avg NEES pos (2 dof)"], rows)
    ratios = "; ".join(f"{t}: fused / centralised {fmt(tr.fused_to_centralised, 3)}, fused / best local "
                       f"({tr.best_local}) {fmt(tr.fused_to_best_local, 3)}" for t, tr in metrics.tracks.items())
    interval = (f"95 % interval of the average NEES over {metrics.runs} runs: 4 dof [{fmt(low, 2)}, {fmt(high, 2)}]"
                if low is not None else "")
    return f"{table}\n\nRatios (position RMSE): {ratios}. {interval}"


# --------------------------------------------------------------------------------- guidance

def guidance_rows(scenario: scenarios.Scenario, runs: int) -> list[dict[str, Any]]:
    """The guidance cases of one scenario: no noise, noise, the delay sweep, jitter."""
    rows = []

    def add(label: str, result: BatchResult, **extra: Any) -> None:
        summary = evaluation.evaluate_guidance(result)
        rows.append({"scenario": scenario.name, "case": label, "n": result.scenario.delay.steps,
                     "predictor": result.scenario.delay.predictor, **extra, **summary})

    add("no noise", run(noise_free(scenario), runs), jitter=0.0)
    add("noise (the file)", run(scenario, runs), jitter=0.0)
    for n in DELAYS:
        for predictor in (True, False):
            if n == 0 and not predictor:
                continue   # n = 0: nothing to compensate
            add("delay", run(scenario, runs, delay_steps=n, predictor=predictor), jitter=0.0)
    for n in (2, 5):
        jitter = 0.5 * n * scenario.sample_time   # half the nominal delay
        add("delay + link jitter", run(scenario, runs, delay_steps=n, predictor=True, jitter=jitter), jitter=jitter)
    return rows


def guidance_table(rows: list[dict[str, Any]]) -> str:
    body = []
    for r in rows:
        capture_time = (f"{fmt(r['capture_time_mean'], 2)} +- {fmt(r['capture_time_std'], 2)}"
                        if r.get("capture_time_mean") is not None else "-")
        body.append([r["scenario"], r["case"], r["n"], "on" if r["predictor"] else "off", fmt(r["jitter"], 2),
                     fmt(r["capture_rate"], 3), capture_time, fmt(r["miss_distance_mean"], 3),
                     fmt(r["los_deviation_rms"], 3), fmt(r["los_deviation_max"], 3)])
    return markdown_table(["scenario", "case", "n", "predictor", "jitter [s]", "capture rate", "capture time [s]",
                           "miss [m] (mean)", "LOS dev rms [m]", "LOS dev max [m]"], body)


def predictor_verdict(rows: list[dict[str, Any]], scenario_name: str) -> str:
    from los_observer.evaluation.plots import predictor_stops_helping

    sweep = [{"n": r["n"], "predictor": r["predictor"], "los_deviation_rms": r["los_deviation_rms"],
              "capture_rate": r["capture_rate"], "capture_time_mean": r["capture_time_mean"]}
             for r in rows if r["scenario"] == scenario_name and r["case"] == "delay"]
    n = predictor_stops_helping(sweep)
    if n is None:
        return f"{scenario_name}: the predictor lowers the LOS deviation at every n > 0 tried."
    return f"{scenario_name}: the predictor stops helping at n = {n} (its LOS deviation is no lower than without it)."


# ------------------------------------------------------------------------------------- main

def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="los_evaluate", description=__doc__.split("\n")[0])
    parser.add_argument("--runs", type=int, default=200, help="Monte Carlo runs per case (seeds 0 .. runs-1)")
    parser.add_argument("--speed-runs", type=int, default=1000, help="runs of the speed comparison")
    parser.add_argument("--out", type=Path, default=Path("runs") / "evaluation")
    parser.add_argument("--quick", action="store_true", help="50 runs per case, 200 for the speed comparison")
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    if args.quick:
        args.runs, args.speed_runs = 50, 200
    if args.runs < 2 or args.speed_runs < 1:
        print("los_evaluate: error: --runs must be >= 2 and --speed-runs >= 1", file=sys.stderr)
        return 2
    from los_observer.evaluation import plots as evaluation_plots

    args.out.mkdir(parents=True, exist_ok=True)
    started = time.perf_counter()
    sections = [f"## Monte Carlo evaluation\n\n`los_evaluate --runs {args.runs}` -- {machine_line()}"]
    report: dict[str, Any] = {"runs": args.runs}

    timing = speed(args.speed_runs)
    report["speed"] = timing
    sections.append(
        f"### Speed\n\n{timing['runs']} runs of 6.3a: batched {timing['batched_s']:.1f} s; the per-run core "
        f"{timing['per_run_s']:.2f} s a run (mean of {timing['per_run_samples']}), {timing['looped_s']:.0f} s looped: "
        f"x{timing['speed_up']:.0f}.")

    report["estimation"] = {}
    for scenario in (scenarios.load("6.3a"), consistent_6_3a()):
        result = run(scenario, args.runs)
        skip = int(round(SKIP_SECONDS / scenario.sample_time))
        metrics = evaluation.estimation_metrics(result, skip_steps=skip)
        report["estimation"][scenario.name] = evaluation.to_json(metrics.summary())
        stem = scenario.name.replace(".", "_")
        evaluation_plots.plot_position_rmse(metrics, args.out / f"rmse_{stem}.png",
                                            title=f"{scenario.name}, {args.runs} runs")
        evaluation_plots.plot_nees(metrics, args.out / f"nees_{stem}.png", title=f"{scenario.name}, {args.runs} runs")
        sections.append(f"### Estimation, {scenario.name} ({args.runs} runs, overall numbers from t = "
                        f"{SKIP_SECONDS:g} s)\n\n{estimation_table(metrics)}\n\n![RMSE](rmse_{stem}.png) "
                        f"![NEES](nees_{stem}.png)")

    rows = guidance_rows(scenarios.load("6.4"), args.runs) + guidance_rows(scenarios.load("6.3a"), args.runs)
    report["guidance"] = evaluation.to_json(rows)
    verdicts = []
    for name in ("6.4", "6.3a"):
        sweep = [{"n": r["n"], "predictor": r["predictor"], "los_deviation_rms": r["los_deviation_rms"],
                  "capture_rate": r["capture_rate"], "capture_time_mean": r["capture_time_mean"]}
                 for r in rows if r["scenario"] == name and r["case"] == "delay"]
        stem = name.replace(".", "_")
        evaluation_plots.plot_delay_sweep(sweep, args.out / f"delay_sweep_{stem}.png",
                                          title=f"{name}, {args.runs} runs")
        verdicts.append(predictor_verdict(rows, name))
    sections.append(f"### Guidance ({args.runs} runs per case)\n\n{guidance_table(rows)}\n\n" + " ".join(verdicts)
                    + "\n\n![delay 6.4](delay_sweep_6_4.png) ![delay 6.3a](delay_sweep_6_3a.png)")
    sections.append(f"(evaluation took {time.perf_counter() - started:.0f} s)")
    text = "\n\n".join(sections) + "\n"
    (args.out / "evaluation.md").write_text(text)
    (args.out / "evaluation.json").write_text(json.dumps(evaluation.to_json(report), indent=2))
    print(text)
    print(f"los_evaluate: wrote {args.out / 'evaluation.md'} and its plots")
    return 0


if __name__ == "__main__":
    sys.exit(main())
