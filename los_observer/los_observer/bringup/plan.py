"""The plan phase of ``los_graph``: what a run will start, worked out before anything starts.

``plan_launch(args, scenario)`` turns the parsed options and the loaded scenario into a
``LaunchPlan``: every node process in start order (executable, node name, namespace, its
``--ros-args``), the parameter file's content, the faults to inject, the /clock subscription
counts the connect phase waits for, the run folder's paths and the environment of the
children. It is pure: it starts no process, imports no rclpy and writes no file (the start
phase writes ``plan.files()``), so that a test can check a whole run's set-up without ROS.
"""

from __future__ import annotations

import argparse
import copy
import json
import math
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

from los_interfaces_py import params as node_params
from los_interfaces_py import run_info, topics
from los_interfaces_py import scenario as scenarios

RECORDER_NODE = "recorder"
GROUP_HOST = "group_host"  # the executable (and process name) of one group's nodes
BAG_FOLDER = "bag"
MAX_GROUPS = 32
# With ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST, Fast DDS (rmw_fastrtps, Jazzy) finds peers
# through 127.0.0.1 on the ports of participant ids 0 .. 31 only: measured here, a 46th
# participant saw 32 of the 45 others. Two participants with ids >= 32 never meet.
LOCALHOST_PARTICIPANTS = 32


@dataclass(frozen=True)
class NodeLaunch:
    """One node process: ``executable --ros-args -r __node:=<name> [-r __ns:=<ns>] ...``; or,
    with ``hosted``, one ``group_host`` process of several nodes: ``group_host EXE:NAME ...
    --ros-args [-r __ns:=<ns>] ...``."""

    name: str  # the node's name (observer, sensor_1, ...); a group host's: group_host
    executable: str  # the console script (observer, range_sensor, ..., group_host)
    namespace: str = ""  # "" (root) or /g<i>
    ros_args: tuple[str, ...] = ()  # what follows the __node and __ns remaps
    hosted: tuple[tuple[str, str], ...] = ()  # a group host's nodes: (executable, name)

    @property
    def label(self) -> str:
        """How the run names the process (log file, result["processes"]): g2/observer."""
        return f"{self.namespace.strip('/')}/{self.name}" if self.namespace else self.name

    @property
    def log_name(self) -> str:
        return f"{self.label.replace('/', '_')}.log"

    @property
    def node_names(self) -> list[str]:
        """The fully qualified names of the nodes this process runs."""
        names = [name for _, name in self.hosted] if self.hosted else [self.name]
        return [f"{self.namespace}/{name}" for name in names]

    def runs(self, executable: str) -> bool:
        """Whether this process runs a node of ``executable`` (itself or hosted)."""
        return self.executable == executable or any(e == executable for e, _ in self.hosted)

    def arguments(self) -> list[str]:
        """The command line after the executable."""
        where = ["-r", f"__ns:={self.namespace}"] if self.namespace else []
        if self.hosted:
            return [*(f"{e}:{n}" for e, n in self.hosted), "--ros-args", *where, *self.ros_args]
        return ["--ros-args", "-r", f"__node:={self.name}", *where, *self.ros_args]


@dataclass(frozen=True)
class FaultPlan:
    """The faults to inject: sensor silences and corruptions (as node parameters) and the
    observer kill."""

    silence: tuple[tuple[str, float, float], ...] = ()
    kill_observer_at: float | None = None
    corrupt: tuple[tuple[str, float, float, str], ...] = ()

    def initial_record(self) -> dict:
        """result["faults"] before the run: the silences and corruptions (the kill is added
        when it happens)."""
        record = {"silence": [list(spec) for spec in self.silence]} if self.silence else {}
        if self.corrupt:
            record["corrupt"] = [list(spec) for spec in self.corrupt]
        return record


@dataclass(frozen=True)
class LaunchPlan:
    """Everything a run needs, decided before it starts (see the module docstring)."""

    scenario: scenarios.Scenario  # with the --delay-steps / --no-predictor overrides
    scenario_source: str  # the name or path given (the bag's scenario copy)
    rate: float
    time_limit: float  # sim seconds
    connect_timeout: float  # wall seconds
    quiet: bool
    run_dir: Path
    namespaces: tuple[str, ...]  # ("",) for one group, else ("/g1", ..., "/gK")
    record: bool
    compression: str
    parameters: dict[str, dict[str, Any]]  # the parameter file: fully qualified node -> values
    nodes: tuple[NodeLaunch, ...]  # in start order; sim_clock last
    faults: FaultPlan
    clock_subscribers: int  # /clock subscriptions the monitors must see
    recorder_clock_subscribers: int  # the recorder's (use_sim_time), 0 without one
    clock_wait: int  # /clock subscriptions sim_clock waits for
    drain_seconds: float  # sim seconds the links need after the observers stop
    run_settings: dict[str, Any]  # run.json (the bag's custom_data)
    env: dict[str, str] = field(default_factory=dict)  # the children's environment
    warnings: tuple[str, ...] = ()  # printed by the start phase
    lockstep_nodes: tuple[str, ...] = ()  # fully qualified names; empty: free-running
    hosted: bool = False  # one group_host process per group (--processes group)
    wait_for_nodes: tuple[str, ...] = ()  # fully qualified names the clock start waits for
    verbose: bool = False  # print every diagnostic after the result (--verbose)

    @property
    def lockstep(self) -> bool:
        return bool(self.lockstep_nodes)

    @property
    def rate_text(self) -> str:
        """x5, or max (lockstep as fast as the graph can)."""
        return "max" if math.isinf(self.rate) else f"x{self.rate:g}"

    @property
    def grouped(self) -> bool:
        return len(self.namespaces) > 1

    @property
    def params_file(self) -> Path:
        return self.run_dir / "params.yaml"

    @property
    def bag_dir(self) -> Path:
        return self.run_dir / BAG_FOLDER

    @property
    def result_file(self) -> Path:
        return self.run_dir / "result.json"

    @property
    def scenario_file(self) -> Path:
        return self.run_dir / "scenario.yaml"

    @property
    def run_file(self) -> Path:
        return self.run_dir / "run.json"

    @property
    def labels(self) -> list[str]:
        return [node.label for node in self.nodes]

    @property
    def observer_labels(self) -> list[str]:
        """The processes that run an observer (what --kill-observer-at kills, the drain stops:
        a group host stops its observer node on SIGUSR1, ``group_host``)."""
        return [node.label for node in self.nodes if node.runs("observer")]

    @property
    def observer_nodes(self) -> list[str]:
        """The fully qualified name of every group's observer."""
        return [f"{ns}/{node_params.OBSERVER_NODE}" for ns in self.namespaces]

    def matched_nodes(self) -> list[str]:
        """The nodes of one group whose match reports (``ros_params.report_matching_while_held``)
        must show every publisher and subscription matched before the clock starts."""
        return [
            node_params.TARGET_NODE,
            *(s.name for s in self.scenario.sensors),
            node_params.OBSERVER_NODE,
            node_params.LINK_NODE,
            node_params.ROBOT_NODE,
        ]

    def files(self) -> dict[Path, str]:
        """The files the start phase writes before it starts a process: the parameter file
        and, with a recorder, the scenario and the run's settings for the bag's custom_data."""
        files = {self.params_file: node_params.parameters_yaml(self.parameters)}
        if self.record:
            delay = self.scenario.delay
            files[self.scenario_file] = run_info.scenario_text(
                self.scenario_source, delay_steps=delay.steps, predictor=delay.predictor
            )
            files[self.run_file] = json.dumps(self.run_settings)
        return files


def group_namespaces(groups: int) -> list[str]:
    """The namespace of each group: the root namespace ("") for one group, else /g1 ... /gK."""
    return [""] if groups == 1 else [f"/g{i}" for i in range(1, groups + 1)]


def group_node_names(scenario: scenarios.Scenario) -> list[str]:
    """The nodes of one group, in the order the launcher starts them."""
    return [
        node_params.ROBOT_NODE,
        node_params.TARGET_NODE,
        *(s.name for s in scenario.sensors),
        node_params.OBSERVER_NODE,
        node_params.LINK_NODE,
    ]


def clock_subscribers_per_group(scenario: scenarios.Scenario) -> int:
    """/clock subscriptions of one group: its nodes (use_sim_time) and its monitor."""
    return len(group_node_names(scenario)) + 1


def graph_participants(
    scenario: scenarios.Scenario, groups: int, record: bool, hosted: bool = False
) -> int:
    """DDS participants of a run: every node process (one per group when ``hosted``),
    sim_clock, the launcher and the recorder."""
    per_group = 1 if hosted else len(group_node_names(scenario))
    return groups * per_group + 2 + int(record)


def hosted_groups(processes: str, scenario: scenarios.Scenario, groups: int, record: bool) -> bool:
    """--processes: ``group`` one process per group, ``node`` one per node, ``auto`` one per
    node unless that is more participants than LOCALHOST discovery joins."""
    if processes != "auto":
        return processes == "group"
    return graph_participants(scenario, groups, record) > LOCALHOST_PARTICIPANTS


def apply_overrides(scenario: scenarios.Scenario, args: argparse.Namespace) -> scenarios.Scenario:
    """The scenario with --delay-steps and --no-predictor applied."""
    delay = scenario.delay
    if args.delay_steps is not None:
        delay = replace(delay, steps=args.delay_steps)
    if args.no_predictor:
        delay = replace(delay, predictor=False)
    return replace(scenario, delay=delay)


def default_run_dir(scenario: scenarios.Scenario, now: datetime) -> Path:
    """runs/graph_<scenario>_<UTC time>."""
    return Path("runs") / f"graph_{scenario.name}_{now.strftime('%Y%m%dT%H%M%SZ')}"


def group_parameters(scenario: scenarios.Scenario, args: argparse.Namespace) -> dict[str, dict]:
    """The parameters of one group's nodes, with the link options and the sensor silences and
    corruptions."""
    values = node_params.node_parameters(scenario, time_origin=0.0)
    values[node_params.LINK_NODE].update(
        jitter=args.jitter, drop_probability=args.drop, seed=args.link_seed
    )
    for sensor, start, end in args.silence:
        values[sensor].setdefault("silent_intervals", []).extend([start, end])
    for sensor, start, end, kind in args.corrupt:
        values[sensor].setdefault("corrupt_intervals", []).extend([start, end])
        values[sensor]["corruption"] = kind
    return values


def qualified_parameters(group: dict[str, dict], namespaces: list[str]) -> dict[str, dict]:
    """One entry per node of every group, keyed by its fully qualified name (a parameter
    file's node key is matched against it). Copies: shared objects would become YAML
    aliases, which rcl's parser refuses."""
    return {
        f"{ns}/{node}" if ns else node: copy.deepcopy(values)
        for ns in namespaces
        for node, values in group.items()
    }


def recorder_parameters(run_dir: Path, compression: str) -> dict[str, Any]:
    """The recorder's parameters: every topic into <run>/bag, with the scenario and the run's
    settings in the bag's custom_data (so that a report or a replay needs the bag alone)."""
    scenario_file, run_file = run_dir / "scenario.yaml", run_dir / "run.json"
    return {
        "output": str(run_dir / BAG_FOLDER),
        "compression": compression,
        "custom_data_files": [
            f"{run_info.SCENARIO_KEY}={scenario_file.resolve()}",
            f"{run_info.RUN_KEY}={run_file.resolve()}",
        ],
    }


def checkpoint_file(run_dir: Path, namespace: str) -> Path:
    """The observer's checkpoint of a group: <run>/observer_checkpoint.npz (g1_... in groups)."""
    prefix = f"{namespace.strip('/')}_" if namespace else ""
    return (run_dir / f"{prefix}observer_checkpoint.npz").resolve()


MONITOR_NODE = "graph_monitor"  # the launcher's monitor of each group (graph_monitor_node)


def lockstep_nodes(scenario: scenarios.Scenario, namespaces: list[str]) -> tuple[str, ...]:
    """The fully qualified names of the lockstep participants: every group's nodes and its
    monitor in the launcher (the recorder does not take part: docs/design.md, "Lockstep")."""
    return tuple(
        f"{ns}/{name}" for ns in namespaces for name in [*group_node_names(scenario), MONITOR_NODE]
    )


def group_launches(
    scenario: scenarios.Scenario,
    namespaces: list[str],
    common: list[str],
    lockstep: bool = False,
    hosted: bool = False,
) -> list[NodeLaunch]:
    """Every group's nodes, group by group, in start order; ``hosted``: one group_host process
    per group. In a multi-group run each group's diagnostics go to its own topic
    (<ns>/diagnostics): see the launcher's docstring."""
    launches = []
    grouped = len(namespaces) > 1
    for ns in namespaces:
        remap = ["-r", f"{topics.DIAGNOSTICS.name}:={ns}/diagnostics"] if grouped else []
        ros_args = (*common, *remap, *(("-p", "lockstep:=true") if lockstep else ()))
        nodes = [
            NodeLaunch(node_params.ROBOT_NODE, "robot_sim", ns, ros_args),
            NodeLaunch(node_params.TARGET_NODE, "target_sim", ns, ros_args),
            *(NodeLaunch(s.name, "range_sensor", ns, ros_args) for s in scenario.sensors),
            NodeLaunch(node_params.OBSERVER_NODE, "observer", ns, ros_args),
            NodeLaunch(node_params.LINK_NODE, "command_link", ns, ros_args),
        ]
        if hosted:
            hosted_nodes = tuple((n.executable, n.name) for n in nodes)
            nodes = [NodeLaunch(GROUP_HOST, GROUP_HOST, ns, ros_args, hosted_nodes)]
        launches += nodes
    return launches


def clock_launch(
    scenario: scenarios.Scenario,
    rate: float,
    clock_wait: int,
    end_time: float,
    participants: tuple[str, ...] = (),
) -> NodeLaunch:
    """sim_clock: it starts with the nodes (discovering a new participant can take a few
    seconds) and holds the time at 0 until the connect phase calls its ~/start. Free-running:
    four /clock ticks per sample, so every node's sample timer (T_s / 4) sees each grid point.
    Lockstep (``participants``): steps of at most one sample, to the earliest deadline, at
    most ``rate`` x real time or as fast as the graph can (rate inf)."""
    values: dict[str, Any] = {
        "rate_factor": rate if math.isfinite(rate) else 1.0,
        "step": scenario.sample_time if participants else scenario.sample_time / 4.0,
        "wait_for_subscribers": clock_wait,
        "wait_for_start": "true",
        "end_time": end_time,
    }
    if participants:
        values["lockstep"] = "true"
        values["max_rate"] = str(math.isinf(rate)).lower()
        values["lockstep_nodes"] = "[" + ", ".join(f"'{n}'" for n in participants) + "]"
    ros_args = [arg for key, value in values.items() for arg in ("-p", f"{key}:={value}")]
    return NodeLaunch(node_params.CLOCK_NODE, "sim_clock", "", tuple(ros_args))


def child_environment(environ: Mapping[str, str]) -> dict[str, str]:
    """The node processes' environment: the launcher's, discovery on this host unless set,
    unbuffered output (their logs stay in order)."""
    env = dict(environ)
    env.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    env["PYTHONUNBUFFERED"] = "1"
    return env


def participant_warnings(
    scenario: scenarios.Scenario,
    groups: int,
    record: bool,
    env: Mapping[str, str],
    hosted: bool = False,
) -> tuple[str, ...]:
    """A warning when the graph has more DDS participants than LOCALHOST discovery can join."""
    participants = graph_participants(scenario, groups, record, hosted)
    if env["ROS_AUTOMATIC_DISCOVERY_RANGE"].upper() != "LOCALHOST":
        return ()
    if participants <= LOCALHOST_PARTICIPANTS:
        return ()
    return (
        f"{participants} processes (DDS participants) in one domain; with "
        f"ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST a participant finds at most "
        f"{LOCALHOST_PARTICIPANTS} others on this host, so the graph may not connect "
        "(sim_clock then never starts)",
    )


def run_settings(args: argparse.Namespace, scenario: scenarios.Scenario, run_dir: Path) -> dict:
    """run.json: the options a replay or a report of the bag needs to know."""
    return {
        "tool": "los_graph",
        "scenario": scenario.name,
        "rate_factor": "max" if math.isinf(args.rate) else args.rate,
        "lockstep": not args.free_running,
        "time_limit": args.time_limit,
        "jitter": args.jitter,
        "drop": args.drop,
        "link_seed": args.link_seed,
        "time_origin": 0.0,
        "run_dir": str(run_dir),
    }


def node_parameters(
    scenario: scenarios.Scenario,
    args: argparse.Namespace,
    run_dir: Path,
    namespaces: Sequence[str],
    record: bool,
) -> tuple[dict[str, dict[str, Any]], dict[str, dict[str, Any]]]:
    """(one group's parameters by node, the parameter file's by fully qualified node: every
    observer's checkpoint file and, when recording, the recorder's)."""
    group = group_parameters(scenario, args)
    parameters = qualified_parameters(group, namespaces)
    for ns in namespaces:  # a restarted observer (--kill-observer-at) resumes from it
        observer = f"{ns}/{node_params.OBSERVER_NODE}" if ns else node_params.OBSERVER_NODE
        parameters[observer]["checkpoint_file"] = str(checkpoint_file(run_dir, ns))
    if record:
        parameters[RECORDER_NODE] = recorder_parameters(run_dir, args.compression)
    return group, parameters


def clock_counts(
    scenario: scenarios.Scenario,
    namespaces: Sequence[str],
    record: bool,
    participants: Sequence[str],
) -> tuple[int, int, int]:
    """(the recorder's /clock subscriptions, the /clock subscriptions the monitors must see,
    those sim_clock waits for)."""
    # The recorder's /clock subscription (use_sim_time) counts in the monitors' tally, and
    # sim_clock also counts its raw /clock subscription.
    recorder_clock = 1 if record else 0
    clock_subscribers = len(namespaces) * clock_subscribers_per_group(scenario) + recorder_clock
    # In lockstep each participant has a second /clock subscription: its ticks.
    clock_wait = clock_subscribers + recorder_clock + len(participants)
    return recorder_clock, clock_subscribers, clock_wait


def plan_launch(
    args: argparse.Namespace,
    scenario: scenarios.Scenario,
    *,
    now: datetime | None = None,
    environ: Mapping[str, str] | None = None,
) -> LaunchPlan:
    """The plan of one run from valid options (launcher.check_options) and the loaded
    scenario. ``now`` names the default run folder; ``environ`` is the launcher's
    environment (os.environ by default)."""
    scenario = apply_overrides(scenario, args)
    time_limit = args.time_limit or scenario.duration
    run_dir = args.run_dir or default_run_dir(scenario, now or datetime.now(UTC))
    namespaces = group_namespaces(args.groups)
    record = not args.no_record
    group, parameters = node_parameters(scenario, args, run_dir, namespaces, record)
    common = ["--params-file", str(run_dir / "params.yaml"), "-p", "use_sim_time:=true"]
    participants = () if args.free_running else lockstep_nodes(scenario, namespaces)
    hosted = hosted_groups(args.processes, scenario, len(namespaces), record)
    recorder_clock, clock_subscribers, clock_wait = clock_counts(
        scenario, namespaces, record, participants
    )
    drain = group[node_params.LINK_NODE]["delay"] + args.jitter + scenario.sample_time / 4.0
    recorder = [NodeLaunch(RECORDER_NODE, "recorder", "", tuple(common))] if record else []
    clock = clock_launch(scenario, args.rate, clock_wait, time_limit + 5.0 + drain, participants)
    env = child_environment(os.environ if environ is None else environ)
    return LaunchPlan(
        scenario=scenario,
        scenario_source=str(args.scenario),
        rate=args.rate,
        time_limit=time_limit,
        connect_timeout=args.connect_timeout,
        quiet=args.quiet,
        run_dir=run_dir,
        namespaces=tuple(namespaces),
        record=record,
        compression=args.compression,
        parameters=parameters,
        nodes=(
            *recorder,
            *group_launches(scenario, namespaces, common, bool(participants), hosted),
            clock,
        ),
        faults=FaultPlan(tuple(args.silence), args.kill_observer_at, tuple(args.corrupt)),
        clock_subscribers=clock_subscribers,
        recorder_clock_subscribers=recorder_clock,
        clock_wait=clock_wait,
        drain_seconds=drain,
        run_settings=run_settings(args, scenario, run_dir),
        env=env,
        warnings=participant_warnings(scenario, len(namespaces), record, env, hosted),
        lockstep_nodes=participants,
        wait_for_nodes=tuple(args.wait_for_node),
        hosted=hosted,
        verbose=args.verbose,
    )
