"""``los_bench_latency``: wall-clock latency from a detection to its command on robot/cmd,
through the real graph at zero injected delay, against the floor of one relay hop.

    los_bench_latency                        # 6.2a, n = 0, rate x1, until capture
                                             # (45 s sim at most)
    los_bench_latency --scenario 6.4 --rate 2 --time-limit 30
    los_bench_latency --executors            # one relay hop per rclpy executor (no graph)

It runs ``los_graph SCENARIO --delay-steps 0 --no-record`` (every node its own process, sim time)
and, in this process, a probe node (benchmarks.probe) that notes the wall-clock arrival
(``time.perf_counter``) of every ``<sensor>/detections``, ``observer/cmd`` and ``robot/cmd``
message. With n = 0 a command carries the stamp of the sample it was computed from, so each
command is matched to its detections by stamp: end to end = arrival of the command on
robot/cmd - arrival of the sample's last detection (the one that completes the sample and
lets the observer fuse), also from the first. Both ends are arrival times at the same probe,
so the probe's own delivery delay cancels to first order. The same run measures the floor:
the probe publishes a ping every 50 ms to a second ``command_link`` process (delay 0, wall
time) that relays it to a pong topic, the same raw relay the graph's link is; ping -> pong is
two DDS transfers and one relay, measured before the graph starts (idle) and while it runs.
(n = 0 acts one sample later at the robot, the one-sample hold of README "Timing"; that is sim
time and not part of this wall-clock latency.)
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

from los_interfaces_py import scenario as scenarios
from los_observer import reporting
from los_observer.benchmarks import common, stats
from los_observer.benchmarks.probe import LatencyProbe, start_relay, stop_process

PROG = "los_bench_latency"


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        allow_abbrev=False, prog=PROG, description=__doc__.split("\n")[0]
    )
    parser.add_argument("--scenario", default="6.2a")
    parser.add_argument(
        "--rate", type=float, default=1.0, help="sim-clock rate factor of the graph"
    )
    parser.add_argument(
        "--time-limit",
        type=float,
        default=45.0,
        help=(
            "sim seconds at most (6.2a captures at 41.1 s; a run that does not capture stops here)"
        ),
    )
    parser.add_argument(
        "--idle-pings", type=float, default=3.0, help="wall seconds of pings before the graph"
    )
    parser.add_argument("--ping-hz", type=float, default=20.0)
    parser.add_argument(
        "--domain-id", type=int, default=None, help="ROS_DOMAIN_ID (default: the environment's)"
    )
    parser.add_argument("--keep", type=Path, default=None, help="keep the run folder here")
    parser.add_argument(
        "--executors",
        action="store_true",
        help="instead of the graph: one relay hop spun by each rclpy executor, side by side "
        "(benchmarks.executor_bench)",
    )
    parser.add_argument(
        "--pings", type=int, default=300, help="--executors: pings per executor and round"
    )
    return parser


def run_executors(args: argparse.Namespace, argv) -> int:
    """--executors: the relay hop per executor (executor_bench), printed as one table."""
    from los_observer.benchmarks import executor_bench

    env = common.ros_environment(args.domain_id)
    domain = int(env.get("ROS_DOMAIN_ID", "0"))
    try:
        times = executor_bench.compare(env, domain, args.pings, args.ping_hz)
    except RuntimeError as error:
        print(f"{PROG}: error: {error}", file=sys.stderr)
        return 3
    lines = [
        reporting.header(
            f"{PROG}: one relay hop (ping -> relay -> pong) per rclpy executor",
            reporting.command_line(PROG, argv),
        ),
        f"{args.pings} pings per executor and round at {args.ping_hz:g} Hz, two rounds "
        "(single, gid, events, then back); the probe spins a SingleThreadedExecutor.",
        "",
        *executor_bench.table(times, args.pings),
    ]
    print("\n".join(lines), flush=True)
    return 0


def row(label: str, values_s: list[float]) -> list[str]:
    s = stats.summarise([v * 1e3 for v in values_s])
    return [label, str(s.count), reporting.fmt(s.p50), reporting.fmt(s.p99), reporting.fmt(s.max)]


@dataclass
class LatencyRun:
    """What one graph run measured: the graph's result.json, the probe's latencies [s] by
    path, the first samples end to end, the relay floor idle and during the run."""

    result: dict
    latencies: dict[str, list[float]]
    startup: list[float]
    idle: list[float]
    during: list[float]
    unanswered: int
    domain: int


def graph_arguments(args: argparse.Namespace) -> list[str]:
    """The ``los_graph`` arguments of the measured run: n = 0, free running, no bag."""
    graph_args = [
        args.scenario,
        "--delay-steps",
        "0",
        "--rate",
        f"{args.rate:g}",
        "--free-running",
        "--no-record",
    ]
    if args.time_limit:
        graph_args += ["--time-limit", f"{args.time_limit:g}"]
    return graph_args


def measure(args: argparse.Namespace, scenario: scenarios.Scenario) -> LatencyRun | str:
    """Run the relay, the idle pings and the graph with the probe spinning; the measurements,
    or the one-line error."""
    env = common.ros_environment(args.domain_id)
    domain = int(env.get("ROS_DOMAIN_ID", "0"))
    work = Path(tempfile.mkdtemp(prefix="los_bench_latency_"))
    run_dir = args.keep or work / "run"
    probe = LatencyProbe(domain, [""], [s.name for s in scenario.sensors], ping_hz=args.ping_hz)
    relay = start_relay(env, work / "relay.log")
    try:
        if not probe.wait_for_relay():
            return "the relay (command_link) did not connect"
        probe.pinging = True
        idle_start = time.perf_counter()
        probe.spin_for(args.idle_pings)
        idle_end = time.perf_counter()
        graph = common.run_graph(
            graph_arguments(args), env, run_dir, popen_hook=probe.spin_until_exit
        )
    finally:
        probe.pinging = False
        stop_process(relay)
    result = graph.result
    if result is None or result.get("failure"):
        probe.close()
        return f"the graph failed: {result.get('failure') if result else graph.stderr[-2000:]}"
    arrivals = probe.groups[""]
    measured = LatencyRun(
        result=result,
        latencies=arrivals.latencies(),
        startup=arrivals.latencies(warmup=0)["e2e_last"][:3],
        idle=probe.relay_times(idle_start, idle_end),
        during=probe.relay_times(arrivals.first_detection, arrivals.last_detection),
        unanswered=arrivals.unanswered(),
        domain=domain,
    )
    probe.close()
    return measured


def summary_line(measured: LatencyRun) -> str:
    """End to end / floor, the unanswered samples, the graph's counters, the first samples."""
    e2e = stats.summarise(measured.latencies["e2e_last"])
    floor = stats.summarise(measured.during)
    ratio = e2e.p50 / floor.p50 if floor.count and floor.p50 > 0 else math.nan
    ratio99 = e2e.p99 / floor.p99 if floor.count and floor.p99 > 0 else math.nan
    robot = measured.result.get("robot", {})
    observer = measured.result.get("observer", {})
    first_samples = ", ".join(f"{v * 1e3:.1f}" for v in measured.startup)
    return (
        f"End to end / floor (during the run): p50 {reporting.fmt(ratio, 2)}x, p99 "
        f"{reporting.fmt(ratio99, 2)}x. Samples without a command on robot/cmd: "
        f"{measured.unanswered}. Graph "
        f"counters: robot commands_late {robot.get('commands_late', '-')} (n = 0: a command "
        f"arriving after its stamp's /clock tick), max_command_age_ms "
        f"{robot.get('max_command_age_ms', '-')}, observer fused_with_missing_sensor "
        f"{observer.get('fused_with_missing_sensor', '-')}. The first three samples (left out "
        f"above): {first_samples} ms end to end."
    )


def format_run(
    args: argparse.Namespace, argv, scenario: scenarios.Scenario, measured: LatencyRun
) -> str:
    """The header, the run's line, the table of paths and the summary."""
    lat, result = measured.latencies, measured.result
    rows = [
        row("detection (last sensor of the sample) -> robot/cmd: end to end", lat["e2e_last"]),
        row("detection (first sensor) -> robot/cmd", lat["e2e_first"]),
        row("  of which: last detection -> observer/cmd (observer)", lat["observer"]),
        row("  of which: observer/cmd -> robot/cmd (command_link, delay 0)", lat["link"]),
        row("floor: ping -> command_link (delay 0) -> pong, during the run", measured.during),
        row("floor: the same, idle (before the graph started)", measured.idle),
    ]
    capture = (
        f"captured at {result['capture_time']:.2f} s" if result.get("captured") else "not captured"
    )
    lines = [
        reporting.header(
            f"{PROG}: detection -> command latency through the graph (wall clock)",
            reporting.command_line(PROG, argv),
        ),
        (
            f"Scenario {scenario.name}, n = 0, rate x{args.rate:g}, no bag; {capture}, "
            f"{result['samples']} samples; probe in the benchmark process; "
            f"ROS_DOMAIN_ID={measured.domain}."
        ),
        "",
        reporting.markdown_table(["path", "samples", "p50 [ms]", "p99 [ms]", "max [ms]"], rows),
        "",
        summary_line(measured),
    ]
    return "\n".join(lines)


def run(args: argparse.Namespace, argv) -> int:
    scenario = scenarios.load(args.scenario)
    measured = measure(args, scenario)
    if isinstance(measured, str):
        print(f"{PROG}: error: {measured}", file=sys.stderr)
        return 3
    print(format_run(args, argv, scenario, measured), flush=True)
    return 0


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        scenarios.load(args.scenario)
        if not (args.rate > 0 and math.isfinite(args.rate)):
            raise scenarios.ScenarioError("--rate: must be > 0")
    except scenarios.ScenarioError as error:
        print(f"{PROG}: error: {error}", file=sys.stderr)
        return 2
    if args.pings < 1 or not (args.ping_hz > 0 and math.isfinite(args.ping_hz)):
        print(f"{PROG}: error: --pings must be >= 1 and --ping-hz > 0", file=sys.stderr)
        return 2
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    return run_executors(args, argv) if args.executors else run(args, argv)


if __name__ == "__main__":
    sys.exit(main())
