"""``los_offline_sim``: run one scenario offline (no ROS), print the result, write a PNG.

    los_offline_sim 6.2a                       # a bundled paper scenario by name
    los_offline_sim my_scenario.yaml --seed 3  # any scenario file, one Monte Carlo seed
    los_offline_sim 6.4 --no-predictor         # the same delay without compensation
    los_offline_sim 6.4 --corrupt sensor_2:5:20:offset   # plausible wrong detections for 15 s

Exit status: 0 captured, 1 not captured within the scenario's duration, 2 invalid input.
"""

from __future__ import annotations

import argparse
import json
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np

from los_interfaces_py import scenario as scenarios
from los_observer.simulation.offline import SimulationResult, simulate
from los_target_sim.core.corruption import CorruptionError, corruption_specs, parse_corruption


def format_result(result: SimulationResult) -> str:
    """A short, fixed-width result table."""

    def row(label: str, value: str) -> str:
        return f"  {label:<30}{value}"

    capture = (
        f"yes, at t = {result.capture_time:.2f} s"
        if result.captured
        else "no (time limit reached)"
    )
    delay = (
        f"n = {result.delay_steps} samples, "
        + ("n-step predictor on" if result.predictor else "no compensation")
        if result.delay_steps
        else "none"
    )
    lines = [
        f"scenario {result.scenario}"
        + ("" if result.run_seed is None else f" (run seed {result.run_seed})"),
        row("command delay", delay),
        row("captured", capture),
        row("miss distance", f"{result.miss_distance:.3f} m"),
        row(
            "LOS deviation",
            f"rms {result.los_deviation_rms:.3f} m, max {result.los_deviation_max:.3f} m",
        ),
        row("law saturated (Assump. 3.1)", f"{result.saturated_steps} steps"),
        "  position RMSE [m]              "
        + "  ".join(f"{name:>12}" for name in result.target_rmse),
        row("  target", "  ".join(f"{v:12.3f}" for v in result.target_rmse.values())),
        row("  robot", "  ".join(f"{v:12.3f}" for v in result.robot_rmse.values())),
    ]
    left_out = left_out_rows(result)
    return "\n".join(lines + [row(label, value) for label, value in left_out])


def left_out_rows(result: SimulationResult) -> list[tuple[str, str]]:
    """(label, value) per sensor the health monitor left out of a track's fusion: the steps
    [first, last] of each stretch out."""
    rows = []
    h = result.history
    for track in ("target", "robot"):
        in_fusion = getattr(h, track).in_fusion
        if in_fusion is None:
            continue
        for i, name in enumerate(result.sensor_names):
            out = np.flatnonzero(in_fusion[:, i] == 0)
            if not len(out):
                continue
            breaks = np.flatnonzero(np.diff(out) > 1)
            starts, ends = np.r_[out[0], out[breaks + 1]], np.r_[out[breaks], out[-1]]
            spans = ", ".join(f"{h.t[a]:.2f}-{h.t[b]:.2f} s" for a, b in zip(starts, ends))
            rows.append((f"{name} left out ({track})", spans))
    return rows


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        allow_abbrev=False, prog="los_offline_sim", description=__doc__.split("\n")[0]
    )
    parser.add_argument(
        "scenario",
        nargs="?",
        default=scenarios.DEFAULT_SCENARIO,
        help=f"bundled scenario name or YAML path (default {scenarios.DEFAULT_SCENARIO})",
    )
    parser.add_argument(
        "--seed", type=int, default=None, help="Monte Carlo run seed (varies all sensor noise)"
    )
    parser.add_argument(
        "--delay-steps", type=int, default=None, help="override the command delay n [samples]"
    )
    parser.add_argument(
        "--no-predictor", action="store_true", help="no delay compensation (law on t_k estimates)"
    )
    parser.add_argument(
        "--correction-gain",
        type=float,
        default=None,
        help="override k [1/s] of the LOS correction (0 = the paper's law)",
    )
    parser.add_argument(
        "--plot", type=Path, default=None, help="PNG path (default runs/offline_<scenario>.png)"
    )
    parser.add_argument("--no-plot", action="store_true", help="do not write a PNG")
    parser.add_argument(
        "--json", type=Path, default=None, help="also write the scalar results as JSON"
    )
    parser.add_argument(
        "--list",
        action="store_true",
        help="list the bundled scenarios (the paper's, the hard cases), exit",
    )
    parser.add_argument(
        "--corrupt",
        type=_corrupt,
        action="append",
        default=[],
        metavar="SENSOR:START:END[:KIND]",
        help="the sensor's detections in [START, END) s are plausible wrong values "
        "(KIND offset, random or stale; as los_graph --corrupt) (repeatable)",
    )
    return parser


def _corrupt(text: str) -> tuple[str, float, float, str]:
    try:
        return parse_corruption(text)
    except CorruptionError as error:
        raise argparse.ArgumentTypeError(str(error)) from None


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    if args.list:
        for name in scenarios.list_bundled() + scenarios.list_own():
            print(f"{name:22} {scenarios.load(name).description}")
        return 0
    try:
        scenario = scenarios.load(args.scenario)
        if args.correction_gain is not None:
            scenario = replace(
                scenario, guidance=replace(scenario.guidance, correction_gain=args.correction_gain)
            )
            if args.correction_gain < 0:
                raise scenarios.ScenarioError("--correction-gain: must be >= 0")
        if args.delay_steps is not None and args.delay_steps < 0:
            raise scenarios.ScenarioError("--delay-steps: must be >= 0")
        corruptions = corruption_specs(args.corrupt)
        unknown = sorted(set(corruptions) - {s.name for s in scenario.sensors})
        if unknown:
            raise CorruptionError(f"no sensor {unknown[0]} in scenario {scenario.name}")
    except (scenarios.ScenarioError, CorruptionError) as error:
        prefix = "--corrupt: " if isinstance(error, CorruptionError) else ""
        print(f"los_offline_sim: error: {prefix}{error}", file=sys.stderr)
        return 2
    result = simulate(
        scenario,
        run_seed=args.seed,
        delay_steps=args.delay_steps,
        predictor=False if args.no_predictor else None,
        corruptions=corruptions,
    )
    print(format_result(result))
    if not args.no_plot:
        from los_observer.simulation.run_plot import (
            plot_trajectories,
        )  # matplotlib only when a plot is wanted

        path = args.plot or Path("runs") / f"offline_{scenario.name}.png"
        print(f"  trajectory plot               {plot_trajectories(scenario, result, path)}")
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(result.summary(), indent=2))
    return 0 if result.captured else 1


if __name__ == "__main__":
    sys.exit(main())
