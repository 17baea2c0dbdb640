"""``los_bench_scale``: K independent groups (target, sensors, observer, link, robot; group i in
the namespace /g<i>) in one graph with one sim_clock: capture, CPU per node and latency.

    los_bench_scale                          # K = 1, 2, 4, 8, 16 on 6.4 with n = 0, at x1
    los_bench_scale --groups 1 2 4 --scenario 6.2a --rate 2

Each K is one ``los_graph SCENARIO --groups K --delay-steps 0 --no-record`` run (K = 1 runs in
the root namespace, as ``los_graph`` does by default). From result.json: whether every group
captured, the spread of the capture times (the groups are identical, same seeds: any spread
is timing), the samples fused with a missing sensor and the largest command age over the
groups, and the CPU of every process (``/proc/<pid>/stat`` utime + stime while the clock
ran, over that wall time: the share of one core), averaged per node kind. A probe node in
this process (benchmarks.probe) measures every group's detection -> robot/cmd latency as
``los_bench_latency`` does (n = 0: a command's stamp is its sample's), pooled over the
groups, and pings a zero-delay command_link relay for the floor; its own CPU is shown too.

With ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST a DDS participant finds at most 32 others on the
host (launcher.LOCALHOST_PARTICIPANTS). A graph of K groups with one process per node has
6 K + 2 participants, + 2 for the probe and its relay; past 32 the run is
``los_graph --processes group`` (one group_host per group: K + 4), the column "processes per"
says which. CPU per group is the CPU of all processes over K.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import tempfile
import time
from collections import defaultdict
from pathlib import Path

from los_interfaces_py import scenario as scenarios
from los_observer import reporting
from los_observer.benchmarks import common, stats
from los_observer.benchmarks.probe import LatencyProbe, start_relay, stop_process
from los_observer.bringup.launcher import (
    LAUNCHER_PROCESS,
    LOCALHOST_PARTICIPANTS,
    graph_participants,
    group_namespaces,
)

PROG = "los_bench_scale"
KINDS = [
    "group_host",
    "observer",
    "sensor",
    "target_sim",
    "robot_sim",
    "command_link",
    "sim_clock",
    LAUNCHER_PROCESS,
]


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        allow_abbrev=False, prog=PROG, description=__doc__.split("\n")[0]
    )
    parser.add_argument(
        "--groups", type=int, nargs="+", default=[1, 2, 4, 8, 16], help="values of K"
    )
    parser.add_argument(
        "--scenario", default="6.4", help="every group's scenario (6.4: T_s = 0.5 s)"
    )
    parser.add_argument(
        "--delay-steps", type=int, default=0, help="n of every group (0: latency by stamp)"
    )
    parser.add_argument("--rate", type=float, default=1.0, help="sim-clock rate factor")
    parser.add_argument(
        "--time-limit",
        type=float,
        default=45.0,
        help=(
            "sim seconds at most (6.4 captures at 23.4 s with n = 0, 6.2a at 41.1 s; a run that "
            "does not capture stops here)"
        ),
    )
    parser.add_argument(
        "--no-probe", action="store_true", help="no latency probe (CPU and capture only)"
    )
    parser.add_argument(
        "--force",
        action="store_true",
        help=f"also run a K whose graph has more than {LOCALHOST_PARTICIPANTS} DDS participants "
        "under LOCALHOST discovery even with one process per group (it cannot connect there)",
    )
    parser.add_argument(
        "--domain-id", type=int, default=None, help="ROS_DOMAIN_ID (default: the environment's)"
    )
    return parser


def node_kind(label: str, sensor_names: set[str]) -> str:
    name = label.rsplit("/", 1)[-1]
    return "sensor" if name in sensor_names else name


def cpu_by_kind(processes: dict, sensor_names: set[str]) -> tuple[dict[str, float], float]:
    """Mean share of one core per node kind while the clock ran, and the sum over all processes."""
    shares: dict[str, list[float]] = defaultdict(list)
    total = 0.0
    for label, entry in processes.items():
        share = entry.get("run_cpu_share")
        if share is None:
            continue
        shares[node_kind(label, sensor_names)].append(share)
        total += share
    return {kind: sum(v) / len(v) for kind, v in shares.items()}, total


def processes_option(k: int, scenario, extra: int) -> str:
    """los_graph --processes for K groups and ``extra`` participants of this bench: one process
    per node while the whole graph stays within LOCALHOST discovery, else one per group."""
    per_node = graph_participants(scenario, k, record=False) + extra
    return "node" if per_node <= LOCALHOST_PARTICIPANTS else "group"


def graph_arguments(k: int, args: argparse.Namespace, scenario) -> list[str]:
    """The ``los_graph`` arguments of the K-group run."""
    graph_args = [
        args.scenario,
        "--groups",
        str(k),
        "--delay-steps",
        str(args.delay_steps),
        "--rate",
        f"{args.rate:g}",
        "--free-running",
        "--no-record",
        "--processes",
        processes_option(k, scenario, 0 if args.no_probe else 2),
        "--connect-timeout",
        str(60 + 20 * k),
    ]
    if args.time_limit:
        graph_args += ["--time-limit", f"{args.time_limit:g}"]
    return graph_args


def result_row(k: int, args: argparse.Namespace, scenario, run: common.GraphRun) -> dict:
    """The row of one K from the run's result.json: capture, counters, wall and CPU."""
    result = run.result or {}
    groups = result.get("group_results") or ({"": result} if result else {})
    row = {
        "k": k,
        "returncode": run.returncode,
        "failure": result.get("failure") or (None if run.result else run.stderr[-300:]),
        "processes": len(result.get("processes", {})) - 1 if result else 0,
        "per": processes_option(k, scenario, 0 if args.no_probe else 2),
        "captured": sum(1 for g in groups.values() if g.get("captured")),
        "capture_times": [g["capture_time"] for g in groups.values() if g.get("captured")],
        "missing": sum(
            int(g.get("observer", {}).get("fused_with_missing_sensor", 0)) for g in groups.values()
        ),
        "max_age": max(
            (float(g.get("robot", {}).get("max_command_age_ms", "nan")) for g in groups.values()),
            default=math.nan,
        ),
        "wall": result.get("wall_seconds", math.nan),
        "run_wall": result.get("run_wall_seconds") or math.nan,
    }
    sensor_names = {s.name for s in scenario.sensors}
    row["cpu"], row["cpu_total"] = cpu_by_kind(result.get("processes", {}), sensor_names)
    return row


def probe_row(probe: LatencyProbe) -> dict:
    """The probe's part of a row: e2e latency pooled over the groups, the relay floor while
    detections arrived, the samples without a command."""
    e2e, floor, unanswered = [], [], 0
    for arrivals in probe.groups.values():
        e2e += arrivals.latencies()["e2e_last"]
        unanswered += arrivals.unanswered()
    firsts = [a.first_detection for a in probe.groups.values() if a.first_detection is not None]
    lasts = [a.last_detection for a in probe.groups.values() if a.last_detection is not None]
    if firsts and lasts:
        floor = probe.relay_times(min(firsts), max(lasts))
    return {
        "e2e": stats.summarise([v * 1e3 for v in e2e]),
        "floor": stats.summarise([v * 1e3 for v in floor]),
        "unanswered": unanswered,
    }


def run_one(k: int, args: argparse.Namespace, scenario, env, domain: int, work: Path) -> dict:
    namespaces = group_namespaces(k)
    sensor_names = [s.name for s in scenario.sensors]
    probe = (
        None
        if args.no_probe
        else LatencyProbe(domain, namespaces, sensor_names, observer_cmd=False)
    )
    relay = None if probe is None else start_relay(env, work / f"relay_k{k}.log")
    graph_args = graph_arguments(k, args, scenario)
    probe_cpu = math.nan
    try:
        if probe is not None:
            if not probe.wait_for_relay():
                raise RuntimeError("the relay (command_link) did not connect")
            probe.pinging = True
        cpu0 = time.process_time()
        run = common.run_graph(
            graph_args,
            env,
            work / f"k{k}",
            timeout=600,
            popen_hook=probe.spin_until_exit if probe is not None else None,
        )
        probe_cpu_seconds = time.process_time() - cpu0
    finally:
        if probe is not None:
            probe.pinging = False
        if relay is not None:
            stop_process(relay)
    row = result_row(k, args, scenario, run)
    if probe is not None:
        row.update(probe_row(probe))
        # The probe spins for the launcher's whole life: its CPU over the launcher's wall time.
        if row["wall"] and math.isfinite(row["wall"]):
            probe_cpu = probe_cpu_seconds / row["wall"]
        probe.close()
    row["probe_cpu"] = probe_cpu
    return row


def skipped_row(k: int, reason: str) -> dict:
    return {
        "k": k,
        "returncode": None,
        "failure": reason,
        "processes": 0,
        "per": "group",
        "captured": 0,
        "capture_times": [],
        "missing": "-",
        "max_age": math.nan,
        "wall": math.nan,
        "run_wall": math.nan,
        "cpu": {},
        "cpu_total": 0.0,
        "probe_cpu": math.nan,
    }


CAPTURE_COLUMNS = [
    "K",
    "processes",
    "processes per",
    "groups captured",
    "capture t [s] min / max",
    "missing-sensor fusions (sum)",
    "max command age [ms]",
    "e2e p50 [ms]",
    "e2e p99 [ms]",
    "e2e max [ms]",
    "floor p50 / p99 [ms]",
    "samples without command",
    "wall [s]",
    "failure",
]


def capture_table(rows: list[dict]) -> str:
    """The first table: per K, capture, counters and latency."""
    table = []
    for r in rows:
        times = r["capture_times"]
        span = f"{min(times):.2f} / {max(times):.2f}" if times else "-"
        e2e, floor = r.get("e2e"), r.get("floor")
        table.append(
            [
                r["k"],
                r["processes"] or "-",
                r["per"],
                f"{r['captured']}/{r['k']}" if r["processes"] else "-",
                span,
                r["missing"],
                reporting.fmt(r["max_age"], 0),
                reporting.fmt(e2e.p50 if e2e else None, 2),
                reporting.fmt(e2e.p99 if e2e else None, 2),
                reporting.fmt(e2e.max if e2e else None, 2),
                f"{reporting.fmt(floor.p50, 2)} / {reporting.fmt(floor.p99, 2)}" if floor else "-",
                r.get("unanswered", "-"),
                reporting.fmt(r["wall"], 1),
                r["failure"] or "",
            ]
        )
    return reporting.markdown_table(CAPTURE_COLUMNS, table)


def cpu_table(rows: list[dict]) -> str:
    """The second table: per K, the CPU of all processes, per group and per node kind."""
    columns = [
        "K",
        "clock ran [s wall]",
        "CPU all processes [cores]",
        "CPU per group [% core]",
        *(f"{kind} [% core]" for kind in KINDS),
        "probe [% core]",
    ]
    table = []
    for r in rows:
        table.append(
            [
                r["k"],
                reporting.fmt(r["run_wall"], 1),
                reporting.fmt(r["cpu_total"], 2) if r["cpu"] else "-",
                reporting.fmt(100 * r["cpu_total"] / r["k"], 1) if r["cpu"] else "-",
                *(
                    reporting.fmt(100 * r["cpu"][kind], 1) if kind in r["cpu"] else "-"
                    for kind in KINDS
                ),
                reporting.fmt(100 * r["probe_cpu"], 1),
            ]
        )
    return reporting.markdown_table(columns, table)


def growth_line(rows: list[dict]) -> str:
    """The log-log growth of the CPU of all processes over K ('' with fewer than two K)."""
    fits = [(r["k"], r["cpu_total"]) for r in rows if r["cpu_total"] > 0]
    return (
        f"CPU of all processes grows as K^{stats.growth_exponent(*zip(*fits)):.2f} "
        f"(log-log fit over K)."
        if len({k for k, _ in fits}) >= 2
        else ""
    )


def format_tables(rows: list[dict], args, scenario, argv) -> str:
    setup = (
        f"Scenario {scenario.name}, n = {args.delay_steps}, rate x{args.rate:g}, no bag; K groups "
        f"of {len(scenario.sensors) + 4} nodes in /g1 ... /gK (K = 1: the root namespace), one "
        "sim_clock, the launcher's monitors; per kind the mean over its processes of (CPU while "
        f"the clock ran) / (that wall time), 100 % = one core of {os.cpu_count()}; the probe: its "
        f"CPU over the launcher's whole wall time."
    )
    return "\n".join(
        [
            reporting.header(
                f"{PROG}: K independent groups in one graph", reporting.command_line(PROG, argv)
            ),
            setup,
            "",
            capture_table(rows),
            "",
            cpu_table(rows),
            "",
            growth_line(rows),
        ]
    )


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        scenario = scenarios.load(args.scenario)
        if any(not 1 <= k <= 32 for k in args.groups):
            raise scenarios.ScenarioError("--groups: each K must be in [1, 32]")
        if not (args.rate > 0 and math.isfinite(args.rate)):
            raise scenarios.ScenarioError("--rate: must be > 0")
        if args.delay_steps < 0:
            raise scenarios.ScenarioError("--delay-steps: must be >= 0")
    except scenarios.ScenarioError as error:
        print(f"{PROG}: error: {error}", file=sys.stderr)
        return 2
    if args.delay_steps and not args.no_probe:
        print(
            f"{PROG}: note: with n > 0 a command's stamp is not its sample's; latency needs "
            f"--delay-steps 0",
            file=sys.stderr,
        )
        args.no_probe = True
    env = common.ros_environment(args.domain_id)
    domain = int(env.get("ROS_DOMAIN_ID", "0"))
    work = Path(tempfile.mkdtemp(prefix="los_bench_scale_"))
    rows = []
    localhost = env.get("ROS_AUTOMATIC_DISCOVERY_RANGE", "").upper() == "LOCALHOST"
    for k in args.groups:
        extra = 0 if args.no_probe else 2
        hosted = processes_option(k, scenario, extra) == "group"
        participants = graph_participants(scenario, k, record=False, hosted=hosted) + extra
        if localhost and participants > LOCALHOST_PARTICIPANTS and not args.force:
            print(
                f"  K = {k}: skipped ({participants} DDS participants)",
                file=sys.stderr,
                flush=True,
            )
            rows.append(
                skipped_row(
                    k,
                    f"not run: {participants} DDS participants > {LOCALHOST_PARTICIPANTS}, the "
                    "most LOCALHOST discovery connects (--force runs it)",
                )
            )
            continue
        print(f"  K = {k} ...", file=sys.stderr, flush=True)
        rows.append(run_one(k, args, scenario, env, domain, work))
    print(format_tables(rows, args, scenario, argv), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
