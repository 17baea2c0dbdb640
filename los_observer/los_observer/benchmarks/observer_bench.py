"""``los_bench_observer``: time per fused step of the observer core against the number of sensors.

    los_bench_observer                       # N = 1, 2, 4, 8, 16; 300 timed steps after 50 warm-up
    los_bench_observer --sizes 2 4 --steps 1000 --scenario 6.4

One step is ``Observer.step`` (los_observer.observer.core.observer) as the observer node runs it per
sample: the target and the robot tracker (N local EKFs, the cross-covariance of every pair
(34), the scalar-weighted fusion (35)-(37)) and the LOS command, without and with the
centralised EKF (the node runs without it; the offline simulator with it). The configuration
is the scenario's (``ObserverConfig.from_scenario``) with its N sensors replaced by N sensors
evenly spaced on a circle around the target's start, each with the scenario's first sensor's
noise. Target and robot move on straight lines; the measurements are drawn beforehand from
``numpy.random.default_rng(seed)``, so only the observer is timed (``time.perf_counter`` around
each step). Printed: median and p90 per step, steps per second, and the growth exponent a of
t ~ N^a (least squares in log-log, over all N and over N >= 4).
"""
from __future__ import annotations

import argparse
import gc
import math
import sys
import time
from dataclasses import replace

import numpy as np
from los_interfaces_py.measurement import range_bearing

from los_interfaces_py import scenario as scenarios
from los_observer.benchmarks import common, stats
from los_observer.observer.core.config import ObserverConfig
from los_observer.observer.core.observer import Observer
from los_observer.observer.core.config import SensorModel

PROG = "los_bench_observer"


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog=PROG, description=__doc__.split("\n")[0])
    parser.add_argument("--scenario", default="6.3a", help="scenario whose observer settings are used")
    parser.add_argument("--sizes", type=int, nargs="+", default=[1, 2, 4, 8, 16], help="numbers of sensors N")
    parser.add_argument("--steps", type=int, default=300, help="timed steps per configuration")
    parser.add_argument("--warmup", type=int, default=50, help="untimed steps before them")
    parser.add_argument("--radius", type=float, default=150.0, help="radius of the sensors' circle [m]")
    parser.add_argument("--seed", type=int, default=0)
    return parser


def sensor_ring(centre: tuple[float, float], radius: float, n: int, sigma_range: float,
                sigma_bearing: float) -> tuple[SensorModel, ...]:
    """N sensors evenly spaced on a circle around ``centre``."""
    return tuple(SensorModel((centre[0] + radius * math.cos(2 * math.pi * i / n),
                              centre[1] + radius * math.sin(2 * math.pi * i / n)), sigma_range, sigma_bearing)
                 for i in range(n))


def synthetic_measurements(scenario: scenarios.Scenario, sensors: tuple[SensorModel, ...], steps: int,
                           rng: np.random.Generator) -> list[tuple[float, dict, dict]]:
    """(t, {i: [range, bearing]} of the target, the same of the robot) for ``steps`` samples."""
    ts = scenario.sample_time
    target0 = np.array(scenario.target.motion.start_position, dtype=float)
    robot0 = np.array(scenario.robot.start, dtype=float)
    v_t = scenario.target.motion.speed * np.array([math.cos(2.5), math.sin(2.5)])
    towards = target0 - robot0
    v_r = abs(scenario.robot.speed) * towards / max(np.linalg.norm(towards), 1e-9) * 0.5
    noise = np.array([[s.sigma_range, s.sigma_bearing] for s in sensors])
    samples = []
    for k in range(steps):
        t = k * ts
        target, robot = target0 + v_t * t, robot0 + v_r * t
        z_t = {i: range_bearing(target, s.position) + noise[i] * rng.standard_normal(2) for i, s in enumerate(sensors)}
        z_r = {i: range_bearing(robot, s.position) + noise[i] * rng.standard_normal(2) for i, s in enumerate(sensors)}
        samples.append((t, z_t, z_r))
    return samples


def time_steps(config: ObserverConfig, samples, warmup: int, with_centralised: bool) -> list[float]:
    """Seconds per ``Observer.step`` for the samples after the first ``warmup``."""
    observer = Observer(config, with_centralised=with_centralised)
    times = []
    gc_was_enabled = gc.isenabled()
    gc.disable()
    try:
        for k, (t, z_t, z_r) in enumerate(samples):
            start = time.perf_counter()
            observer.step_one(t, z_t, z_r)
            elapsed = time.perf_counter() - start
            if k >= warmup:
                times.append(elapsed)
    finally:
        if gc_was_enabled:
            gc.enable()
    return times


def run(args: argparse.Namespace) -> list[dict]:
    scenario = scenarios.load(args.scenario)
    base = ObserverConfig.from_scenario(scenario)
    first = base.sensors[0]
    rows = []
    for n in args.sizes:
        sensors = sensor_ring(scenario.target.motion.start_position, args.radius, n, first.sigma_range,
                              first.sigma_bearing)
        config = replace(base, sensors=sensors)
        samples = synthetic_measurements(scenario, sensors, args.warmup + args.steps, np.random.default_rng(args.seed))
        row = {"n": n}
        for centralised in (False, True):
            summary = stats.summarise(time_steps(config, samples, args.warmup, centralised))
            row["central" if centralised else "fused"] = summary
        rows.append(row)
    return rows


def growth_text(rows: list[dict], key: str, smallest: int = 1) -> str:
    chosen = [r for r in rows if r["n"] >= smallest]
    if len({r["n"] for r in chosen}) < 2:
        return "-"
    return f"{stats.growth_exponent([r['n'] for r in chosen], [r[key].p50 for r in chosen]):.2f}"


def format_table(rows: list[dict], args: argparse.Namespace, argv) -> str:
    table_rows = []
    for r in rows:
        f, c = r["fused"], r["central"]
        table_rows.append([r["n"], f"{f.p50 * 1e3:.3f}", f"{f.p90 * 1e3:.3f}", f"{1.0 / f.p50:,.0f}",
                           f"{c.p50 * 1e3:.3f}", f"{c.p90 * 1e3:.3f}", f"{c.p50 / f.p50:.2f}"])
    table = common.markdown_table(
        ["N sensors", "fused step p50 [ms]", "p90 [ms]", "steps/s (p50)", "with centralised EKF p50 [ms]", "p90 [ms]",
         "ratio"], table_rows)
    largest = sorted({r["n"] for r in rows})[-2:]
    growth = (f"Growth t ~ N^a of the median (log-log least squares): without the centralised EKF a = "
              f"{growth_text(rows, 'fused')} over all N, {growth_text(rows, 'fused', 4)} over N >= 4, "
              f"{growth_text(rows, 'fused', largest[0])} from N = {largest[0]} to {largest[-1]}; with it a = "
              f"{growth_text(rows, 'central')}, {growth_text(rows, 'central', 4)}, "
              f"{growth_text(rows, 'central', largest[0])}.")
    setup = (f"Observer.step (target + robot trackers and the LOS command) on scenario {args.scenario}'s settings, "
             f"N sensors on a {args.radius:g} m circle around the target's start, {args.steps} timed steps after "
             f"{args.warmup} warm-up, measurements from default_rng({args.seed}).")
    return "\n".join([common.header(f"{PROG}: observer core time per fused step",
                                    common.command_line(PROG, argv)), setup, "", table, "", growth])


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        scenarios.load(args.scenario)
    except scenarios.ScenarioError as error:
        print(f"{PROG}: error: {error}", file=sys.stderr)
        return 2
    if args.steps < 1 or args.warmup < 0 or any(n < 1 for n in args.sizes) or args.radius <= 0:
        print(f"{PROG}: error: --steps >= 1, --warmup >= 0, --sizes >= 1 and --radius > 0 required", file=sys.stderr)
        return 2
    print(format_table(run(args), args, argv), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
