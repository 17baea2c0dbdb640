"""``los_graph``: start the whole ROS 2 graph of one scenario, each node its own process.

    los_graph 6.2a --rate 5              # five times faster than real time
    los_graph 6.4 --no-predictor         # the same delay without compensation
    los_graph 6.4 --jitter 0.25 --drop 0.2
    los_graph 6.4 --no-record            # no bag
    los_graph 6.2a --groups 4            # four independent groups /g1 ... /g4, one sim_clock
    los_graph 6.4 --silence sensor_2:5:10 --kill-observer-at 20   # fault injection
    los_graph 6.4 --corrupt sensor_2:5:25:offset   # plausible wrong detections for 20 s

The clock is lockstep by default (docs/design.md, "Lockstep"): sim time advances to the next
step only when every node has finished the current one, so the graph computes what the offline
simulator computes on any machine load; ``--rate X`` is then at most X x real time and ``--rate
max`` as fast as the graph can. ``--free-running`` gives the wall-time clock (the nodes keep
up or not).

Like ``ros2 launch``, it starts the recorder, target_sim, one range_sensor per sensor,
observer, command_link, robot_sim and sim_clock as separate processes with a generated
parameter file. sim_clock holds the time at 0 while the launcher waits until every data path
is connected (and the recorder subscribed to every topic) and every node reports that each of
its publishers and subscriptions has matched all its peers in the graph
(``ros_params.report_matching_while_held``); then it calls sim_clock's ``~/start`` service.
It shows progress (sim time, robot-target distance), stops every process with SIGINT when the
robot captures the target or the time limit passes, and prints the result, followed only by
the diagnostics that are not nominal (``--verbose``: all of them). The run folder
gets the bag (``bag/``, every topic, on sim time, with the scenario in its custom_data),
result.json, the report from the bag (``report.json``, ``report.png``), logs and parameters.
Exit status: 0 captured, 1 not captured, 3 a node failed or the graph never connected, 2
invalid arguments (an invalid option is an argparse error, on one line:
``los_graph: error: argument --rate: ...``; so is an invalid scenario file).

``--groups K`` (K > 1) starts K independent copies of the scenario's nodes (target_sim, the
sensors, observer, command_link, robot_sim), group i in the namespace ``/g<i>`` (``-r
__ns:=/g<i>``; every topic name of the nodes is relative, so the whole group moves), with one
sim_clock and one recorder for all. ``/clock`` stays global; each group's diagnostics go to
``/g<i>/diagnostics`` (robot_sim and command_link name their status by the node's short name
alone, so on one shared /diagnostics the groups' statuses could not be told apart). One
monitor per group; the result (result.json, the table) is per group, and the exit status is 0
only when every group captured. The bag holds every group's topics; the report from the bag
(report.json, report.png) is made for one group only. result.json also gives the CPU time of
every process (from /proc/<pid>/stat), in all and while the clock ran.

Fault injection: ``--silence SENSOR:START:END`` (repeatable) makes that sensor publish nothing
in [START, END) s of scenario time (its ``silent_intervals`` parameter); ``--corrupt
SENSOR:START:END[:KIND]`` (repeatable) replaces its detections there by plausible wrong values
(``corrupt_intervals`` and ``corruption``: offset, random (the default) or stale; one kind per
sensor); ``--kill-observer-at
T`` kills every observer with SIGKILL once sim time reaches T and starts it again at once (a
fresh process, which re-initialises from the detections). result.json's ``faults`` says what
was injected and when.

A run goes through six phases, each a function of its own (``run`` chains them):

1. plan (plan.py, pure): the options and the scenario -> a ``LaunchPlan``;
2. start (session.py): the run folder's files, the monitors, every node process;
3. connect: wait until every data path is matched, then start the clock (``~/start``);
4. supervise: progress, capture or time limit, fault injection;
5. collect: the nodes' last reports, the result (results.py), the bag's report, result.json;
6. finish: drain the command links, stop every process, rclpy down, the exit status.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path
from typing import NoReturn

from los_interfaces_py import scenario as scenarios
from los_interfaces_py.allow_list import AllowListError, qualified_names
from los_observer.bringup import session as phases

# Some names are imported for los_graph's users (benchmarks.scale_bench) and not used here.
from los_observer.bringup.plan import (  # noqa: F401
    LOCALHOST_PARTICIPANTS,
    MAX_GROUPS,
    LaunchPlan,
    graph_participants,
    group_namespaces,
    hosted_groups,
    plan_launch,
)
from los_observer.bringup.results import (  # noqa: F401
    EXIT_CAPTURED,
    EXIT_GRAPH_FAILED,
    EXIT_INVALID,
    EXIT_NOT_CAPTURED,
    LAUNCHER_PROCESS,
    RunRecord,
    collect,
    exit_status,
    failure_line,
    format_result,
)
from los_target_sim.core.corruption import (
    CORRUPTION_KINDS,
    CorruptionError,
    corruption_specs,
    parse_corruption,
)


class OneLineArgumentParser(argparse.ArgumentParser):
    """An ArgumentParser whose errors are one line, ``<prog>: error: <message>`` on stderr,
    with exit status 2 (argparse's own also print the usage first)."""

    def error(self, message: str) -> NoReturn:
        self.exit(EXIT_INVALID, f"{self.prog}: error: {message}\n")


# --------------------------------------------------------------------------- option types
def _number(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"expected a finite number, got {text!r}")
    return value


def positive_number(text: str) -> float:
    """A finite number > 0 (--rate, --time-limit, --connect-timeout)."""
    value = _number(text)
    if value <= 0.0:
        raise argparse.ArgumentTypeError(f"must be > 0, got {text!r}")
    return value


def rate_option(text: str) -> float:
    """--rate: a finite number > 0, or max (lockstep as fast as the graph can: inf)."""
    if text.strip().lower() == "max":
        return math.inf
    return positive_number(text)


def nonnegative_seconds(text: str) -> float:
    """A finite time >= 0 [s] (--kill-observer-at, --jitter)."""
    value = _number(text)
    if value < 0.0:
        raise argparse.ArgumentTypeError(f"must be >= 0, got {text!r}")
    return value


def probability(text: str) -> float:
    """A number in [0, 1] (--drop)."""
    value = _number(text)
    if not 0.0 <= value <= 1.0:
        raise argparse.ArgumentTypeError(f"must be in [0, 1], got {text!r}")
    return value


def nonnegative_int(text: str) -> int:
    """An integer >= 0 (--delay-steps, --link-seed)."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer, got {text!r}") from None
    if value < 0:
        raise argparse.ArgumentTypeError(f"must be >= 0, got {text!r}")
    return value


def node_name_option(text: str) -> str:
    """A node name, fully qualified (``/g1/viewer``; a bare name is in the root namespace)
    (--wait-for-node)."""
    try:
        names = qualified_names([text], "/")
    except AllowListError as error:
        raise argparse.ArgumentTypeError(str(error)) from None
    if names is None:
        raise argparse.ArgumentTypeError("expected a node name, got '*'")
    (name,) = names
    return name


def group_count(text: str) -> int:
    """The number of groups, in [1, MAX_GROUPS] (--groups)."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer, got {text!r}") from None
    if not 1 <= value <= MAX_GROUPS:
        raise argparse.ArgumentTypeError(f"must be in [1, {MAX_GROUPS}], got {text!r}")
    return value


def silence_spec(text: str) -> tuple[str, float, float]:
    """``SENSOR:START:END`` of --silence, as (sensor, start, end)."""
    parts = text.split(":")
    try:
        name, start, end = parts[0], float(parts[1]), float(parts[2])
    except (IndexError, ValueError):
        raise argparse.ArgumentTypeError(
            f"expected SENSOR:START:END (seconds), got {text!r}"
        ) from None
    finite = math.isfinite(start) and math.isfinite(end)
    if len(parts) != 3 or not name or not (finite and 0.0 <= start < end):
        raise argparse.ArgumentTypeError(
            f"expected SENSOR:START:END with 0 <= START < END, got {text!r}"
        )
    return name, start, end


def corrupt_spec(text: str) -> tuple[str, float, float, str]:
    """``SENSOR:START:END[:KIND]`` of --corrupt, as (sensor, start, end, kind); KIND one of
    CORRUPTION_KINDS, random by default (``corruption.parse_corruption``)."""
    try:
        return parse_corruption(text)
    except CorruptionError as error:
        raise argparse.ArgumentTypeError(str(error)) from None


def add_clock_and_link_options(add) -> None:
    """los_graph's options of the clock, the scenario's delay and the command link."""
    add(
        "--rate",
        type=rate_option,
        default=1.0,
        help="sim-time rate factor: at most this x real time (1 = real time); max: as fast as "
        "the graph can (lockstep only)",
    )
    add(
        "--free-running",
        action="store_true",
        help="the clock runs at --rate on wall time whatever the nodes do (the default is "
        "lockstep: the clock advances only when every node has finished the current step)",
    )
    add(
        "--time-limit",
        type=positive_number,
        default=None,
        help="sim seconds (default: scenario duration)",
    )
    add(
        "--delay-steps",
        type=nonnegative_int,
        default=None,
        help="override the command delay n [samples]",
    )
    add("--no-predictor", action="store_true", help="no delay compensation")
    add(
        "--jitter",
        type=nonnegative_seconds,
        default=0.0,
        help="command-link jitter [s], uniform +-",
    )
    add("--drop", type=probability, default=0.0, help="command-link drop probability")
    add("--link-seed", type=nonnegative_int, default=0)


def add_run_options(add) -> None:
    """los_graph's options of the run: its folder, connection, processes, bag and output."""
    add("--run-dir", type=Path, default=None, help="default runs/graph_<scenario>_<utc time>")
    add(
        "--connect-timeout",
        type=positive_number,
        default=60.0,
        help="wall seconds to connect the graph",
    )
    add(
        "--wait-for-node",
        type=node_name_option,
        action="append",
        default=[],
        metavar="NODE",
        help="the clock starts only once NODE (a fully qualified or root-namespace name) is in "
        "the graph: your own node that must see the run from its start, a viewer, a logger, a "
        "controller under test (repeatable; --connect-timeout bounds the wait)",
    )
    add(
        "--processes",
        choices=("auto", "node", "group"),
        default="auto",
        help="node: one process per node; group: one process per group (group_host: the "
        "group's nodes, still separate nodes, on one executor); auto (default): node, unless "
        f"the graph would have more than {LOCALHOST_PARTICIPANTS} DDS participants (LOCALHOST "
        "discovery finds no more)",
    )
    add("--no-record", action="store_true", help="do not record a bag of the run")
    add("--compression", choices=("zstd", "none"), default="zstd", help="bag chunk compression")
    add("--quiet", action="store_true", help="no progress lines")
    add(
        "--verbose",
        action="store_true",
        help="print every diagnostic after the result (default: only what is not nominal: a "
        "fault, a problem count above zero, a sensor left out; result.json has them all)",
    )


def add_fault_options(add) -> None:
    """los_graph's fault injection: --silence, --corrupt, --kill-observer-at."""
    add(
        "--silence",
        type=silence_spec,
        action="append",
        default=[],
        metavar="SENSOR:START:END",
        help="fault injection: the sensor publishes nothing in [START, END) s of scenario time "
        "(repeatable)",
    )
    add(
        "--corrupt",
        type=corrupt_spec,
        action="append",
        default=[],
        metavar="SENSOR:START:END[:KIND]",
        help="fault injection: the sensor's detections in [START, END) s are plausible wrong "
        f"values of KIND ({', '.join(CORRUPTION_KINDS)}; default random) (repeatable)",
    )
    add(
        "--kill-observer-at",
        type=nonnegative_seconds,
        default=None,
        metavar="T",
        help="fault injection: SIGKILL the observer at sim time T [s] and start it again",
    )


def add_group_options(add) -> None:
    """los_graph's --groups."""
    add(
        "--groups",
        type=group_count,
        default=1,
        help=f"K independent groups of the scenario's nodes, in namespaces /g1 ... /gK, K <= "
        f"{MAX_GROUPS} (default 1: one group, in the root namespace)",
    )


def build_parser() -> argparse.ArgumentParser:
    """los_graph's options; each one's type checks its value (an error is one line)."""
    parser = OneLineArgumentParser(
        allow_abbrev=False, prog="los_graph", description=__doc__.split("\n")[0]
    )
    parser.add_argument("scenario", nargs="?", default=scenarios.DEFAULT_SCENARIO)
    for add_options in (
        add_clock_and_link_options,
        add_run_options,
        add_fault_options,
        add_group_options,
    ):
        add_options(parser.add_argument)
    return parser


def check_options(args: argparse.Namespace, scenario: scenarios.Scenario) -> str:
    """What is wrong with the options given this scenario ("" when nothing is): every
    --silence and --corrupt must name one of its sensors, --corrupt one kind per sensor."""
    if args.free_running and math.isinf(args.rate):
        return "--rate max: only in lockstep (leave out --free-running)"
    names = [s.name for s in scenario.sensors]
    for option, named in (
        ("--silence", {spec[0] for spec in args.silence}),
        ("--corrupt", {spec[0] for spec in args.corrupt}),
    ):
        unknown = sorted(named - set(names))
        if unknown:
            return (
                f"{option}: no sensor {', '.join(unknown)} in scenario {scenario.name} "
                f"(sensors: {', '.join(names)})"
            )
    try:
        corruption_specs(args.corrupt)
    except CorruptionError as error:
        return f"--corrupt: {error}"
    hosted = hosted_groups(args.processes, scenario, args.groups, not args.no_record)
    if hosted and args.kill_observer_at is not None:
        return (
            "--kill-observer-at: needs the observer in a process of its own (--processes node; "
            f"{args.groups} groups run one process per group)"
        )
    return ""


# --------------------------------------------------------------------------- the run
def run(plan: LaunchPlan) -> int:
    """One run of the plan through the phases after it; returns the exit status."""
    phases.prepare_run_folder(plan)
    session = phases.open_session(plan)
    record = RunRecord(faults=plan.faults.initial_record())
    try:
        record.failure = phases.start_processes(session) or phases.connect(session)
        if not record.failure:
            print(phases.announcement(plan), flush=True)
            phases.supervise(session, record)
        if record.supervised:
            phases.collect_reports(session, record)
            phases.drain_links(session)
    except KeyboardInterrupt:
        record.failure = "interrupted"
    finally:
        phases.finish(session, record)
    result = collect(plan, record)
    print(format_result(result, verbose=plan.verbose))
    if result["failure"]:
        print(failure_line(result["failure"], plan.run_dir), file=sys.stderr)
    return exit_status(result, record)


def main(argv: list[str] | None = None) -> int:
    """Parse the options, load the scenario (once), check the options against it, run."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        scenario = scenarios.load(args.scenario)
    except scenarios.ScenarioError as error:
        print(f"los_graph: error: {error}", file=sys.stderr)
        return EXIT_INVALID
    problem = check_options(args, scenario)
    if problem:
        parser.error(problem)
    return run(plan_launch(args, scenario))


if __name__ == "__main__":
    sys.exit(main())
