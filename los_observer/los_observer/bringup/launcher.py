"""``los_graph``: start the whole ROS 2 graph of one scenario, each node its own process.

    los_graph 6.2a --rate 5              # five times faster than real time
    los_graph 6.4 --no-predictor         # the same delay without compensation
    los_graph 6.4 --jitter 0.25 --drop 0.2
    los_graph 6.4 --no-record            # no bag
    los_graph 6.2a --groups 4            # four independent groups /g1 ... /g4, one sim_clock
    los_graph 6.4 --silence sensor_2:5:10 --kill-observer-at 20   # fault injection

Like ``ros2 launch``, it starts the recorder, target_sim, one range_sensor per sensor,
observer, command_link, robot_sim and sim_clock as separate processes with a generated
parameter file. sim_clock holds the time at 0 while the launcher waits until every data path
is connected (and the recorder subscribed to every topic) and every node reports that each of
its publishers and subscriptions has matched all its peers in the graph
(``ros_params.report_matching_while_held``); then it calls sim_clock's ``~/start`` service. It shows progress (sim time, robot-target distance), stops every process
with SIGINT when the robot captures the target or the time limit passes, and prints the
result. The run folder gets the bag (``bag/``, every topic, on sim time, with the scenario in
its custom_data), result.json, the report from the bag (``report.json``, ``report.png``),
logs and parameters. Exit status: 0 captured, 1 not captured, 3 a node failed or the graph
never connected, 2 invalid arguments.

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
in [START, END) s of scenario time (its ``silent_intervals`` parameter); ``--kill-observer-at
T`` kills every observer with SIGKILL once sim time reaches T and starts it again at once (a
fresh process, which re-initialises from the detections). result.json's ``faults`` says what
was injected and when.
"""
from __future__ import annotations

import argparse
import copy
import json
import math
import os
import signal
import subprocess
import sys
import time
from dataclasses import replace
from datetime import datetime, timezone
from pathlib import Path

from los_interfaces_py import params as node_params
from los_interfaces_py import run_info, shm_cleanup, topics
from los_interfaces_py import scenario as scenarios
from los_observer.evaluation.bag_report import diagnostics_rows

EXIT_CAPTURED, EXIT_NOT_CAPTURED, EXIT_INVALID, EXIT_GRAPH_FAILED = 0, 1, 2, 3
RECORDER_NODE = "recorder"
BAG_FOLDER = "bag"
LAUNCHER_PROCESS = "los_graph"   # the launcher itself (the monitors) in result["processes"]
MAX_GROUPS = 32
# With ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST, Fast DDS (rmw_fastrtps, Jazzy) finds peers through
# 127.0.0.1 on the ports of participant ids 0 .. 31 only: measured here, a 46th participant
# saw 32 of the 45 others. Two participants with ids >= 32 never meet.
LOCALHOST_PARTICIPANTS = 32


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="los_graph", description=__doc__.split("\n")[0])
    parser.add_argument("scenario", nargs="?", default=scenarios.DEFAULT_SCENARIO)
    parser.add_argument("--rate", type=float, default=1.0, help="sim-time rate factor (1 = real time)")
    parser.add_argument("--time-limit", type=float, default=None, help="sim seconds (default: scenario duration)")
    parser.add_argument("--delay-steps", type=int, default=None, help="override the command delay n [samples]")
    parser.add_argument("--no-predictor", action="store_true", help="no delay compensation")
    parser.add_argument("--jitter", type=float, default=0.0, help="command-link jitter [s], uniform +-")
    parser.add_argument("--drop", type=float, default=0.0, help="command-link drop probability")
    parser.add_argument("--link-seed", type=int, default=0)
    parser.add_argument("--run-dir", type=Path, default=None, help="default runs/graph_<scenario>_<utc time>")
    parser.add_argument("--connect-timeout", type=float, default=60.0, help="wall seconds to connect the graph")
    parser.add_argument("--no-record", action="store_true", help="do not record a bag of the run")
    parser.add_argument("--compression", choices=("zstd", "none"), default="zstd", help="bag chunk compression")
    parser.add_argument("--quiet", action="store_true", help="no progress lines")
    parser.add_argument("--silence", type=silence_spec, action="append", default=[], metavar="SENSOR:START:END",
                        help="fault injection: the sensor publishes nothing in [START, END) s of scenario time "
                             "(repeatable)")
    parser.add_argument("--kill-observer-at", type=nonnegative_seconds, default=None, metavar="T",
                        help="fault injection: SIGKILL the observer at sim time T [s] and start it again")
    parser.add_argument("--groups", type=int, default=1,
                        help="K independent groups of the scenario's nodes, in namespaces /g1 ... /gK (default 1: "
                             "one group, in the root namespace)")
    return parser


def silence_spec(text: str) -> tuple[str, float, float]:
    """``SENSOR:START:END`` of --silence, as (sensor, start, end)."""
    parts = text.split(":")
    try:
        name, start, end = parts[0], float(parts[1]), float(parts[2])
    except (IndexError, ValueError):
        raise argparse.ArgumentTypeError(f"expected SENSOR:START:END (seconds), got {text!r}") from None
    if len(parts) != 3 or not name or not (math.isfinite(start) and math.isfinite(end) and 0.0 <= start < end):
        raise argparse.ArgumentTypeError(f"expected SENSOR:START:END with 0 <= START < END, got {text!r}")
    return name, start, end


def nonnegative_seconds(text: str) -> float:
    """A finite time >= 0 [s] (--kill-observer-at)."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected seconds, got {text!r}") from None
    if not (math.isfinite(value) and value >= 0.0):
        raise argparse.ArgumentTypeError(f"expected finite seconds >= 0, got {text!r}")
    return value


def group_namespaces(groups: int) -> list[str]:
    """The namespace of each group: the root namespace ("") for one group, else /g1 ... /gK."""
    return [""] if groups == 1 else [f"/g{i}" for i in range(1, groups + 1)]


def group_node_names(scenario: scenarios.Scenario) -> list[str]:
    """The nodes of one group, in the order the launcher starts them."""
    return [node_params.ROBOT_NODE, node_params.TARGET_NODE, *(s.name for s in scenario.sensors),
            node_params.OBSERVER_NODE, node_params.LINK_NODE]


def clock_subscribers_per_group(scenario: scenarios.Scenario) -> int:
    """/clock subscriptions of one group: its nodes (use_sim_time) and its monitor."""
    return len(group_node_names(scenario)) + 1


def graph_participants(scenario: scenarios.Scenario, groups: int, record: bool) -> int:
    """DDS participants of a run: every node process, sim_clock, the launcher and the recorder."""
    return groups * len(group_node_names(scenario)) + 2 + int(record)


def process_cpu_seconds(pid: int) -> float | None:
    """User + system CPU time [s] of a live process (/proc/<pid>/stat utime + stime); None if gone."""
    try:
        text = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return None
    fields = text[text.rindex(")") + 2:].split()   # fields[0] is field 3 (state); utime is 14, stime 15
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


class Graph:
    """The node processes of one run: started in order, stopped in reverse with SIGINT."""

    def __init__(self, run_dir: Path, env: dict[str, str]) -> None:
        self.run_dir, self.env = run_dir, env
        self.processes: list[tuple[str, subprocess.Popen, object]] = []
        self.commands: dict[str, list[str]] = {}
        self.stopped: set[str] = set()

    def start(self, name: str, executable: str, ros_args: list[str], namespace: str = "") -> None:
        """Start node ``name``; in ``namespace`` (e.g. /g2) it is listed and logged as g2/name."""
        label = f"{namespace.strip('/')}/{name}" if namespace else name
        log = open(self.run_dir / f"{label.replace('/', '_')}.log", "w")  # noqa: SIM115 (closed in stop())
        exe = _executable(executable)
        where = ["-r", f"__ns:={namespace}"] if namespace else []
        self.commands[label] = [exe, "--ros-args", "-r", f"__node:={name}", *where, *ros_args]
        proc = subprocess.Popen(self.commands[label], env=self.env, stdout=log, stderr=subprocess.STDOUT,
                                start_new_session=True)
        self.processes.append((label, proc, log))

    def kill_and_restart(self, label: str, why: str) -> None:
        """SIGKILL one process (no clean-up runs in it) and start the same command again, logging
        to the same file; the Fast DDS shared-memory files it leaves in /dev/shm are removed."""
        i = next(i for i, (name, _, _) in enumerate(self.processes) if name == label)
        _, proc, log = self.processes[i]
        proc.kill()
        proc.wait()
        stale = shm_cleanup.remove_stale_segments()   # what the killed process could not remove
        log.write(f"\n--- los_graph: {label} killed with SIGKILL ({why}; {len(stale)} stale shared-memory "
                  "segments removed); started again ---\n")
        log.flush()
        new = subprocess.Popen(self.commands[label], env=self.env, stdout=log, stderr=subprocess.STDOUT,
                               start_new_session=True)
        self.processes[i] = (label, new, log)

    def cpu_seconds(self) -> dict[str, float | None]:
        """CPU time [s] used so far by each process (None for one that has exited)."""
        return {name: process_cpu_seconds(proc.pid) for name, proc, _ in self.processes}

    def labels(self) -> list[str]:
        return [name for name, _, _ in self.processes]

    def failed(self) -> list[str]:
        """The processes that exited, but for those stopped on purpose (stop_nodes)."""
        return [f"{name} exited with status {proc.returncode}" for name, proc, _ in self.processes
                if proc.poll() is not None and name not in self.stopped]

    def running(self, labels: list[str]) -> bool:
        """True while any of the labelled processes is still alive."""
        return any(proc.poll() is None for name, proc, _ in self.processes if name in labels)

    def stop_nodes(self, labels: list[str]) -> None:
        """Send SIGINT to some processes now (``stop`` waits for them); the rest run on."""
        for name, proc, _ in self.processes:
            if name in labels:
                self.stopped.add(name)
                if proc.poll() is None:
                    proc.send_signal(signal.SIGINT)

    def stop(self, timeout: float = 10.0) -> None:
        for _, proc, _ in reversed(self.processes):
            if proc.poll() is None:
                proc.send_signal(signal.SIGINT)
        deadline = time.monotonic() + timeout
        for _, proc, log in reversed(self.processes):
            try:
                proc.wait(timeout=max(0.1, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                proc.kill()  # a hung node; SIGKILL may leave /dev/shm/fastrtps_* behind
                proc.wait()
            log.close()


def _executable(name: str) -> str:
    here = Path(sys.executable).parent / name
    if here.exists():
        return str(here)
    from shutil import which
    found = which(name)
    if not found:
        raise FileNotFoundError(f"executable {name} not found (is the workspace installed?)")
    return found


def _apply_overrides(scenario: scenarios.Scenario, args: argparse.Namespace) -> scenarios.Scenario:
    delay = scenario.delay
    if args.delay_steps is not None:
        delay = replace(delay, steps=args.delay_steps)
    if args.no_predictor:
        delay = replace(delay, predictor=False)
    return replace(scenario, delay=delay)


def run(args: argparse.Namespace) -> int:
    scenario = _apply_overrides(scenarios.load(args.scenario), args)
    unknown = sorted({sensor for sensor, _, _ in args.silence} - {s.name for s in scenario.sensors})
    if unknown:
        print(f"los_graph: error: --silence: no sensor {', '.join(unknown)} in scenario {scenario.name} "
              f"(sensors: {', '.join(s.name for s in scenario.sensors)})", file=sys.stderr)
        return EXIT_INVALID
    time_limit = args.time_limit or scenario.duration
    stamp = datetime.now(timezone.utc).strftime("%Y%m%dT%H%M%SZ")
    run_dir = args.run_dir or Path("runs") / f"graph_{scenario.name}_{stamp}"
    run_dir.mkdir(parents=True, exist_ok=True)

    namespaces = group_namespaces(args.groups)
    group_params = node_params.node_parameters(scenario, time_origin=0.0)
    group_params[node_params.LINK_NODE].update(jitter=args.jitter, drop_probability=args.drop, seed=args.link_seed)
    for sensor, start, end in args.silence:
        group_params[sensor].setdefault("silent_intervals", []).extend([start, end])
    # A parameter file's node key is matched against the fully qualified node name.
    # Copies: shared objects would become YAML aliases, which rcl's parser refuses.
    params = {f"{ns}/{node}" if ns else node: copy.deepcopy(values)
              for ns in namespaces for node, values in group_params.items()}
    record = not args.no_record
    if record:
        params[RECORDER_NODE] = recorder_parameters(run_dir, args, scenario)
    params_file = run_dir / "params.yaml"
    params_file.write_text(node_params.parameters_yaml(params))

    env = dict(os.environ)
    env.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    env["PYTHONUNBUFFERED"] = "1"
    os.environ.update({k: env[k] for k in ("ROS_AUTOMATIC_DISCOVERY_RANGE",)})
    common = ["--params-file", str(params_file), "-p", "use_sim_time:=true"]
    stale = shm_cleanup.remove_stale_segments()
    if stale:
        print(f"los_graph: removed {len(stale)} Fast DDS shared-memory segments of dead processes from /dev/shm "
              "(left by processes killed earlier; they slow a graph down)", file=sys.stderr)
    graph = Graph(run_dir, env)
    participants = graph_participants(scenario, len(namespaces), record)
    if env["ROS_AUTOMATIC_DISCOVERY_RANGE"].upper() == "LOCALHOST" and participants > LOCALHOST_PARTICIPANTS:
        print(f"los_graph: warning: {participants} processes (DDS participants) in one domain; with "
              f"ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST a participant finds at most {LOCALHOST_PARTICIPANTS} "
              "others on this host, so the graph may not connect (sim_clock then never starts)", file=sys.stderr)

    import rclpy  # after the environment is set
    from rclpy.executors import SingleThreadedExecutor

    from los_observer.bringup.graph_monitor_node import GraphMonitorNode

    rclpy.init()
    grouped = len(namespaces) > 1
    monitors = [GraphMonitorNode(scenario, namespace=ns, diagnostics_topic=f"{ns}/diagnostics" if grouped
                                 else topics.DIAGNOSTICS.name) for ns in namespaces]
    monitor = monitors[0]
    executor = SingleThreadedExecutor()
    for node in monitors:
        executor.add_node(node)
    status = EXIT_GRAPH_FAILED
    failure = ""
    faults: dict = {"silence": [list(spec) for spec in args.silence]} if args.silence else {}
    wall_start = time.monotonic()
    cpu_at_clock_start: dict[str, float | None] = {}
    cpu_at_end: dict[str, float | None] = {}
    run_wall = [math.nan, math.nan]   # wall (monotonic) times of the clock's start and of the run's end

    def sample_cpu() -> dict[str, float | None]:
        values = graph.cpu_seconds()
        values[LAUNCHER_PROCESS] = sum(os.times()[:2])
        return values

    try:
        if record:
            graph.start(RECORDER_NODE, "recorder", common)
        for ns in namespaces:
            # Each group's diagnostics on its own topic: see the module docstring.
            group_args = common + (["-r", f"{topics.DIAGNOSTICS.name}:={ns}/diagnostics"] if grouped else [])
            graph.start(node_params.ROBOT_NODE, "robot_sim", group_args, ns)
            graph.start(node_params.TARGET_NODE, "target_sim", group_args, ns)
            for sensor in scenario.sensors:
                graph.start(sensor.name, "range_sensor", group_args, ns)
            graph.start(node_params.OBSERVER_NODE, "observer", group_args, ns)
            graph.start(node_params.LINK_NODE, "command_link", group_args, ns)

        deadline = time.monotonic() + args.connect_timeout
        # The recorder's own /clock subscription (use_sim_time) counts in graph_ready's tally.
        extra_clock = 1 if record else 0
        clock_total = len(namespaces) * clock_subscribers_per_group(scenario) + extra_clock
        # Sim seconds the links need after the observers stopped: their delay + one /clock step.
        drain_seconds = group_params[node_params.LINK_NODE]["delay"] + args.jitter + scenario.sample_time / 4.0

        # sim_clock starts with the nodes (discovering a new participant can take a few seconds)
        # and holds the time at 0 until the launcher calls its ~/start below. Four /clock
        # ticks per sample: every node's sample timer (T_s / 4) sees each grid point.
        clock_wait = clock_total + extra_clock   # + the recorder's raw /clock subscription
        graph.start(node_params.CLOCK_NODE, "sim_clock",
                    ["-p", f"rate_factor:={args.rate}", "-p", f"step:={scenario.sample_time / 4.0}",
                     "-p", f"wait_for_subscribers:={clock_wait}", "-p", "wait_for_start:=true",
                     "-p", f"end_time:={time_limit + 5.0 + drain_seconds}"])
        matched_nodes = [node_params.TARGET_NODE, *(s.name for s in scenario.sensors), node_params.OBSERVER_NODE,
                         node_params.LINK_NODE, node_params.ROBOT_NODE]

        def not_ready() -> list[str]:
            if grouped:
                missing = [item for m in monitors for item in m.graph_ready(clock_subscribers=clock_total)]
                missing = list(dict.fromkeys(missing))   # the /clock line once, not once per group
            else:
                missing = monitor.graph_ready(extra_clock)
            missing = missing or (monitor.recorder_ready(RECORDER_NODE) if record else [])
            # The graph shows an endpoint before its peers have matched it: a sample sent then is
            # lost (seen: an observer that never got the first two samples of a run).
            return missing or [item for m in monitors for item in m.endpoints_matched(matched_nodes)]

        missing = not_ready()
        while missing and not graph.failed():
            if time.monotonic() > deadline:
                failure = "graph did not connect: " + "; ".join(missing)
                break
            executor.spin_once(timeout_sec=0.1)
            missing = not_ready()
        if graph.failed():
            failure = "; ".join(graph.failed())
        if not failure:
            failure = start_clock(monitor, executor, deadline)
        if not failure:
            groups_text = f", {len(namespaces)} groups" if grouped else ""
            print(f"los_graph: scenario {scenario.name}{groups_text}, {len(graph.processes)} processes, "
                  f"rate x{args.rate:g}, ROS_DOMAIN_ID={env.get('ROS_DOMAIN_ID', '0')}, run folder {run_dir}",
                  flush=True)
            last_report = 0.0
            # sim_clock holds the time at 0 until it has matched every /clock subscription itself.
            clock_deadline = time.monotonic() + args.connect_timeout
            while not all(m.capture.captured for m in monitors) and monitor.sim_time < time_limit:
                if graph.failed():
                    failure = "; ".join(graph.failed())
                    break
                executor.spin_once(timeout_sec=0.05)
                if (args.kill_observer_at is not None and "observer_killed_at" not in faults
                        and monitor.sim_time >= args.kill_observer_at):
                    faults["observer_killed_at"] = monitor.sim_time
                    for label in graph.labels():
                        if label.rsplit("/", 1)[-1] == node_params.OBSERVER_NODE:
                            graph.kill_and_restart(label, f"--kill-observer-at {args.kill_observer_at:g}")
                    if not args.quiet:
                        print(f"  sim t = {faults['observer_killed_at']:7.2f} s   observer killed with SIGKILL and "
                              "started again", flush=True)
                if not cpu_at_clock_start and monitor.sim_time > 0.0:
                    cpu_at_clock_start, run_wall[0] = sample_cpu(), time.monotonic()
                if not cpu_at_clock_start and time.monotonic() > clock_deadline:
                    failure = (f"sim_clock did not start within {args.connect_timeout:g} s: it waits until it has "
                               f"matched {clock_wait} /clock subscriptions (the launcher sees "
                               f"{monitor.count_subscribers(topics.CLOCK.name)})")
                    break
                if not args.quiet and time.monotonic() - last_report > 2.0 and monitor.target_truth:
                    last_report = time.monotonic()
                    print(f"  sim t = {max(monitor.sim_time, 0.0):7.2f} s   robot-target " + (
                        "  ".join(f"{m.group.strip('/')} {m.latest_distance:.2f}" for m in monitors) + " m"
                        if grouped else f"{monitor.latest_distance:8.2f} m"), flush=True)
            cpu_at_end, run_wall[1] = sample_cpu(), time.monotonic()
            if not failure:
                captured = all(m.capture.captured for m in monitors)
                status = EXIT_CAPTURED if captured else EXIT_NOT_CAPTURED
                # The nodes report once per second of sim time: wait for a report after the end.
                end, deadline = monitor.sim_time, time.monotonic() + 10.0
                reporting = [node_params.LINK_NODE, node_params.ROBOT_NODE, node_params.OBSERVER_NODE]
                while (not all(m.diagnostics_newer_than(reporting, end) for m in monitors)
                       and time.monotonic() < deadline):
                    executor.spin_once(timeout_sec=0.05)
                # The result keeps the counters as they were at the end (without the observer the
                # robot would report a command timeout during the drain).
                reports = [copy.deepcopy(m.diagnostics) for m in monitors]
                drain_links(graph, executor, monitors, drain_seconds, args.rate)
                for m, report in zip(monitors, reports):
                    m.diagnostics = report
    except KeyboardInterrupt:
        failure = "interrupted"
    finally:
        if not cpu_at_end:
            cpu_at_end, run_wall[1] = sample_cpu(), time.monotonic()
        pids = {name: proc.pid for name, proc, _ in graph.processes}
        graph.stop()
        wall_seconds = time.monotonic() - wall_start
        if grouped:
            result = summarise_groups(scenario, monitors, wall_seconds, failure, args)
        else:
            result = summarise(scenario, monitor, wall_seconds, failure, args)
        result.update(cpu_usage(pids, cpu_at_clock_start, cpu_at_end, run_wall))
        if faults or args.kill_observer_at is not None:
            result["faults"] = {**faults, "kill_observer_at": args.kill_observer_at}
        executor.shutdown()
        for node in monitors:
            node.destroy_node()
        rclpy.try_shutdown()
    if record:
        result["bag"] = write_bag_report(run_dir, scenario) if not grouped else bag_summary(run_dir)
    (run_dir / "result.json").write_text(json.dumps(result, indent=2))
    print(format_result(result))
    if failure:
        print(f"los_graph: error: {failure} (logs in {run_dir})", file=sys.stderr)
    return status


def start_clock(node, executor, deadline: float) -> str:
    """Call sim_clock's ~/start (std_srvs/Trigger) from ``node``; "" when it answered, else why not."""
    from std_srvs.srv import Trigger

    client = node.create_client(Trigger, f"/{node_params.CLOCK_NODE}/start")
    while not client.service_is_ready():
        if time.monotonic() > deadline:
            return f"sim_clock's /{node_params.CLOCK_NODE}/start service did not appear"
        executor.spin_once(timeout_sec=0.05)
    future = client.call_async(Trigger.Request())
    while not future.done():
        if time.monotonic() > deadline:
            return f"sim_clock did not answer /{node_params.CLOCK_NODE}/start"
        executor.spin_once(timeout_sec=0.05)
    return ""


def drain_links(graph: Graph, executor, monitors: list, drain_seconds: float, rate: float) -> None:
    """Stop the observers (no new command), then let the clock run until each command link has
    released what it holds: every command the observers sent reaches its robot, and the bag,
    before the graph stops (without this the stop cut one command in the link now and then)."""
    observers = [label for label in graph.labels() if label.rsplit("/", 1)[-1] == node_params.OBSERVER_NODE]
    graph.stop_nodes(observers)
    deadline = time.monotonic() + 10.0
    while graph.running(observers) and time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.05)
    release = monitors[0].sim_time + drain_seconds
    deadline = time.monotonic() + 5.0 + drain_seconds / rate
    while time.monotonic() < deadline and not (
            monitors[0].sim_time >= release and all(m.robot_commands_seen >= m.commands_seen for m in monitors)):
        executor.spin_once(timeout_sec=0.05)


def cpu_usage(pids: dict[str, int], at_start: dict[str, float | None], at_end: dict[str, float | None],
              run_wall: list[float]) -> dict:
    """Per process: pid, CPU seconds in all (up to the end of the run) and while the clock ran
    (from the first advance of /clock the launcher saw to the end), and that share of one core."""
    run_seconds = run_wall[1] - run_wall[0] if at_start else math.nan
    processes = {}
    for name, total in at_end.items():
        start = at_start.get(name)
        during = total - start if total is not None and start is not None else None
        if during is not None and during < 0:
            during = None          # a process started again (--kill-observer-at): its CPU began anew
        processes[name] = {"pid": pids.get(name, os.getpid()), "cpu_seconds": total, "run_cpu_seconds": during,
                           "run_cpu_share": during / run_seconds if during is not None and run_seconds > 0 else None}
    return {"run_wall_seconds": run_seconds if math.isfinite(run_seconds) else None, "processes": processes}


def bag_summary(run_dir: Path) -> dict:
    """The recorded bag of a multi-group run: its path, message count and topics (no report)."""
    from los_interfaces_py.bag import store

    bag = run_dir / BAG_FOLDER
    try:
        info = store.info(bag)
        return {"path": str(bag), "messages": info.message_count, "topics": {t.name: t.count for t in info.topics},
                "report": None}
    except (store.BagError, OSError, ValueError) as error:
        print(f"los_graph: warning: cannot read the bag: {error}", file=sys.stderr)
        return {"path": str(bag), "error": str(error)}


def recorder_parameters(run_dir: Path, args: argparse.Namespace, scenario: scenarios.Scenario) -> dict:
    """The recorder's parameters: every topic into run_dir/bag, with the scenario and the run's
    settings in the bag's custom_data (so that a report or a replay needs the bag alone)."""
    scenario_file = run_dir / "scenario.yaml"
    scenario_file.write_text(run_info.scenario_text(args.scenario, delay_steps=scenario.delay.steps,
                                                    predictor=scenario.delay.predictor))
    run_file = run_dir / "run.json"
    run_file.write_text(json.dumps({"tool": "los_graph", "scenario": scenario.name, "rate_factor": args.rate,
                                    "time_limit": args.time_limit, "jitter": args.jitter, "drop": args.drop,
                                    "link_seed": args.link_seed, "time_origin": 0.0, "run_dir": str(run_dir)}))
    return {"output": str(run_dir / BAG_FOLDER), "compression": args.compression,
            "custom_data_files": [f"{run_info.SCENARIO_KEY}={scenario_file.resolve()}",
                                  f"{run_info.RUN_KEY}={run_file.resolve()}"]}


def write_bag_report(run_dir: Path, scenario: scenarios.Scenario) -> dict:
    """The report from the recorded bag alone: report.json and report.png in the run folder."""
    from los_interfaces_py.bag import store

    from los_observer.evaluation import bag_report

    bag = run_dir / BAG_FOLDER
    try:
        data = bag_report.read_bag(bag)
        (run_dir / "report.json").write_text(json.dumps(bag_report.summarise_bag(data), indent=2))
        bag_report.plot_report(data, run_dir / bag_report.REPORT_PNG)
        return {"path": str(bag), "messages": store.info(bag).message_count, "report": "report.json",
                "plot": bag_report.REPORT_PNG}
    except (store.BagError, bag_report.BagReportError, scenarios.ScenarioError, OSError, ValueError) as error:
        print(f"los_graph: warning: no report from the bag: {error}", file=sys.stderr)
        return {"path": str(bag), "error": str(error)}


def summarise(scenario, monitor, wall_seconds: float, failure: str, args) -> dict:
    capture = monitor.capture
    link = monitor.diagnostics.get(node_params.LINK_NODE, {})
    robot = monitor.diagnostics.get(node_params.ROBOT_NODE, {})
    observer = monitor.diagnostics.get(node_params.OBSERVER_NODE, {})
    return {
        "scenario": scenario.name, "delay_steps": scenario.delay.steps, "predictor": scenario.delay.predictor,
        "rate_factor": args.rate, "captured": capture.captured, "capture_time": capture.capture_time,
        "miss_distance": capture.miss_distance if math.isfinite(capture.miss_distance) else None,
        "los_deviation_rms": capture.los_deviation_rms, "los_deviation_max": capture.los_deviation_max,
        "target_rmse": monitor.rmse(), "samples": len(monitor.target_truth), "wall_seconds": wall_seconds,
        "link": link, "robot": robot, "observer": observer,
        # The clock's own diagnostics are on the root /diagnostics: a group's monitor has none.
        "clock": monitor.diagnostics.get(node_params.CLOCK_NODE, {}),
        "sensors": {s.name: monitor.diagnostics.get(s.name, {}) for s in scenario.sensors},
        "failure": failure or None,
    }


def summarise_groups(scenario, monitors, wall_seconds: float, failure: str, args) -> dict:
    """The result of a multi-group run: the run's settings and one ``summarise`` per group."""
    groups = {m.group.strip("/"): summarise(scenario, m, wall_seconds, failure, args) for m in monitors}
    return {"scenario": scenario.name, "delay_steps": scenario.delay.steps, "predictor": scenario.delay.predictor,
            "rate_factor": args.rate, "groups": len(monitors), "captured": all(g["captured"] for g in groups.values()),
            "samples": min(g["samples"] for g in groups.values()), "wall_seconds": wall_seconds,
            "failure": failure or None, "group_results": groups}


def format_groups_result(result: dict) -> str:
    """The table of a multi-group run: one row per group."""
    header = (f"scenario {result['scenario']} (ROS 2 graph, {result['groups']} groups, "
              f"rate x{result['rate_factor']:g}, {result['wall_seconds']:.1f} s wall)")
    columns = "  group  captured at  miss [m]  LOS rms/max [m]  fused RMSE [m]  late  early  max age [ms]  missing sensor"
    lines = [header, columns]
    for name, g in result["group_results"].items():
        robot, observer = g["robot"], g["observer"]
        capture = f"{g['capture_time']:9.2f} s" if g["captured"] else "       no  "
        miss = "-" if g["miss_distance"] is None else f"{g['miss_distance']:.3f}"
        lines.append(f"  {name:<5}  {capture}  {miss:>8}  {g['los_deviation_rms']:6.3f}/{g['los_deviation_max']:<7.3f}  "
                     f"{g['target_rmse'].get('fused', math.nan):14.3f}  {robot.get('commands_late', '-'):>4}  "
                     f"{robot.get('commands_early', '-'):>5}  {robot.get('max_command_age_ms', '-'):>12}  "
                     f"{observer.get('fused_with_missing_sensor', '-'):>14}")
    return "\n".join(lines)


def format_result(result: dict) -> str:
    def row(label: str, value: str) -> str:
        return f"  {label:<36}{value}"

    if "group_results" in result:
        return format_groups_result(result)
    capture = f"yes, at t = {result['capture_time']:.2f} s" if result["captured"] else "no"
    miss = result["miss_distance"]
    lines = [f"scenario {result['scenario']} (ROS 2 graph, rate x{result['rate_factor']:g}, "
             f"{result['wall_seconds']:.1f} s wall)",
             row("command delay", f"n = {result['delay_steps']}, "
                 + ("predictor on" if result["predictor"] else "no compensation") if result["delay_steps"] else "none"),
             row("captured", capture),
             row("miss distance", "-" if miss is None else f"{miss:.3f} m"),
             row("LOS deviation", f"rms {result['los_deviation_rms']:.3f} m, max {result['los_deviation_max']:.3f} m"),
             row("target position RMSE", ", ".join(f"{k} {v:.3f} m" for k, v in result["target_rmse"].items()))]
    clock = result.get("clock") or {}
    if "achieved_rate_factor" in clock:
        slipped = int(clock.get("slipped_steps", "0"))
        lines.append(row("clock achieved rate", f"x{float(clock['achieved_rate_factor']):.2f}"
                         + (f", {slipped} /clock step{'s' if slipped > 1 else ''} slipped (the machine was busy)"
                            if slipped else "")))
    lines += diagnostics_rows(result, row)
    for name, values in result.get("sensors", {}).items():
        if values.get("silenced", "0") != "0":
            lines.append(row(f"{name} silenced", values["silenced"]))
    faults = result.get("faults")
    if faults:
        injected = [f"{sensor} silent {start:g}-{end:g} s" for sensor, start, end in faults.get("silence", [])]
        if faults.get("observer_killed_at") is not None:
            injected.append(f"observer killed and restarted at t = {faults['observer_killed_at']:.2f} s")
        lines.append(row("faults injected", "; ".join(injected) or "none"))
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        if not (args.rate > 0 and math.isfinite(args.rate)):
            raise scenarios.ScenarioError("--rate: must be > 0")
        if not 0.0 <= args.drop <= 1.0 or args.jitter < 0:
            raise scenarios.ScenarioError("--drop must be in [0, 1] and --jitter >= 0")
        if not 1 <= args.groups <= MAX_GROUPS:
            raise scenarios.ScenarioError(f"--groups: must be in [1, {MAX_GROUPS}], got {args.groups}")
        scenarios.load(args.scenario)
    except scenarios.ScenarioError as error:
        print(f"los_graph: error: {error}", file=sys.stderr)
        return EXIT_INVALID
    return run(args)


if __name__ == "__main__":
    sys.exit(main())
