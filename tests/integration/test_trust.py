"""Trust: every node takes data only from the nodes meant to send it (docs/design.md, "Trust").

An intruder process (``intruder.py``: junk and well-formed wrong messages) publishes on
``sensor_1/detections`` or ``robot/cmd`` while ``los_graph 6.4`` runs in lockstep at
``--rate max``: the run equals the offline simulator exactly (the issue asks capture within
0.05 s and RMSE within 1 %; in lockstep nothing of the intruder's reaches a filter, so the
numbers are equal), every message of the intruder that reached a node is counted as foreign by
it and the intruder is named in its diagnostics; the lockstep clock neither counts nor awaits
them (the run ends). Invalid allow-lists end a node with exit status 2 and one line. An
observer killed and restarted resumes its tracks from its checkpoint.
"""

from __future__ import annotations

import json
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from graph_runs import assert_equals_offline, finish, graph_command, read_result, run_lockstep
from nav_msgs.msg import Odometry
from rclpy.serialization import deserialize_message
from support import find_executable, ros_env

from los_interfaces_py import params as node_params
from los_interfaces_py import scenario as scenarios
from los_interfaces_py.bag import store
from los_interfaces_py.conversions import state_from_odometry
from los_interfaces_py.measurement import VX, VY
from los_interfaces_py.timebase import seconds_to_ns
from los_observer.simulation.offline import simulate

INTRUDER = Path(__file__).with_name("intruder.py")
COUNT = 200


def start_intruder(
    domain_id: int, kind: str, topic: str, subscribers: int, *extra: str
) -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, str(INTRUDER), kind, topic, "--count", str(COUNT)]
        + ["--subscribers", str(subscribers), *extra],
        env=ros_env(domain_id),
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )


def intruder_sent(intruder: subprocess.Popen) -> dict:
    """What the intruder sent (``before_start``, ``sent`` in all), once it is stopped (SIGINT:
    it stays in the graph till then)."""
    if intruder.poll() is None:
        intruder.send_signal(signal.SIGINT)
    try:
        out, err = intruder.communicate(timeout=60)
    except subprocess.TimeoutExpired:
        intruder.kill()
        out, err = intruder.communicate()
    assert intruder.returncode == 0, err
    return json.loads(out.strip().splitlines()[-1])


@pytest.mark.parametrize(
    "kind, topic, readers",
    [
        # sensor_1/detections: the observer reads it; robot/cmd: the robot and the monitor.
        ("detections", "sensor_1/detections", {"observer": "observer"}),
        ("cmd", "robot/cmd", {"robot": "robot_sim", "monitor": None}),
    ],
)
def test_an_intruder_changes_nothing_and_is_counted_and_named(
    tmp_path, domain_id, kind, topic, readers
):
    """COUNT messages reach the readers before the clock starts (--wait-for-node): each is
    counted, whatever the load. The intruder goes on publishing while the run goes: those
    are counted too, except the ones that arrive after a node's last diagnostics."""
    intruder = start_intruder(domain_id, kind, topic, len(readers))
    try:
        out, result = run_lockstep(
            tmp_path,
            domain_id,
            "6.4",
            "--wait-for-node",
            "intruder_sent",
            record=kind == "detections",
        )
    finally:
        sent = intruder_sent(intruder)
    assert out.returncode == 0, out.stderr
    assert_equals_offline(result, scenarios.load("6.4"))
    print(f"intruder: {sent}")
    assert sent["before_start"] == COUNT
    for section in (key for key, node in readers.items() if node):
        values = result[section]
        print(
            f"{section}: foreign_messages {values['foreign_messages']}, "
            f"foreign_publishers {values['foreign_publishers']!r}"
        )
        counted = int(values["foreign_messages"])
        assert COUNT <= counted <= sent["sent"]
        assert values["foreign_publishers"] == f"/{topic}: /intruder ({counted})"
        assert values["held_unresolved"] == "0"
        log = (tmp_path / "run" / f"{readers[section]}.log").read_text()
        named = [line for line in log.splitlines() if "dropping messages from /intruder" in line]
        assert len(named) == 1, named  # named once
    if kind == "detections":
        assert result["observer"]["rejected_detections"] == "0"  # the junk never got that far
        # The recorder records everything and says who else published (its last line).
        recorder = (tmp_path / "run" / "recorder.log").read_text()
        (line,) = [x for x in recorder.splitlines() if x.startswith("recorder: foreign")]
        print(line)
        assert line.startswith(f"recorder: foreign publishers: /{topic}: /intruder (")
    else:
        assert result["robot"]["commands_rejected"] == "0"
        assert result["robot"]["commands_superseded"] == "0"


def test_an_intruder_that_never_matches_does_not_hold_the_start(tmp_path, domain_id):
    """A best-effort publisher on sensor_1/detections is in the graph but never matches the
    observer's reliable reader. The observer counts only its allowed publishers when it
    checks that its inputs are matched, so it announces itself and the run starts and ends
    as offline (before, it waited for the intruder's match for ever)."""
    intruder = start_intruder(domain_id, "detections", "sensor_1/detections", 1, "--best-effort")
    try:
        out, result = run_lockstep(tmp_path, domain_id, "6.4", "--wait-for-node", "intruder_sent")
    finally:
        sent = intruder_sent(intruder)
    assert out.returncode == 0, out.stderr
    assert_equals_offline(result, scenarios.load("6.4"))
    print(f"intruder: {sent}; observer foreign_messages {result['observer']['foreign_messages']}")
    assert sent["sent"] > 0 and result["observer"]["foreign_messages"] == "0"


def observer_params_file(tmp_path: Path) -> str:
    path = tmp_path / "observer.yaml"
    values = node_params.node_parameters(scenarios.load("6.4"))[node_params.OBSERVER_NODE]
    path.write_text(node_params.parameters_yaml({node_params.OBSERVER_NODE: values}))
    return str(path)


@pytest.mark.parametrize(
    "exe, override, message",
    [
        ("robot_sim", "cmd.allowed_publishers:=['no such node']", "cmd.allowed_publishers: "),
        ("command_link", "cmd.allowed_publishers:=['*', 'observer']", "cmd.allowed_publishers: "),
        ("observer", "sensor_1.allowed_publishers:=['sensor-1']", "sensor_1.allowed_publishers: "),
        ("range_sensor", "extra_allowed_publishers:=['/a//b']", "extra_allowed_publishers: "),
    ],
)
def test_an_invalid_allow_list_ends_the_node_with_status_2_and_one_line(
    tmp_path, domain_id, exe, override, message
):
    args = ["--ros-args"]
    if exe == "observer":
        args += ["--params-file", observer_params_file(tmp_path)]
    if exe == "range_sensor":
        args += ["-r", "__node:=sensor_1"]
    done = subprocess.run(
        [find_executable(exe), *args, "-p", override],
        env=ros_env(domain_id),
        capture_output=True,
        text=True,
        timeout=60,
    )
    lines = done.stderr.strip().splitlines()
    print(done.stderr)
    assert done.returncode == 2
    assert len(lines) == 1 and lines[0].startswith(f"{exe}: invalid parameter {message}"), lines


# --------------------------------------------------------------------------- observer restart
def recorded_states(bag: Path, topic: str) -> dict[int, tuple[np.ndarray, np.ndarray]]:
    """stamp -> (state [x, vx, y, vy], covariance) of every Odometry recorded on ``topic``."""
    out = {}
    for m in store.read_messages(bag, [topic]):
        stamp, state, cov = state_from_odometry(deserialize_message(m.data, Odometry))
        out[stamp] = (state, cov)
    return out


def test_a_restarted_observer_resumes_its_tracks_within_3_sigma(observer_killed_at_15_s):
    """SIGKILL at t = 15 s and restart (lockstep): the new observer resumes from the checkpoint
    the old one wrote; its first estimates of target and robot are within 3 sigma of the truth
    on every state component, with a velocity covariance that is not a one-point start's, and
    the capture is at the uninterrupted run's time (cost printed)."""
    out, result, run_dir = observer_killed_at_15_s  # shared with test_lockstep
    assert out.returncode == 0, out.stderr
    observer = result["observer"]
    assert observer["resumed_from_checkpoint"] == "true", observer["checkpoint_refused"]
    scenario = scenarios.load("6.4")
    first = seconds_to_ns(float(observer["checkpoint_t"]) + float(observer["checkpoint_age"]))
    bag = run_dir / "bag"
    v_std = scenario.estimation.initial_velocity_std
    for estimate, truth in (
        ("observer/target", "target/truth"),
        ("observer/robot", "robot/truth"),
    ):
        estimates, truths = recorded_states(bag, "/" + estimate), recorded_states(bag, "/" + truth)
        for stamp in sorted(s for s in estimates if s >= first)[:3]:
            state, cov = estimates[stamp]
            sigma = np.sqrt(np.diag(cov))
            error = state - truths[stamp][0]
            print(f"{estimate} t = {stamp / 1e9:.2f} s: |error| / sigma {np.abs(error) / sigma}")
            assert np.all(np.abs(error) <= 3.0 * sigma), (estimate, stamp, error, sigma)
            assert np.all(sigma[[VX, VY]] < 0.25 * v_std)  # not restarted from one detection
    offline = simulate(scenario, with_centralised=False)
    cost = result["capture_time"] - offline.capture_time
    print(
        f"capture {result['capture_time']:.2f} s, uninterrupted {offline.capture_time:.2f} s: "
        f"restart cost {cost:+.2f} s (checkpoint t = {observer['checkpoint_t']} s, "
        f"{observer['checkpoint_age']} s before the first detection)"
    )
    assert result["captured"] and abs(cost) <= 0.05


# --------------------------------------------------------------------------- publisher GID
def test_the_gid_executor_gives_each_message_its_publishers_graph_gid(domain_id):
    """publisher_gid.GidExecutor takes a marked subscription with rcl's C API: the GID that
    comes with each message is the publisher's endpoint GID in the graph (what the
    allow-lists compare), and the message itself is unchanged."""
    import rclpy
    from rclpy.context import Context
    from std_msgs.msg import String

    from los_interfaces_py.publisher_gid import PUBLISHER_GID, GidExecutor, mark

    context = Context()
    rclpy.init(context=context, domain_id=domain_id)
    try:
        a = rclpy.create_node("gid_pub", context=context)
        b = rclpy.create_node("gid_sub", context=context)
        got: list = []
        sub = b.create_subscription(String, "gid_test", lambda m, info: got.append((m, info)), 10)
        mark(sub)
        publisher = a.create_publisher(String, "gid_test", 10)
        executor = GidExecutor(context=context)
        executor.add_node(a)
        executor.add_node(b)
        deadline = time.monotonic() + 20.0
        while not got and time.monotonic() < deadline:
            publisher.publish(String(data="x" * 1000))  # more than the taker's first buffer
            executor.spin_once(timeout_sec=0.1)
        assert got, "no message"
        msg, info = got[0]
        (endpoint,) = b.get_publishers_info_by_topic("/gid_test")
        assert msg.data == "x" * 1000 and endpoint.node_name == "gid_pub"
        assert info[PUBLISHER_GID] == bytes(endpoint.endpoint_gid)
        executor.shutdown()
    finally:
        rclpy.try_shutdown(context=context)


def test_rclpy_still_has_the_take_the_gid_executor_overrides():
    from rclpy.executors import SingleThreadedExecutor

    assert callable(getattr(SingleThreadedExecutor, "_take_subscription", None))


# --------------------------------------------------------------------------- a second graph
def test_a_second_graph_with_the_same_node_names_is_refused_before_it_starts(
    tmp_path, domain_id, probe
):
    """Two graphs with the same node names in one domain cannot be told apart by name: the
    second los_graph finds the domain's lock of the first on this host and starts none of
    its nodes (one line, exit status not 0); the first run is undisturbed (equal to the
    offline simulator). (Nodes of these names started otherwise are looked for in the graph:
    test_launcher_phases.)"""
    from rosgraph_msgs.msg import Clock

    seen = {"t": -1.0}
    probe.node.create_subscription(
        Clock, "/clock", lambda m: seen.__setitem__("t", m.clock.sec + 1e-9 * m.clock.nanosec), 10
    )
    first = subprocess.Popen(
        graph_command(tmp_path / "first", "6.4", "--rate", "2", "--no-record"),
        env=ros_env(domain_id),
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        cwd=tmp_path,
    )
    try:
        probe.wait_for(lambda: seen["t"] >= 1.0, 120.0, "the first graph's clock")
        second = subprocess.run(
            graph_command(tmp_path / "second", "6.4", "--rate", "max", "--no-record"),
            env=ros_env(domain_id),
            capture_output=True,
            text=True,
            cwd=tmp_path,
            timeout=120,
        )
    finally:
        out, err = finish(first, 300)
    print(second.stderr)
    assert second.returncode != 0
    # The first launcher holds the domain's lock on this host: refused at once, whatever the
    # load (discovery need not have shown the first graph's nodes yet).
    assert re.search(r"another los_graph runs in ROS_DOMAIN_ID=\d+ on this host", second.stderr)
    assert not (tmp_path / "second" / "observer.log").exists()  # no process was started
    assert first.returncode == 0, err
    assert_equals_offline(read_result(tmp_path / "first", out + err), scenarios.load("6.4"))
