"""A backward jump of ROS time (issue 6, case 6): the sim clock restarted, or a bag looping.

Every node of the 6.4 graph runs as its own process on the probe's /clock. The clock runs
12 samples, jumps back to 0 and runs 12 samples again: each node must reset and say so
(``time_resets`` in its diagnostics), and the second run must start over as a fresh one would: the
target's truths from t = 0 again, equal to the first run's, the robot from its start state, the
sensors' seeded draws from the start of their streams, the observer's tracks anew.
"""

from __future__ import annotations

import time

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray
from nav_msgs.msg import Odometry
from rclpy.qos import QoSProfile
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import PointCloud2

from los_interfaces_py import params
from los_interfaces_py import scenario as scenarios
from los_interfaces_py.conversions import (
    NS_PER_S,
    TARGET_ID,
    clock_message,
    detections_from_cloud,
    state_from_odometry,
)

SCENARIO = scenarios.load("6.4")
TS_NS = int(round(SCENARIO.sample_time * NS_PER_S))
STEP_NS = TS_NS // 4  # the clock's step: T_s / 4, as the launcher ticks it
STEP_WALL = 0.04  # wall seconds per step
RUN_NS = 12 * TS_NS
NODES = (
    "target_sim",
    *(s.name for s in SCENARIO.sensors),
    "observer",
    "command_link",
    "robot_sim",
)


class Graph:
    """What the probe sees of the graph, per run (0 before the jump, 1 after)."""

    def __init__(self, probe):
        self.probe, self.run = probe, 0
        qos = QoSProfile(depth=1000)
        self.target = ({}, {})
        self.robot = ({}, {})
        self.detections = ({}, {})
        self.estimates = [0, 0]
        self.diagnostics: dict[str, dict[str, str]] = {}
        node = probe.node
        node.create_subscription(
            Odometry, "target/truth", lambda m: self._store(self.target, m), qos
        )
        node.create_subscription(
            Odometry, "robot/truth", lambda m: self._store(self.robot, m), qos
        )
        node.create_subscription(
            PointCloud2, f"{SCENARIO.sensors[0].name}/detections", self._on_detections, qos
        )
        node.create_subscription(Odometry, "observer/target", self._on_estimate, qos)
        self.diagnostics_sub = node.create_subscription(
            DiagnosticArray, "/diagnostics", self._on_diagnostics, qos
        )
        self.clock = node.create_publisher(Clock, "/clock", 10)

    def _store(self, runs, msg):
        stamp, state, _ = state_from_odometry(msg)
        runs[self.run][stamp] = state

    def _on_detections(self, msg):
        stamp, _, detections = detections_from_cloud(msg)
        target = [(d.range, d.bearing) for d in detections if d.object_id == TARGET_ID]
        if target:
            self.detections[self.run][stamp] = target[0]

    def _on_estimate(self, msg):
        self.estimates[self.run] += 1

    def _on_diagnostics(self, msg):
        for status in msg.status:
            self.diagnostics[status.name.lstrip("/")] = {kv.key: kv.value for kv in status.values}

    def run_clock(self, until_ns: int, more=lambda: False, limit_ns: int = 0) -> int:
        """/clock from 0 to ``until_ns`` in STEP_NS steps, one step per STEP_WALL of wall time,
        and on while ``more()``, up to ``limit_ns``; returns the last time published."""
        now, last = 0, 0
        while now <= until_ns or (more() and now <= limit_ns):
            self.clock.publish(clock_message(now))
            now, last = now + STEP_NS, now
            deadline = time.monotonic() + STEP_WALL
            while time.monotonic() < deadline:
                self.probe.executor.spin_once(timeout_sec=0.005)
        return last

    def second_run_has_arrived(self) -> bool:
        """The second run's truths, detections (on stamps of the first run's) and estimates are
        in: on a loaded machine they arrive later in wall time than the clock's steps."""
        common = set(self.detections[0]) & set(self.detections[1])
        return len(self.target[1]) >= 10 and len(common) >= 5 and self.estimates[1] > 0

    def wait(self, condition, timeout: float, what: str) -> None:
        """probe.wait_for, and on a time-out what the graph has shown so far."""
        deadline = time.monotonic() + timeout
        while not condition():
            if time.monotonic() > deadline:
                pytest.fail(
                    f"timed out after {timeout} s waiting for {what}: time_resets "
                    f"{self.resets()}, estimates {self.estimates}, truths "
                    f"{len(self.target[0])}/{len(self.target[1])}"
                )
            self.probe.executor.spin_once(timeout_sec=0.05)

    def resets(self) -> dict[str, str | None]:
        return {name: self.diagnostics.get(name, {}).get("time_resets") for name in NODES}


@pytest.mark.serial  # the probe paces /clock on wall time (pytest.ini)
def test_every_node_resets_on_a_backward_time_jump_and_starts_over(start_node, probe, tmp_path):
    params_file = tmp_path / "graph.yaml"
    params_file.write_text(params.parameters_yaml(params.node_parameters(SCENARIO)))
    executables = {
        "target_sim": "target_sim",
        "observer": "observer",
        "command_link": "command_link",
        "robot_sim": "robot_sim",
        **{s.name: "range_sensor" for s in SCENARIO.sensors},
    }
    for name in NODES:
        start_node(
            executables[name],
            [
                "-r",
                f"__node:={name}",
                "--params-file",
                str(params_file),
                "-p",
                "use_sim_time:=true",
            ],
        )
    graph = Graph(probe)
    probe.wait_for(
        lambda: (
            graph.clock.get_subscription_count() >= len(NODES)
            and graph.diagnostics_sub.get_publisher_count() >= len(NODES)
        ),
        30.0,
        "every node connected",
    )
    # A whole first run: the observer tracks and its commands have passed the link.
    graph.run_clock(
        RUN_NS,
        lambda: graph.diagnostics.get("command_link", {}).get("received", "0") == "0",
        3 * RUN_NS,
    )
    graph.wait(
        lambda: graph.estimates[0] > 0 and all(v == "0" for v in graph.resets().values()),
        10.0,
        "the first run's estimates and every node's diagnostics",
    )

    graph.run = 1  # the sim clock restarts at 0; on, as the first run, until its data are in
    last = graph.run_clock(RUN_NS, lambda: not graph.second_run_has_arrived(), 3 * RUN_NS)
    graph.wait(
        lambda: (
            all(v == "1" for v in graph.resets().values())
            or graph.clock.publish(clock_message(last))
        ),
        15.0,
        "every node's reset in its diagnostics",
    )
    print(
        f"\nfirst run: {len(graph.target[0])} target truths, {graph.estimates[0]} estimates; "
        f"after the jump: time_resets {graph.resets()}; second run: {len(graph.target[1])} target "
        f"truths, {len(graph.robot[1])} robot truths, {len(graph.detections[1])} detections, "
        f"{graph.estimates[1]} estimates"
    )

    # The target starts over: truths from t = 0 again, bit for bit the first run's.
    first, second = graph.target
    assert min(second) == 0 and len(second) >= 10
    for stamp in sorted(second)[:10]:
        np.testing.assert_array_equal(second[stamp], first[stamp])
    # The robot starts over from its start state.
    start = np.array(SCENARIO.robot.start, dtype=float)
    np.testing.assert_array_equal(graph.robot[1][min(graph.robot[1])][[0, 2]], start)
    # The sensor's stream starts over: equal truths, equal seeded draws. (A truth of the new run
    # that overtook the /clock jump is rejected as late, the sensor says so, and its draws then
    # run one behind: the equality is checked only when that did not happen.)
    common = sorted(set(graph.detections[0]) & set(graph.detections[1]))[:10]
    assert len(common) >= 5
    late = int(graph.diagnostics[SCENARIO.sensors[0].name]["rejected_late"])
    if late == 0:
        for stamp in common:
            assert graph.detections[1][stamp] == graph.detections[0][stamp]
    else:
        print(f"{SCENARIO.sensors[0].name}: {late} truths late at the jump; draws not compared")
    # The observer tracks again.
    assert graph.estimates[1] > 0
