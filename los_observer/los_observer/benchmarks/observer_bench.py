"""``los_bench_observer``: time per fused step of the observer core against the number of sensors.

    los_bench_observer                       # N = 1, 2, 4, 8, 16; 300 timed steps after 50 warm-up
    los_bench_observer --sizes 2 4 --steps 1000 --scenario 6.4

One step is ``Observer.step`` (los_observer.observer.core.observer) as the observer node runs it
per sample: the target and the robot tracker (N local EKFs, the cross-covariance of every pair
(34), the scalar-weighted fusion (35)-(37)) and the LOS command, without and with the
centralised EKF (the node runs without it; the offline simulator with it). The configuration
is the scenario's (``ObserverConfig.from_scenario``) with its N sensors replaced by N sensors
evenly spaced on a circle around the target's start, each with the scenario's first sensor's
noise. Target and robot move on straight lines; the measurements are drawn beforehand from
``numpy.random.default_rng(seed)``, so only the observer is timed (``time.perf_counter`` around
each step). Printed: median and p90 per step, steps per second, and the growth exponent a of
t ~ N^a (least squares in log-log, over all N and over N >= 4); then, measured in the same
process, one EKF step (predict + range-bearing update) of filterpy, of Stone Soup (an optional
benchmark extra, ``requirements-bench.txt``; "Stone Soup not installed" without it) and of the
core's ``ekf`` functions, and the observer's step at N = 2 as a multiple of each.
"""

from __future__ import annotations

import argparse
import gc
import math
import sys
import time
from dataclasses import replace
from datetime import datetime, timedelta

import numpy as np

from los_interfaces_py import scenario as scenarios
from los_interfaces_py.measurement import range_bearing
from los_observer import reporting
from los_observer.benchmarks import stats
from los_observer.observer.core.config import ObserverConfig, SensorModel
from los_observer.observer.core.observer import Observer

PROG = "los_bench_observer"


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        allow_abbrev=False, prog=PROG, description=__doc__.split("\n")[0]
    )
    parser.add_argument(
        "--scenario", default="6.3a", help="scenario whose observer settings are used"
    )
    parser.add_argument(
        "--sizes", type=int, nargs="+", default=[1, 2, 4, 8, 16], help="numbers of sensors N"
    )
    parser.add_argument("--steps", type=int, default=300, help="timed steps per configuration")
    parser.add_argument("--warmup", type=int, default=50, help="untimed steps before them")
    parser.add_argument(
        "--radius", type=float, default=150.0, help="radius of the sensors' circle [m]"
    )
    parser.add_argument("--seed", type=int, default=0)
    return parser


def sensor_ring(
    centre: tuple[float, float], radius: float, n: int, sigma_range: float, sigma_bearing: float
) -> tuple[SensorModel, ...]:
    """N sensors evenly spaced on a circle around ``centre``."""
    return tuple(
        SensorModel(
            (
                centre[0] + radius * math.cos(2 * math.pi * i / n),
                centre[1] + radius * math.sin(2 * math.pi * i / n),
            ),
            sigma_range,
            sigma_bearing,
        )
        for i in range(n)
    )


def synthetic_measurements(
    scenario: scenarios.Scenario,
    sensors: tuple[SensorModel, ...],
    steps: int,
    rng: np.random.Generator,
) -> list[tuple[float, dict, dict]]:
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
        z_t = {
            i: range_bearing(target, s.position) + noise[i] * rng.standard_normal(2)
            for i, s in enumerate(sensors)
        }
        z_r = {
            i: range_bearing(robot, s.position) + noise[i] * rng.standard_normal(2)
            for i, s in enumerate(sensors)
        }
        samples.append((t, z_t, z_r))
    return samples


def time_steps(
    config: ObserverConfig, samples, warmup: int, with_centralised: bool
) -> list[float]:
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


def _ekf_samples(steps: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """A start and ``steps`` noisy range-bearing measurements of a constant-velocity target."""
    rng = np.random.default_rng(seed)
    truth = np.array([100.0, 2.0, 50.0, -1.0])
    z = []
    for k in range(steps):
        position = truth[[0, 2]] + 0.1 * k * truth[[1, 3]]
        z.append(range_bearing(position, (0.0, 0.0)) + rng.standard_normal(2) * [1.0, 0.01])
    return truth, np.array(z)


def _timed(step, inputs) -> list[float]:
    """Seconds of each ``step(input)``, the garbage collector off (as ``time_steps``)."""
    times = []
    gc_was_enabled = gc.isenabled()
    gc.disable()
    try:
        for item in inputs:
            start = time.perf_counter()
            step(item)
            times.append(time.perf_counter() - start)
    finally:
        if gc_was_enabled:
            gc.enable()
    return times


def _filterpy_steps(x0, p0, f, q, r, z) -> list[float]:
    """filterpy's ExtendedKalmanFilter: predict + update per measurement, one run."""
    from filterpy.kalman import ExtendedKalmanFilter

    from los_interfaces_py.measurement import (
        range_bearing_residual,
        state_range_bearing,
        state_range_bearing_jacobian,
    )

    reference, sensor = ExtendedKalmanFilter(dim_x=4, dim_z=2), np.zeros(2)
    reference.x, reference.P, reference.F, reference.Q, reference.R = (
        x0.reshape(4, 1),
        p0.copy(),
        f,
        q,
        r,
    )

    def step(zk):
        reference.predict()
        reference.update(
            zk.reshape(2, 1),
            state_range_bearing_jacobian,
            state_range_bearing,
            args=(sensor,),
            hx_args=(sensor,),
            residual=range_bearing_residual,
        )

    return _timed(step, z)


def _stonesoup_steps(x0, p0, f, q, r, z) -> list[float] | None:
    """Stone Soup's ExtendedKalmanPredictor + ExtendedKalmanUpdater on the same model (F and Q
    time-invariant, the sensor at the origin measuring [bearing, range]), one run; None when
    Stone Soup is not installed (``requirements-bench.txt``)."""
    try:
        from stonesoup.models.measurement.nonlinear import CartesianToBearingRange
        from stonesoup.models.transition.linear import (
            LinearGaussianTimeInvariantTransitionModel,
        )
        from stonesoup.predictor.kalman import ExtendedKalmanPredictor
        from stonesoup.types.detection import Detection
        from stonesoup.types.hypothesis import SingleHypothesis
        from stonesoup.types.state import GaussianState
        from stonesoup.updater.kalman import ExtendedKalmanUpdater
    except ImportError:
        return None
    transition = LinearGaussianTimeInvariantTransitionModel(
        transition_matrix=f, covariance_matrix=q
    )
    sensor = CartesianToBearingRange(
        ndim_state=4, mapping=(0, 2), noise_covar=np.diag([r[1, 1], r[0, 0]])
    )
    predictor, updater = ExtendedKalmanPredictor(transition), ExtendedKalmanUpdater(sensor)
    start = datetime(2000, 1, 1)
    state = [GaussianState(x0.reshape(4, 1), p0.copy(), timestamp=start)]
    detections = [
        Detection(
            np.array([[zk[1]], [zk[0]]]),
            timestamp=start + timedelta(seconds=0.1 * (k + 1)),
            measurement_model=sensor,
        )
        for k, zk in enumerate(z)
    ]

    def step(detection):
        prediction = predictor.predict(state[0], timestamp=detection.timestamp)
        state[0] = updater.update(SingleHypothesis(prediction, detection))

    return _timed(step, detections)


def time_ekf_engines(steps: int, seed: int, runs: int = 1000) -> dict:
    """The median seconds per EKF step (predict + range-bearing update, one filter, one run)
    of filterpy's ExtendedKalmanFilter, of Stone Soup's EKF (None when not installed) and of
    the core's functions (``ekf.LocalEKF``), and the mean per run of the core's functions over
    ``runs`` runs at once, all measured in this process."""
    from los_observer.observer.core import ekf
    from los_observer.observer.core.ncv import process_noise, transition_matrix

    x0, z = _ekf_samples(steps, seed)
    p0, r = np.diag([1.0, 4.0, 1.0, 4.0]), np.diag([1.0, 1e-4])
    f, q = transition_matrix(0.1), process_noise(0.1, 0.5)
    filterpy_steps = _filterpy_steps(x0, p0, f, q, r, z)
    stonesoup_steps = _stonesoup_steps(x0, p0, f, q, r, z)
    one = ekf.LocalEKF((0.0, 0.0), 1.0, 0.01, 0.5)
    one.initialise(x0, p0)

    def core_step(zk):
        one.predict(0.1)
        one.update(zk)

    core_steps = _timed(core_step, z)
    x, p = np.tile(x0, (runs, 1)), np.tile(p0, (runs, 1, 1))
    positions, batch_steps = np.zeros((runs, 1, 2)), max(steps // 20, 1)
    start = time.perf_counter()
    for zk in z[:batch_steps]:
        x, p = ekf.predict(x, p, f, q)
        x, p, _ = ekf.update(x, p, np.tile(zk, (runs, 1)), positions, r)
    batched_step = (time.perf_counter() - start) / batch_steps / runs
    return {
        "filterpy": float(np.median(filterpy_steps)),
        "stonesoup": None if stonesoup_steps is None else float(np.median(stonesoup_steps)),
        "core": float(np.median(core_steps)),
        "batched": batched_step,
        "runs": runs,
    }


def engine_table(t: dict) -> str:
    rows = [["filterpy ExtendedKalmanFilter, one run", f"{t['filterpy'] * 1e6:.1f}", "1.00"]]
    if t["stonesoup"] is not None:
        rows.append(
            [
                "Stone Soup ExtendedKalmanPredictor + ExtendedKalmanUpdater, one run",
                f"{t['stonesoup'] * 1e6:.1f}",
                f"{t['stonesoup'] / t['filterpy']:.2f}",
            ]
        )
    rows += [
        [
            "core (ekf.predict + ekf.update), one run",
            f"{t['core'] * 1e6:.1f}",
            f"{t['core'] / t['filterpy']:.2f}",
        ],
        [
            f"core, {t['runs']} runs at once (mean per run)",
            f"{t['batched'] * 1e6:.2f}",
            f"{t['batched'] / t['filterpy']:.3f}",
        ],
    ]
    missing = (
        ""
        if t["stonesoup"] is not None
        else "\n\nStone Soup not installed (`.venv/bin/pip install -r requirements-bench.txt`)."
    )
    return (
        "One EKF step (predict + range-bearing update), same process, median per step:\n\n"
        + reporting.markdown_table(["engine", "time per step [us]", "ratio to filterpy"], rows)
        + missing
    )


def comparison_text(rows: list[dict], engines: dict) -> str:
    """The observer's step (N = 2 if measured, else the smallest N; without the centralised
    EKF, as the node runs it) against one EKF step of filterpy and of Stone Soup."""
    row = next((r for r in rows if r["n"] == 2), min(rows, key=lambda r: r["n"]))
    step = row["fused"].p50
    parts = [f"{step / engines['filterpy']:.1f} x one filterpy EKF step"]
    if engines["stonesoup"] is not None:
        parts.append(f"{step / engines['stonesoup']:.2f} x one Stone Soup EKF step")
    else:
        parts.append("Stone Soup not installed")
    return (
        f"Observer core step, N = {row['n']}, without the centralised EKF (the node's step): "
        f"p50 {step * 1e3:.3f} ms = " + ", ".join(parts) + " (medians, this process, this run)."
    )


def run(args: argparse.Namespace) -> list[dict]:
    scenario = scenarios.load(args.scenario)
    base = ObserverConfig.from_scenario(scenario)
    first = base.sensors[0]
    rows = []
    for n in args.sizes:
        sensors = sensor_ring(
            scenario.target.motion.start_position,
            args.radius,
            n,
            first.sigma_range,
            first.sigma_bearing,
        )
        config = replace(base, sensors=sensors)
        samples = synthetic_measurements(
            scenario, sensors, args.warmup + args.steps, np.random.default_rng(args.seed)
        )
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
    engines = time_ekf_engines(args.steps + args.warmup, args.seed)
    table_rows = []
    for r in rows:
        f, c = r["fused"], r["central"]
        table_rows.append(
            [
                r["n"],
                f"{f.p50 * 1e3:.3f}",
                f"{f.p90 * 1e3:.3f}",
                f"{1.0 / f.p50:,.0f}",
                f"{c.p50 * 1e3:.3f}",
                f"{c.p90 * 1e3:.3f}",
                f"{c.p50 / f.p50:.2f}",
            ]
        )
    table = reporting.markdown_table(
        [
            "N sensors",
            "fused step p50 [ms]",
            "p90 [ms]",
            "steps/s (p50)",
            "with centralised EKF p50 [ms]",
            "p90 [ms]",
            "ratio",
        ],
        table_rows,
    )
    largest = sorted({r["n"] for r in rows})[-2:]
    growth = (
        f"Growth t ~ N^a of the median (log-log least squares): without the centralised EKF a = "
        f"{growth_text(rows, 'fused')} over all N, {growth_text(rows, 'fused', 4)} over N >= 4, "
        f"{growth_text(rows, 'fused', largest[0])} from N = {largest[0]} to {largest[-1]}; with "
        f"it a = {growth_text(rows, 'central')}, {growth_text(rows, 'central', 4)}, "
        f"{growth_text(rows, 'central', largest[0])}."
    )
    setup = (
        f"Observer.step (target + robot trackers and the LOS command) on scenario "
        f"{args.scenario}'s settings, N sensors on a {args.radius:g} m circle around the target's "
        f"start, {args.steps} timed steps after {args.warmup} warm-up, measurements from "
        f"default_rng({args.seed})."
    )
    return "\n".join(
        [
            reporting.header(
                f"{PROG}: observer core time per fused step", reporting.command_line(PROG, argv)
            ),
            setup,
            "",
            table,
            "",
            growth,
            "",
            engine_table(engines),
            "",
            comparison_text(rows, engines),
        ]
    )


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        scenarios.load(args.scenario)
    except scenarios.ScenarioError as error:
        print(f"{PROG}: error: {error}", file=sys.stderr)
        return 2
    if args.steps < 1 or args.warmup < 0 or any(n < 1 for n in args.sizes) or args.radius <= 0:
        print(
            f"{PROG}: error: --steps >= 1, --warmup >= 0, --sizes >= 1 and --radius > 0 required",
            file=sys.stderr,
        )
        return 2
    print(format_table(run(args), args, argv), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
