"""Faults and bad input (issue 6), each injected into real node processes: the observer fed by
a probe acting as the sim clock and the two sensors of scenario 6.4, the robot fed commands
by the probe, and the whole graph with a lossy, jittery link.

The probe's detections are noise-free range-bearing of the offline simulator's true states,
so every fused estimate must stay close to the truth unless a fault is let through.
"""

import json
import math
import subprocess
import time

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import TwistStamped
from nav_msgs.msg import Odometry
from rclpy.qos import QoSProfile
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import PointCloud2
from support import (
    REDUNDANT_SCENARIO,
    find_executable,
    ros_env,
)

from los_interfaces_py import params
from los_interfaces_py import scenario as scenarios
from los_interfaces_py.conversions import (
    NS_PER_S,
    Detection,
    clock_message,
    command_from_twist,
    command_twist,
    detections_cloud,
    state_from_odometry,
)
from los_interfaces_py.measurement import range_bearing
from los_interfaces_py.scenario import RECOMMENDED_INNOVATION_GATE
from los_observer.simulation.offline import simulate
from los_target_sim.core.corruption import CorruptionSpec

SCENARIO = scenarios.load("6.4")
TS_NS = int(round(SCENARIO.sample_time * NS_PER_S))


def spin_until(probe, condition, timeout: float) -> bool:
    """Spin the probe until condition() or the timeout; returns condition()."""
    deadline = time.monotonic() + timeout
    while not condition() and time.monotonic() < deadline:
        probe.executor.spin_once(timeout_sec=0.02)
    return condition()


class LastStamp:
    """Remembers the last /clock value a rig published (for the 1 ms nudges of its waits)."""

    value = 0


def wait_with_clock(probe, clock, stamp_ns, condition, what, timeout=10.0):
    """Publish /clock = stamp_ns and wait for condition, re-publishing every 0.2 s: rclpy's
    /clock subscription is best effort, so a single message can be lost."""
    deadline = time.monotonic() + timeout
    LastStamp.value = (
        max(LastStamp.value, stamp_ns)
        if stamp_ns // TS_NS == LastStamp.value // TS_NS
        else stamp_ns
    )
    stamp_ns = LastStamp.value
    while not condition():
        if time.monotonic() > deadline:
            pytest.fail(f"timed out after {timeout} s waiting for {what}")
        clock.publish(clock_message(stamp_ns))
        resend = time.monotonic() + 0.2
        while not condition() and time.monotonic() < resend:
            probe.executor.spin_once(timeout_sec=0.02)


class ObserverRig:
    """An observer process; the probe publishes /clock and both sensors' detections."""

    def __init__(self, start_node, probe, tmp_path, **overrides):
        node_params = params.observer_parameters(SCENARIO, time_origin=0.0)
        node_params.update(overrides)
        params_file = tmp_path / "observer.yaml"
        params_file.write_text(params.parameters_yaml({"observer": node_params}))
        self.process = start_node(
            "observer",
            [
                "--params-file",
                str(params_file),
                "-p",
                "use_sim_time:=true",
                "-p",
                "diagnostics_period:=0.01",
            ],
        )
        self.probe = probe
        self.nudge_ns = 10_000_000
        self.history = simulate(SCENARIO, with_centralised=False).history
        qos = QoSProfile(depth=100)
        self.fused: dict[int, tuple[np.ndarray, np.ndarray]] = {}
        self.commands: dict[int, float] = {}
        self.diagnostics: list[dict[str, str]] = []
        fused = probe.node.create_subscription(Odometry, "observer/target", self._on_fused, qos)
        commands = probe.node.create_subscription(
            TwistStamped,
            "observer/cmd",
            lambda m: self.commands.__setitem__(*command_from_twist(m, SCENARIO.robot.speed)[:2]),
            qos,
        )
        diagnostics = probe.node.create_subscription(
            DiagnosticArray, "/diagnostics", self._on_diagnostics, qos
        )
        self.clock = probe.node.create_publisher(Clock, "/clock", 10)
        self.clouds = [
            probe.node.create_publisher(PointCloud2, f"{s.name}/detections", qos)
            for s in SCENARIO.sensors
        ]
        probe.wait_for(
            lambda: (
                all(p.get_subscription_count() >= 1 for p in self.clouds)
                and self.clock.get_subscription_count() >= 1
                and all(sub.get_publisher_count() >= 1 for sub in (fused, commands, diagnostics))
            ),
            20,
            "the observer's subscriptions and publishers",
        )

    def _on_fused(self, msg):
        stamp, state, covariance = state_from_odometry(msg)
        self.fused[stamp] = (state, covariance)

    def _on_diagnostics(self, msg):
        for status in msg.status:
            if status.name.lstrip("/") == "observer":
                self.diagnostics.append(
                    {"message": status.message, **{kv.key: kv.value for kv in status.values}}
                )

    def detections(self, k, sensor, target_offset=(0.0, 0.0)):
        spec = SCENARIO.sensors[sensor]
        target = range_bearing(self.history.target_true[k, [0, 2]], spec.position) + np.asarray(
            target_offset
        )
        robot = range_bearing(self.history.robot_true[k, [0, 2]], spec.position)
        return [Detection(0, *target), Detection(1, *robot)]

    def send(self, k, sensors=(0, 1), clock_k=None, overrides=None):
        """Tick /clock to t_k and publish the sensors' detections of step k."""
        stamp = (k if clock_k is None else clock_k) * TS_NS
        # Remembered, so that a later nudge never takes the clock back (the observer would reset).
        LastStamp.value = (
            max(LastStamp.value, stamp) if stamp // TS_NS == LastStamp.value // TS_NS else stamp
        )
        self.clock.publish(clock_message(LastStamp.value))
        for i in sensors:
            dets = (overrides or {}).get(i) or self.detections(k, i)
            self.clouds[i].publish(detections_cloud(k * TS_NS, SCENARIO.sensors[i].position, dets))

    def run(self, steps, sensors=(0, 1)):
        for k in steps:
            self.send(k, sensors)
            # The very first messages can be lost while discovery completes on the observer's
            # side: resend the first step until it is answered (a resend is a counted duplicate).
            for _ in range(5):
                if self.fused or spin_until(self.probe, lambda: bool(self.fused), 1.0):
                    break
                self.send(k, sensors)
            wait_with_clock(
                self.probe,
                self.clock,
                k * TS_NS,
                lambda k=k: k * TS_NS in self.fused,
                f"the fused estimate of step {k}",
            )

    def clock_until(self, condition, first_tick, what, ticks=4):
        """Advance /clock one sample at a time from ``first_tick`` until condition() holds (a
        sample missing a sensor is fused fusion_timeout after its first detection arrived)."""
        for tick in range(first_tick, first_tick + ticks):
            deadline = time.monotonic() + 1.5
            while not condition() and time.monotonic() < deadline:
                self.clock.publish(clock_message(tick * TS_NS))
                resend = time.monotonic() + 0.2
                while not condition() and time.monotonic() < resend:
                    self.probe.executor.spin_once(timeout_sec=0.02)
            if condition():
                return
        pytest.fail(f"{what}: not reached after {ticks} clock ticks")

    def error(self, k):
        state = self.fused[k * TS_NS][0]
        return math.hypot(
            state[0] - self.history.target_true[k, 0], state[2] - self.history.target_true[k, 2]
        )

    def wait_diagnostics(self, condition, what):
        return nudge_diagnostics(self, condition, what)


def nudge_diagnostics(rig, condition, what, timeout=15.0):
    """Wait for a diagnostics report that satisfies condition, advancing /clock in small steps
    (``rig.nudge_ns``, crossing no sample) so that the node, which reports that often, reports
    again."""
    deadline = time.monotonic() + timeout
    base, step = LastStamp.value, 0
    rig.diagnostics.clear()
    while not (rig.diagnostics and condition(rig.diagnostics[-1])):
        if time.monotonic() > deadline:
            pytest.fail(
                f"timed out after {timeout} s waiting for {what} (last: {rig.diagnostics[-1:]})"
            )
        step += 1
        LastStamp.value = base + step * rig.nudge_ns  # never go back: sim-time timers would stall
        rig.clock.publish(clock_message(LastStamp.value))
        resend = time.monotonic() + 0.1
        while (
            not (rig.diagnostics and condition(rig.diagnostics[-1])) and time.monotonic() < resend
        ):
            rig.probe.executor.spin_once(timeout_sec=0.02)
    return rig.diagnostics[-1]


@pytest.fixture
def rig(start_node, probe, tmp_path):
    return ObserverRig(start_node, probe, tmp_path)


def test_detections_with_nan_inf_negative_range_or_bad_bearing_never_reach_a_filter(rig):
    rig.run(range(4))
    bad = [
        Detection(0, math.nan, 0.5),
        Detection(0, 10.0, math.inf),
        Detection(0, -3.0, 0.5),
        Detection(0, 10.0, 4.0),
        Detection(0, 1e160, 0.5),
    ]  # the last: finite, but it would poison the EKF
    good_robot = rig.detections(4, 0)[1]
    rig.send(4, overrides={0: bad + [good_robot]})
    rig.probe.wait_for(lambda: 4 * TS_NS in rig.fused, 10, "the fused estimate of step 4")
    assert rig.error(4) < 0.5 and np.all(np.isfinite(rig.fused[4 * TS_NS][1]))
    diag = rig.wait_diagnostics(
        lambda d: int(d.get("rejected_detections", 0)) >= 5, "the rejections counted"
    )
    assert diag["rejected: not finite"] == "2" and diag["rejected: negative range"] == "1"
    assert (
        diag["rejected: bearing outside (-pi, pi]"] == "1"
        and diag["rejected: range above max_range"] == "1"
    )
    assert diag["output_errors"] == "0" and diag["time_resets"] == "0"


def test_a_50_sigma_outlier_is_gated_counted_and_does_not_pull_the_estimate(
    start_node, probe, tmp_path
):
    rig = ObserverRig(start_node, probe, tmp_path, innovation_gate=RECOMMENDED_INNOVATION_GATE)
    rig.run(range(8))
    sigma = SCENARIO.sensors[1].sigma_range
    rig.send(8, overrides={1: rig.detections(8, 1, target_offset=(50 * sigma, 0.0))})
    rig.probe.wait_for(lambda: 8 * TS_NS in rig.fused, 10, "the fused estimate of step 8")
    rig.run(range(9, 11))
    assert max(rig.error(k) for k in (8, 9, 10)) < 0.5  # a 15 m outlier taken in would show
    rig.wait_diagnostics(lambda d: d.get("gated_measurements") == "1", "one gated measurement")


def test_late_duplicate_and_far_future_detections_follow_the_stated_rule(rig):
    rig.run(range(6))
    start = rig.wait_diagnostics(lambda d: d.get("samples_fused") == "6", "six samples fused")
    dropped_before = int(start["late_detections"]) + int(start["duplicate_detections"])
    for i in (0, 1):  # older than the last fused sample: rejected
        rig.clouds[i].publish(
            detections_cloud(3 * TS_NS, SCENARIO.sensors[i].position, rig.detections(3, i))
        )
    rig.clock.publish(clock_message(6 * TS_NS))
    rig.clouds[0].publish(
        detections_cloud(6 * TS_NS, SCENARIO.sensors[0].position, rig.detections(6, 0))
    )
    rig.clouds[0].publish(
        detections_cloud(6 * TS_NS, SCENARIO.sensors[0].position, rig.detections(6, 0))
    )
    rig.clouds[0].publish(
        detections_cloud(
            6 * TS_NS + 1000 * NS_PER_S, SCENARIO.sensors[0].position, rig.detections(6, 0)
        )
    )
    rig.send(6, sensors=(1,))
    # Step 6 fused before step 7 is sent: /clock is another topic (no order across topics),
    # and t_7 taken before sensor_2's detection of step 6 would time step 6 out without it
    # (that detection then counted late: one more than the three below).
    wait_with_clock(rig.probe, rig.clock, 6 * TS_NS, lambda: 6 * TS_NS in rig.fused, "step 6")
    rig.run(range(7, 9))
    assert max(rig.error(k) for k in range(6, 9)) < 0.5
    diag = rig.wait_diagnostics(
        lambda d: (
            d.get("future_detections") == "1"
            and int(d["late_detections"]) + int(d["duplicate_detections"]) >= dropped_before + 3
        ),
        "the far-future, late and duplicate counted",
    )
    # The duplicate is dropped as a duplicate if its sample is still pending, or as late if
    # sensor_2's detection (another topic, no order across topics) completed and released the
    # sample first.
    assert int(diag["late_detections"]) + int(diag["duplicate_detections"]) == dropped_before + 3


def test_one_sensor_silent_for_5_s_is_fused_around_and_named(rig):
    rig.run(range(4))
    for k in range(4, 14):  # sensor_2 silent for 10 samples = 5 s
        rig.send(k, sensors=(0,))
        rig.clock_until(
            lambda k=k: k * TS_NS in rig.fused,
            first_tick=k + 1,
            what=f"step {k} fused without sensor_2",
        )
    diag = rig.wait_diagnostics(
        lambda d: d.get("missing_sensors") == "sensor_2", "sensor_2 named as missing"
    )
    assert int(diag["fused_with_missing_sensor"]) >= 5 and "without sensor_2" in diag["message"]
    rig.run(range(14, 18))
    rig.wait_diagnostics(lambda d: d.get("missing_sensors") == "", "both sensors again")
    assert max(rig.error(k) for k in range(4, 18)) < 1.0


def test_all_sensors_silent_the_observer_coasts_withholds_commands_and_recovers(rig):
    rig.run(range(6))
    for k in range(6, 16):  # 5 s of clock and no detection at all
        wait_with_clock(
            rig.probe,
            rig.clock,
            k * TS_NS,
            lambda k=k: (k - 2) * TS_NS in rig.fused,
            f"the coasted estimate of step {k - 2}",
        )
    traces = [np.trace(rig.fused[k * TS_NS][1]) for k in range(5, 14)]
    assert all(b > a for a, b in zip(traces, traces[1:]))  # covariance grows without updates
    diag = rig.wait_diagnostics(lambda d: d.get("coasting") == "true", "coasting in diagnostics")
    assert "commands withheld" in diag["message"] or int(diag["commands_withheld"]) > 0
    sent_while_coasting = [
        s for s in rig.commands if 6 * TS_NS <= s - SCENARIO.delay.steps * TS_NS <= 13 * TS_NS
    ]
    assert 0 < len(sent_while_coasting) <= 3  # max_coast 1 s = 2 samples, then none
    rig.run(range(16, 20))
    rig.probe.wait_for(
        lambda: (19 + SCENARIO.delay.steps) * TS_NS in rig.commands, 10, "commands again"
    )
    rig.wait_diagnostics(lambda d: d.get("coasting") == "false", "coasting over")


def test_a_backward_time_jump_resets_the_observer(rig):
    rig.run(range(6))
    rig.fused.clear()
    rig.clock.publish(clock_message(0))  # the sim clock restarts (or a bag loops)
    # The reset happens when /clock jumps; detections of the new t = 0 that overtook the clock
    # message are late until then, so step 0 is sent until a new track answers it.
    for _ in range(20):
        rig.send(0)
        deadline = time.monotonic() + 0.5
        while 0 not in rig.fused and time.monotonic() < deadline:
            rig.probe.executor.spin_once(timeout_sec=0.05)
        if 0 in rig.fused:
            break
    rig.run(range(1, 3))
    assert rig.error(2) < 1.0
    rig.wait_diagnostics(lambda d: d.get("time_resets") == "1", "the reset in diagnostics")


class RobotRig:
    def __init__(self, start_node, probe, timeout=1.0):
        robot = params.robot_parameters(SCENARIO, time_origin=0.0)
        args = []
        for key, value in robot.items():
            args += ["-p", f"{key}:={value}"]
        self.process = start_node(
            "robot_sim",
            [
                *args,
                "-p",
                "use_sim_time:=true",
                "-p",
                f"command_timeout:={timeout}",
                "-p",
                "diagnostics_period:=0.001",
            ],
        )
        self.probe = probe
        self.nudge_ns = 1_000_000
        qos = QoSProfile(depth=100)
        self.truth: dict[int, np.ndarray] = {}
        self.diagnostics: list[dict[str, str]] = []
        truth = probe.node.create_subscription(
            Odometry,
            "robot/truth",
            lambda m: self.truth.__setitem__(*state_from_odometry(m)[:2]),
            qos,
        )
        diagnostics = probe.node.create_subscription(
            DiagnosticArray, "/diagnostics", self._on_diagnostics, qos
        )
        self.clock = probe.node.create_publisher(Clock, "/clock", 10)
        self.cmd = probe.node.create_publisher(TwistStamped, "robot/cmd", qos)
        # Both ways: the robot publishes each tick once, so the probe's readers must have matched
        # its writers before the first /clock (CI once lost the truth of the first ticks).
        probe.wait_for(
            lambda: (
                self.cmd.get_subscription_count() >= 1
                and self.clock.get_subscription_count() >= 1
                and truth.get_publisher_count() >= 1
                and diagnostics.get_publisher_count() >= 1
            ),
            20,
            "the robot's subscriptions and publishers",
        )

    def _on_diagnostics(self, msg):
        for status in msg.status:
            if status.name.lstrip("/") == "robot_sim":
                self.diagnostics.append(
                    {"message": status.message, **{kv.key: kv.value for kv in status.values}}
                )

    def tick(self, k):
        """Advance /clock to t_k; the robot reports x(k) stamped t_k."""
        wait_with_clock(
            self.probe,
            self.clock,
            k * TS_NS,
            lambda: k * TS_NS in self.truth,
            f"the robot's state at step {k}",
        )

    def wait_diagnostics(self, condition, what):
        return nudge_diagnostics(self, condition, what)


def test_the_robot_stops_without_valid_commands_and_resumes(start_node, probe):
    robot = RobotRig(start_node, probe, timeout=1.0)
    robot.tick(2)  # (ROS time 0 is "not started" for timers)
    robot.cmd.publish(command_twist(3 * TS_NS, 0.7, SCENARIO.robot.speed))  # received at t = 1 s
    robot.wait_diagnostics(lambda d: d.get("commands_received") == "1", "the command received")
    for k in range(3, 10):
        robot.tick(k)
    speed = {k: math.hypot(*robot.truth[k * TS_NS][[1, 3]]) for k in range(3, 10)}
    # moving from t_3; no command since t = 1 s: stopped after the first tick past 2 s (t_5)
    assert speed[4] == pytest.approx(SCENARIO.robot.speed) and speed[7] == 0.0 and speed[9] == 0.0
    assert np.allclose(robot.truth[9 * TS_NS][[0, 2]], robot.truth[7 * TS_NS][[0, 2]])
    robot.wait_diagnostics(
        lambda d: d.get("stopped") == "true" and d.get("command_timeouts") == "1",
        "stopped in diagnostics",
    )
    robot.cmd.publish(command_twist(10 * TS_NS, 0.7, SCENARIO.robot.speed))
    robot.wait_diagnostics(
        lambda d: d.get("commands_received") == "2", "the second command received"
    )
    for k in range(10, 12):  # applied at t_10; t_11 is within 1 s of its arrival
        robot.tick(k)
    assert math.hypot(*robot.truth[11 * TS_NS][[1, 3]]) == pytest.approx(SCENARIO.robot.speed)
    diag = robot.wait_diagnostics(lambda d: d.get("stopped") == "false", "moving again")
    assert diag["command_timeouts"] == "1"


def test_malformed_commands_are_rejected_and_counted(start_node, probe):
    robot = RobotRig(start_node, probe, timeout=0.0)
    robot.tick(24)  # t = 12 s
    now = 24 * TS_NS
    not_a_number = command_twist(now, 0.1, 8.0)
    not_a_number.twist.linear.x = math.nan
    robot.cmd.publish(not_a_number)
    old_contract = command_twist(now, 0.1, 8.0)  # the heading in the rate field: refused
    old_contract.twist.angular.z = 0.1
    robot.cmd.publish(old_contract)
    no_velocity = command_twist(now, 0.1, 8.0)  # a zero velocity has no heading
    no_velocity.twist.linear.x = no_velocity.twist.linear.y = 0.0
    robot.cmd.publish(no_velocity)
    for stamp, heading, speed in (
        (now, 0.1, 100.0),
        (now - 11 * NS_PER_S, 0.1, 8.0),
        (now + 100 * NS_PER_S, 0.1, 8.0),
    ):
        robot.cmd.publish(command_twist(stamp, heading, speed))
    robot.cmd.publish(command_twist(now + TS_NS, 0.2, 8.0))  # a good one
    robot.wait_diagnostics(
        lambda d: d.get("commands_received") == "7", "the seven commands received"
    )
    robot.tick(25)
    robot.tick(26)
    diag = robot.wait_diagnostics(
        lambda d: d.get("commands_rejected") == "6" and d.get("commands_applied") == "1",
        "six rejections and the good command applied",
    )
    kinds = ("non-finite", "unreadable", "over speed", "stale stamp", "future stamp")
    assert [diag[f"rejected: {kind}"] for kind in kinds] == ["1", "2", "1", "1", "1"]
    assert diag["commands_applied"] == "1"


@pytest.mark.serial  # a free-running graph (pytest.ini)
def test_the_graph_captures_through_a_lossy_jittery_link(tmp_path, domain_id):
    exe = find_executable("los_graph")
    run_dir = tmp_path / "run"
    out = subprocess.run(
        [
            exe,
            "6.4",
            "--rate",
            "4",
            "--free-running",
            "--drop",
            "0.2",
            "--jitter",
            "0.5",
            "--link-seed",
            "3",
            "--no-record",
            "--quiet",
            "--run-dir",
            str(run_dir),
        ],
        env=ros_env(domain_id),
        capture_output=True,
        text=True,
        timeout=240,
    )
    result = json.loads((run_dir / "result.json").read_text())
    print(out.stdout)
    assert out.returncode == 0 and result["captured"], out.stdout + out.stderr
    assert int(result["link"]["dropped"]) > 0
    # The jitter (+-0.5 s on 0.5 s) spread the applied delays over most of [0, 1] s.
    spread = float(result["link"]["applied_delay_max_ms"]) - float(
        result["link"]["applied_delay_min_ms"]
    )
    assert spread >= 500.0, result["link"]
    assert int(result["link"]["received"]) == int(result["link"]["released"]) + int(
        result["link"]["dropped"]
    ) + int(result["link"].get("pending", 0))


def run_graph(tmp_path, domain_id, *options: str) -> tuple[dict, str]:
    """los_graph 6.4 at x4 with fault options; (result.json, what it printed)."""
    run_dir = tmp_path / "run"
    out = subprocess.run(
        [
            find_executable("los_graph"),
            "6.4",
            "--rate",
            "4",
            "--free-running",
            "--no-record",
            "--quiet",
            "--run-dir",
            str(run_dir),
            *options,
        ],
        env=ros_env(domain_id),
        capture_output=True,
        text=True,
        timeout=240,
    )
    print(out.stdout)
    assert (run_dir / "result.json").exists(), out.stdout + out.stderr
    return json.loads((run_dir / "result.json").read_text()), out.stdout + out.stderr


@pytest.mark.serial  # a free-running graph (pytest.ini)
def test_the_graph_captures_with_one_sensor_silent_for_5_s(tmp_path, domain_id):
    """Case 1 on the whole graph: sensor_2 publishes nothing for 5 s of scenario time (10
    samples of 6.4); the observer fuses sensor_1 alone for them, says so, and the robot
    captures."""
    result, output = run_graph(tmp_path, domain_id, "--silence", "sensor_2:5:10")
    assert result["captured"], output
    silenced = int(result["sensors"]["sensor_2"]["silenced"])
    assert silenced == 10 and result["sensors"]["sensor_1"]["silenced"] == "0"
    # Every silenced sample was fused without sensor_2, and nothing was coasted.
    assert int(result["observer"]["fused_with_missing_sensor"]) >= silenced
    assert result["observer"]["coasted_samples"] == "0"
    assert result["faults"]["silence"] == [["sensor_2", 5.0, 10.0]]


@pytest.mark.serial  # a free-running graph (pytest.ini)
def test_the_observer_killed_with_sigkill_mid_run_restarts_and_the_robot_still_captures(
    tmp_path, domain_id
):
    """Case 10: at t = 15 s the launcher kills the observer with SIGKILL and starts a new one;
    it re-initialises from the detections and guides the robot to capture."""
    result, output = run_graph(tmp_path, domain_id, "--kill-observer-at", "15")
    assert result["captured"], output
    assert result["faults"]["observer_killed_at"] >= 15.0
    assert result["capture_time"] > result["faults"]["observer_killed_at"]
    # The counters are the new observer's: it fused and commanded after the restart.
    assert (
        int(result["observer"]["samples_fused"]) > 0
        and int(result["observer"]["commands_sent"]) > 0
    )
    assert result["observer"]["time_resets"] == "0"
    log = (tmp_path / "run" / "observer.log").read_text()
    assert log.count("killed with SIGKILL") == 1


def test_the_graph_leaves_a_corrupted_sensor_out_names_it_and_takes_it_back(tmp_path, domain_id):
    """Issue 11, item 4: sensor_2 of four (the redundant scenario, default estimator) publishes
    random plausible detections (ranges within 500 m, any bearing) for 20 s. The observer leaves
    it out of the fusion and says why, takes it back once consistent, and the run stays within
    10 % of the clean run's fused RMSE and 0.5 s of its capture (the offline simulator's clean
    run). In lockstep the graph equals the offline simulator's corrupted run exactly."""
    scenario = scenarios.load(REDUNDANT_SCENARIO)
    clean = simulate(scenario, with_centralised=False)
    offline = simulate(
        scenario,
        with_centralised=False,
        corruptions={"sensor_2": CorruptionSpec(((5.0, 25.0),), "random")},
    )
    run_dir = tmp_path / "run"
    out = subprocess.run(
        [
            find_executable("los_graph"),
            str(REDUNDANT_SCENARIO),
            "--rate",
            "max",
            "--no-record",
            "--quiet",
            "--run-dir",
            str(run_dir),
            "--corrupt",
            "sensor_2:5:25",
        ],
        env=ros_env(domain_id),
        capture_output=True,
        text=True,
        timeout=300,
    )
    print(out.stdout)
    result = json.loads((run_dir / "result.json").read_text())
    assert out.returncode == 0 and result["captured"], out.stdout + out.stderr
    assert result["faults"]["corrupt"] == [["sensor_2", 5.0, 25.0, "random"]]
    names = ("sensor_1", "sensor_2", "sensor_3", "sensor_4")
    assert [result["sensors"][s]["corrupted"] for s in names] == ["0", "40", "0", "0"]
    observer = result["observer"]
    assert int(observer["health_exclusions_sensor_2"]) >= 1
    assert int(observer["health_recoveries_sensor_2"]) >= 1
    assert "inconsistent" in observer["health_last_reason_sensor_2"]
    assert observer["health_sensor_2"] == "ok"  # back in by the end of the run
    assert [observer[f"health_exclusions_{s}"] for s in names if s != "sensor_2"] == ["0"] * 3
    assert "observer health sensor_2" in out.stdout
    log = (run_dir / "observer.log").read_text()
    assert "t = 5.000 s: sensor_2 left out of the target fusion" in log
    assert "t = 34.500 s: sensor_2 consistent again, back in the target fusion" in log
    fused, reference = result["target_rmse"]["fused"], clean.target_rmse["fused"]
    print(
        f"graph: fused RMSE {fused:.4f} m, capture {result['capture_time']:.2f} s; offline "
        f"corrupted {offline.target_rmse['fused']:.4f} m, {offline.capture_time:.2f} s; clean "
        f"{reference:.4f} m, {clean.capture_time:.2f} s"
    )
    assert result["robot"]["commands_late"] == "0"
    assert observer["fused_with_missing_sensor"] == "0" and observer["coasted_samples"] == "0"
    assert abs(result["capture_time"] - clean.capture_time) <= 0.5
    assert fused <= 1.10 * reference
    assert result["capture_time"] == pytest.approx(offline.capture_time, abs=1e-9)
    assert fused == pytest.approx(offline.target_rmse["fused"], abs=1e-9)
