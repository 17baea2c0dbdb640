"""The phases of a ``los_graph`` run that need ROS and the node processes: start, connect,
supervise, the ROS side of collect (the nodes' last reports) and finish (drain the links, stop
every process, shut rclpy down). Each phase is a function of a ``Session`` (the plan, the
processes, the monitors and their executor) and a ``RunRecord`` (what happened so far; see
results.py): the state a phase leaves for the next is in those two, never in closures.

rclpy and the monitor node are imported inside ``open_session``, after the launcher's
environment has been set from the plan.
"""

from __future__ import annotations

import copy
import os
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from los_interfaces_py import dds_profile, shm_cleanup, timebase, topics
from los_interfaces_py import params as node_params
from los_interfaces_py.allow_list import qualify
from los_observer.bringup.plan import MONITOR_NODE, RECORDER_NODE, LaunchPlan
from los_observer.bringup.processes import Graph, LaunchError
from los_observer.bringup.results import LAUNCHER_PROCESS, GroupObservation, RunRecord

SPIN_SECONDS = 0.05  # one executor turn while supervising, collecting, draining
CONNECT_SPIN_SECONDS = 0.1  # one turn while waiting for the graph to connect
# How often the connect phase looks at the graph: a look costs a graph query per endpoint
# (about a second for 16 groups), the callbacks run between the looks.
CONNECT_CHECK_SECONDS = 0.5
# [s, wall] how long the launcher looks for another graph with its node names in the domain
# before it starts a process (discovery on the local host took 0.1-0.6 s here)
DISCOVERY_SECONDS = 1.0
PROGRESS_PERIOD = 2.0  # wall seconds between progress lines
REPORT_WAIT = 10.0  # wall seconds for the nodes' reports after the end
OBSERVER_STOP_WAIT = 10.0  # wall seconds for the observers to exit in the drain
REPORTING_NODES = [node_params.LINK_NODE, node_params.ROBOT_NODE, node_params.OBSERVER_NODE]


@dataclass
class Session:
    """The live parts of a run: its plan, the node processes, the monitors (one per group,
    GraphMonitorNode) and the executor that spins them."""

    plan: LaunchPlan
    graph: Graph
    monitors: list[Any]
    executor: Any
    wall_start: float
    conflict: str = ""  # another graph of these node names runs in the domain (look_for_...)
    steady: Callable[[], float] = time.monotonic  # what ``spin`` times its turns by

    @property
    def monitor(self) -> Any:
        """The first group's monitor: its clock is the run's sim time."""
        return self.monitors[0]

    def spin(self, seconds: float = SPIN_SECONDS) -> None:
        """Run the monitors' callbacks for ``seconds``: every one that is ready, not only the
        first (one spin_once runs one callback; 16 monitors fed a dozen reports a second each
        fell behind, their readers dropped reports and the graph never looked connected)."""
        # Always the same timeout: rclpy's executor serves the ready callbacks of one wait in
        # turn only while spin_once's arguments stay the same; a new timeout makes a new wait,
        # whose first ready callback (the first monitor's) wins again, and the later monitors
        # starve (seen: 16 groups, half the monitors never took a report).
        deadline = self.steady() + seconds
        while True:
            self.executor.spin_once(timeout_sec=min(seconds, SPIN_SECONDS))
            if self.steady() >= deadline:
                return

    def sample_cpu(self) -> dict[str, float | None]:
        """CPU seconds so far of every node process and of the launcher itself."""
        values = self.graph.cpu_seconds()
        values[LAUNCHER_PROCESS] = sum(os.times()[:2])
        return values


# --------------------------------------------------------------------------- start
def prepare_run_folder(plan: LaunchPlan) -> None:
    """Create the run folder and write the plan's files (parameters, the bag's scenario)."""
    plan.run_dir.mkdir(parents=True, exist_ok=True)
    for path, text in plan.files().items():
        path.write_text(text)


def open_session(plan: LaunchPlan) -> Session:
    """Set the launcher's environment, clear stale Fast DDS segments, start rclpy and one
    monitor per group. No node process runs yet (start_processes)."""
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = plan.env["ROS_AUTOMATIC_DISCOVERY_RANGE"]
    dds_profile.use_project_profile()  # the nodes set it themselves (ros_params.init_rclpy)
    stale = shm_cleanup.remove_stale_segments()
    if stale:
        print(
            f"los_graph: removed {len(stale)} Fast DDS shared-memory segments of dead "
            "processes from /dev/shm (left by processes killed earlier; they slow a graph "
            "down)",
            file=sys.stderr,
        )
    for warning in plan.warnings:
        print(f"los_graph: warning: {warning}", file=sys.stderr)

    import rclpy  # after the environment is set

    from los_interfaces_py.publisher_gid import GidExecutor
    from los_observer.bringup.graph_monitor_node import GraphMonitorNode

    rclpy.init()
    # Another graph of these node names must not see this one's monitors either (in lockstep
    # they would report to its clock): with one, they stay out of the lockstep.
    conflict = hold_domain(plan) or look_for_another_graph(plan)
    monitors = [
        GraphMonitorNode(
            plan.scenario,
            namespace=ns,
            diagnostics_topic=(f"{ns}/diagnostics" if plan.grouped else topics.DIAGNOSTICS.name),
            lockstep=plan.lockstep and not conflict,
        )
        for ns in plan.namespaces
    ]
    executor = GidExecutor()  # the monitors' allow-lists need each message's publisher GID
    for node in monitors:
        executor.add_node(node)
    graph = Graph(plan.run_dir, plan.env)
    return Session(plan, graph, monitors, executor, time.monotonic(), conflict)


def start_processes(session: Session) -> str:
    """Start every node process of the plan in order (sim_clock last, holding the time at 0).
    Returns "" or why a process could not be started, or why none was: another graph with
    this graph's node names already runs in the domain (``open_session`` looked)."""
    if session.conflict:
        return session.conflict
    try:
        for launch in session.plan.nodes:
            session.graph.start(launch)
    except (LaunchError, OSError) as error:
        return str(error)
    return ""


# --------------------------------------------------------------------------- connect
def not_ready(session: Session) -> list[str]:
    """What is not connected yet: a data path without both ends, a topic the recorder has
    not subscribed to, an endpoint whose peers have not matched it. Empty when ready."""
    plan, monitors = session.plan, session.monitors
    if plan.grouped:
        missing = [
            item
            for m in monitors
            for item in m.graph_ready(clock_subscribers=plan.clock_subscribers)
        ]
        missing = list(dict.fromkeys(missing))  # the /clock line once, not once per group
    else:
        missing = session.monitor.graph_ready(plan.recorder_clock_subscribers)
    if not missing and plan.record:
        missing = session.monitor.recorder_ready(RECORDER_NODE)
    # The graph shows an endpoint before its peers have matched it: a sample sent then is
    # lost (seen: an observer that never got the first two samples of a run).
    matched = plan.matched_nodes()
    missing = missing or [item for m in monitors for item in m.endpoints_matched(matched)]
    return missing or absent_nodes(session.monitor, plan.wait_for_nodes)


def absent_nodes(node: Any, names: tuple[str, ...]) -> list[str]:
    """The nodes of --wait-for-node that ``node``'s graph does not show yet."""
    if not names:
        return []
    seen = {qualify(ns, name) for name, ns in node.get_node_names_and_namespaces()}
    return [
        f"node {name} (--wait-for-node) not in the graph" for name in names if name not in seen
    ]


def connect(session: Session) -> str:
    """Wait until every data path is connected and matched, then start sim_clock's time
    through its ~/start service. Returns "" or why the graph did not connect."""
    graph = session.graph
    deadline = time.monotonic() + session.plan.connect_timeout
    failure = ""
    missing = not_ready(session)
    while missing and not graph.failed():
        if time.monotonic() > deadline:
            failure = "graph did not connect: " + "; ".join(missing)
            break
        session.spin(CONNECT_CHECK_SECONDS)
        missing = not_ready(session)
    if graph.failed():
        failure = "; ".join(graph.failed())
    return failure or another_graph(session) or start_clock(session, deadline)


def another_graph(session: Session) -> str:
    """ "" or why the run must not go on: a node name of this graph runs in the domain more
    often than this run has started it. Two graphs with the same node names cannot be told
    apart by the allow-lists (README, "Trust"), and each would take the other's data."""
    plan = session.plan
    ours = {name: 1 for launch in plan.nodes for name in launch.node_names}
    ours.update({m.get_fully_qualified_name(): 1 for m in session.monitors})
    return _conflict(session.monitor, plan, ours)


def _conflict(node: Any, plan: LaunchPlan, ours: dict[str, int]) -> str:
    """Why ``node`` sees one of ``ours`` (name -> how many this run runs) more often."""
    seen = [f"{ns.rstrip('/')}/{name}" for name, ns in node.get_node_names_and_namespaces()]
    twice = sorted(name for name, mine in ours.items() if seen.count(name) > mine)
    if not twice:
        return ""
    return (
        f"another graph runs in ROS_DOMAIN_ID={plan.env.get('ROS_DOMAIN_ID', '0')}: "
        f"{', '.join(twice)} already there (or the remains of a killed run, gone within "
        "about 20 s); use another ROS_DOMAIN_ID"
    )


_HELD: list[Any] = []  # the domain lock files this launcher holds, open for its whole life


def hold_domain(plan: LaunchPlan) -> str:
    """ "" once this launcher holds its domain's lock on this host, else why not: another
    los_graph on this host runs in the domain. Exact, unlike looking at the graph (discovery
    takes its time; seen: a loaded machine's second launcher saw none of the first's nodes
    within a second). The lock goes with the process, however it ends."""
    import fcntl
    import tempfile
    from pathlib import Path

    domain = plan.env.get("ROS_DOMAIN_ID", "0")
    path = Path(tempfile.gettempdir()) / f"los_graph_domain_{domain}.lock"
    lock = path.open("a")
    try:
        fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        lock.close()
        return (
            f"another los_graph runs in ROS_DOMAIN_ID={domain} on this host (it holds "
            f"{path}); use another ROS_DOMAIN_ID"
        )
    _HELD.append(lock)
    return ""


def look_for_another_graph(plan: LaunchPlan) -> str:
    """Before this run starts anything that takes part in the graph: "" or why it must not
    start (``_conflict``), from a plain node that looks for DISCOVERY_SECONDS."""
    import rclpy

    node = rclpy.create_node("los_graph_discovery")
    names = [name for launch in plan.nodes for name in launch.node_names]
    names += [f"{ns}/{MONITOR_NODE}" for ns in plan.namespaces]
    ours = dict.fromkeys(names, 0)
    until = time.monotonic() + DISCOVERY_SECONDS
    try:
        while time.monotonic() < until and not _conflict(node, plan, ours):
            rclpy.spin_once(node, timeout_sec=CONNECT_SPIN_SECONDS)
        return _conflict(node, plan, ours)
    finally:
        node.destroy_node()


def start_clock(session: Session, deadline: float) -> str:
    """Call sim_clock's ~/start (std_srvs/Trigger) from the first monitor; "" when it
    answered, else why not."""
    from std_srvs.srv import Trigger

    service = f"/{node_params.CLOCK_NODE}/start"
    client = session.monitor.create_client(Trigger, service)
    while not client.service_is_ready():
        if time.monotonic() > deadline:
            return f"sim_clock's {service} service did not appear"
        session.spin()
    future = client.call_async(Trigger.Request())
    while not future.done():
        if time.monotonic() > deadline:
            return f"sim_clock did not answer {service}"
        session.spin()
    return ""


def announcement(plan: LaunchPlan) -> str:
    """The line printed once the clock runs."""
    groups = f", {len(plan.namespaces)} groups" if plan.grouped else ""
    return (
        f"los_graph: scenario {plan.scenario.name}{groups}, {len(plan.nodes)} processes, "
        f"{'lockstep, ' if plan.lockstep else ''}rate {plan.rate_text}, "
        f"ROS_DOMAIN_ID={plan.env.get('ROS_DOMAIN_ID', '0')}, "
        f"run folder {plan.run_dir}"
    )


# --------------------------------------------------------------------------- supervise
def supervise(session: Session, record: RunRecord) -> None:
    """Run until every group captured or the time limit passed: inject the faults, note when
    the clock starts (for the CPU figures), print progress. A node that exits, or a clock
    that does not start within the connect timeout, ends the run with record.failure."""
    plan, monitor = session.plan, session.monitor
    last_report = 0.0
    hold_faults(session)
    # sim_clock holds the time at 0 until it has matched every /clock subscription itself.
    clock_deadline = time.monotonic() + plan.connect_timeout
    while (
        not all(m.capture.captured for m in session.monitors)
        and monitor.sim_time < plan.time_limit
    ):
        if session.graph.failed():
            record.failure = "; ".join(session.graph.failed())
            break
        session.spin()
        inject_faults(session, record)
        if not record.cpu_at_clock_start:
            record.failure = note_clock_start(session, record, clock_deadline)
            if record.failure:
                break
        if (
            not plan.quiet
            and time.monotonic() - last_report > PROGRESS_PERIOD
            and monitor.target_truth
        ):
            last_report = time.monotonic()
            print(
                progress_line(
                    monitor.sim_time, [(m.group, m.latest_distance) for m in session.monitors]
                ),
                flush=True,
            )
    record.cpu_at_end, record.ended_wall = session.sample_cpu(), time.monotonic()
    record.supervised = not record.failure


def hold_faults(session: Session) -> None:
    """In lockstep, the monitors withhold their reports from --kill-observer-at's time on, so
    that the clock waits there until the kill (``inject_faults``): the observer is killed at
    that step, however fast the clock runs and whatever the machine does."""
    kill_at = session.plan.faults.kill_observer_at
    if kill_at is None:
        return
    for monitor in session.monitors:
        monitor.lockstep.hold(monitor.origin_ns + timebase.seconds_to_ns(kill_at))


def inject_faults(session: Session, record: RunRecord) -> None:
    """--kill-observer-at T: once sim time reaches T, SIGKILL every observer and start it
    again (once per run); record.faults["observer_killed_at"] says when."""
    kill_at = session.plan.faults.kill_observer_at
    if kill_at is None or "observer_killed_at" in record.faults:
        return
    if session.monitor.sim_time < kill_at:
        return
    record.faults["observer_killed_at"] = session.monitor.sim_time
    for label in session.plan.observer_labels:
        session.graph.kill_and_restart(label, f"--kill-observer-at {kill_at:g}")
    for monitor in session.monitors:  # held at kill_at (``hold_faults``): the clock goes on
        monitor.lockstep.release()
    if not session.plan.quiet:
        print(
            f"  sim t = {record.faults['observer_killed_at']:7.2f} s   observer killed with "
            "SIGKILL and started again",
            flush=True,
        )


def note_clock_start(session: Session, record: RunRecord, deadline: float) -> str:
    """Sample every process's CPU time when the clock first advances; "" or, once
    ``deadline`` passed without it, why the clock did not start."""
    if session.monitor.sim_time > 0.0:
        record.cpu_at_clock_start = session.sample_cpu()
        record.clock_started_wall = time.monotonic()
        return ""
    if time.monotonic() <= deadline:
        return ""
    seen = session.monitor.count_subscribers(topics.CLOCK.name)
    return (
        f"sim_clock did not start within {session.plan.connect_timeout:g} s: it waits "
        f"until it has matched {session.plan.clock_wait} /clock subscriptions (the launcher "
        f"sees {seen})"
    )


def progress_line(sim_time: float, distances: list[tuple[str, float]]) -> str:
    """One progress line: sim time and each group's robot-target distance."""
    if len(distances) > 1:
        text = "  ".join(f"{group.strip('/')} {distance:.2f}" for group, distance in distances)
        text += " m"
    else:
        text = f"{distances[0][1]:8.2f} m"
    return f"  sim t = {max(sim_time, 0.0):7.2f} s   robot-target {text}"


# --------------------------------------------------------------------------- collect
def collect_reports(session: Session, record: RunRecord) -> None:
    """The nodes report once per second of sim time: wait (up to REPORT_WAIT) for a report
    of the link, robot and observer of every group stamped after the end, and keep them in
    record.final_diagnostics (without the observer the robot reports a command timeout
    during the drain)."""
    end, deadline = session.monitor.sim_time, time.monotonic() + REPORT_WAIT
    while (
        not all(m.diagnostics_newer_than(REPORTING_NODES, end) for m in session.monitors)
        and time.monotonic() < deadline
    ):
        session.spin()
    record.final_diagnostics = [copy.deepcopy(m.diagnostics) for m in session.monitors]


def observations(session: Session, record: RunRecord) -> list[GroupObservation]:
    """What each group's monitor saw, with the diagnostics kept at the end if there are."""
    kept = record.final_diagnostics or [None] * len(session.monitors)
    return [GroupObservation.from_monitor(m, d) for m, d in zip(session.monitors, kept)]


# --------------------------------------------------------------------------- finish
def drain_links(session: Session) -> None:
    """Stop the observers (no new command), then let the clock run until each command link
    has released what it holds: every command the observers sent reaches its robot, and the
    bag, before the graph stops (without this the stop cut one command in the link now and
    then)."""
    graph, plan, monitors = session.graph, session.plan, session.monitors
    observers = plan.observer_labels
    deadline = time.monotonic() + OBSERVER_STOP_WAIT
    if plan.hosted:  # the group hosts run on without their observer nodes
        graph.detach_observers(observers)
        while (
            len(absent_nodes(session.monitor, tuple(plan.observer_nodes)))
            < len(plan.observer_nodes)
            and time.monotonic() < deadline
        ):
            session.spin()
    else:
        graph.stop_nodes(observers)
        while graph.running(observers) and time.monotonic() < deadline:
            session.spin()
    if plan.lockstep:
        announce_left(session, [n for n in plan.lockstep_nodes if n.endswith("/observer")])
    release = session.monitor.sim_time + plan.drain_seconds
    deadline = time.monotonic() + 5.0 + plan.drain_seconds / plan.rate
    while time.monotonic() < deadline and not (
        session.monitor.sim_time >= release
        and all(m.robot_commands_seen >= m.commands_seen for m in monitors)
    ):
        session.spin()


def announce_left(session: Session, nodes: list[str]) -> None:
    """Lockstep: tell the clock that ``nodes`` were stopped on purpose (a ``left`` report for
    each, from the first monitor), so that it no longer waits for them."""
    from diagnostic_msgs.msg import DiagnosticStatus

    from los_interfaces_py import lockstep
    from los_interfaces_py.lockstep_participant import status_message
    from los_interfaces_py.ros_params import qos_profile

    monitor = session.monitor
    pub = monitor.create_publisher(
        DiagnosticStatus, topics.LOCKSTEP.name, qos_profile(topics.LOCKSTEP_QOS)
    )
    deadline = time.monotonic() + 2.0
    while pub.get_subscription_count() < 1 and time.monotonic() < deadline:
        session.spin()
    for node in nodes:
        pub.publish(status_message(lockstep.left_report(node)))


def finish(session: Session, record: RunRecord) -> None:
    """Stop every process, shut the monitors and rclpy down; record the pids, the CPU at the
    end (if the run did not get that far) and the wall time, and what the monitors saw."""
    if not record.cpu_at_end:
        record.cpu_at_end, record.ended_wall = session.sample_cpu(), time.monotonic()
    record.pids = session.graph.pids()
    session.graph.stop()
    record.wall_seconds = time.monotonic() - session.wall_start
    record.observations = observations(session, record)
    import rclpy

    session.executor.shutdown()
    for node in session.monitors:
        node.destroy_node()
    rclpy.try_shutdown()
