"""sim_clock, target_sim and range_sensor as real processes, checked by an in-process probe.

Run with LOS_TEST_DOMAIN_BASE set to a free range of ROS domain ids (see conftest.py).
"""

from __future__ import annotations

import signal
import sys
import time

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray
from nav_msgs.msg import Odometry
from rclpy.qos import QoSProfile
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import PointCloud2
from std_srvs.srv import Trigger
from support import assert_parameter_error

from los_interfaces_py import params, scenario, topics
from los_interfaces_py.conversions import (
    ROBOT_ID,
    TARGET_ID,
    clock_message,
    detections_from_cloud,
    odometry,
    state_from_odometry,
    time_to_ns,
)
from los_interfaces_py.measurement import X, Y
from los_target_sim.core.motion import make_motion
from los_target_sim.core.sensor import RangeBearingSensor

MS = 1_000_000
TS_NS = 100 * MS  # the bundled scenarios' T_s = 0.1 s


def qos(spec: topics.QosSpec) -> QoSProfile:
    return QoSProfile(depth=spec.depth)  # reliable, volatile: the spec of every topic used here


class DiagnosticsLog(list):
    """The statuses received so far (a list of dicts), with the subscription that fills it."""

    subscription = None


def diagnostics_of(probe, node_name: str) -> DiagnosticsLog:
    """Every DiagnosticStatus named ``node_name`` that the probe receives, as a dict
    (+ 'stamp')."""
    seen = DiagnosticsLog()

    def on_message(msg: DiagnosticArray) -> None:
        for status in msg.status:
            if status.name.lstrip("/") == node_name:
                seen.append(
                    {
                        **{kv.key: kv.value for kv in status.values},
                        "stamp": time_to_ns(msg.header.stamp),
                    }
                )

    seen.subscription = probe.node.create_subscription(
        DiagnosticArray, topics.DIAGNOSTICS.name, on_message, qos(topics.DIAGNOSTICS_QOS)
    )
    return seen


def republish_until(probe, publish, condition, timeout: float, what: str) -> None:
    """Publish an idempotent message every 0.1 s until ``condition()``: right after discovery a
    reader that has not yet matched the writer drops what it is sent (the writer may already
    count it as matched), so the first message of a test is repeated until its effect shows."""
    deadline = time.monotonic() + timeout
    next_publish = 0.0
    while not condition():
        now = time.monotonic()
        if now > deadline:
            pytest.fail(f"timed out after {timeout} s waiting for {what}")
        if now >= next_publish:
            publish()
            next_publish = now + 0.1
        probe.executor.spin_once(timeout_sec=0.02)


@pytest.fixture
def start_node(start_node, request):
    """conftest's start_node; when the test fails, what each node wrote goes to the terminal."""
    started = []

    def start(*args, **kwargs):
        started.append(start_node(*args, **kwargs))
        return started[-1]

    failed_before = request.session.testsfailed
    yield start
    if request.session.testsfailed > failed_before:
        for node in started:
            code, out, err = node.stop()
            sys.__stderr__.write(
                f"\n--- {' '.join(node.cmd)}: exit {code}\n{out[-3000:]}{err[-5000:]}\n"
            )


def assert_clean_exit(node) -> None:
    """SIGINT ends the node with status 0 and no traceback, not even a finalizer's "Exception
    ignored in" (run_node stops on a flag: no KeyboardInterrupt lands mid-statement)."""
    code, _, err = node.stop()
    assert code == 0 and "Traceback" not in err and "Exception ignored" not in err, err[-3000:]


# --------------------------------------------------------------------------- (a) sim_clock
@pytest.mark.serial  # sim_clock paced on wall time (pytest.ini)
def test_sim_clock_runs_ten_times_faster_than_wall_time_monotonically(start_node, probe):
    node = start_node("sim_clock", ["-p", "rate_factor:=10.0", "-p", "step:=0.02"])
    diagnostics = diagnostics_of(probe, "sim_clock")
    received: list[tuple[float, int]] = []
    probe.node.create_subscription(
        Clock,
        topics.CLOCK.name,
        lambda m: received.append((time.monotonic(), time_to_ns(m.clock))),
        qos(topics.CLOCK_QOS),
    )
    probe.wait_for(lambda: received, 10.0, "the first /clock message")
    probe.wait_for(
        lambda: received[-1][0] - received[0][0] >= 2.0, 10.0, "2 wall seconds of /clock"
    )
    (wall0, sim0), (wall1, sim1) = received[0], received[-1]
    factor = (sim1 - sim0) / 1e9 / (wall1 - wall0)
    sims = [s for _, s in received]
    steps = np.diff(sims) // (20 * MS)
    print(
        f"\nsim_clock rate_factor 10, step 0.02: measured factor {factor:.3f} over "
        f"{wall1 - wall0:.2f} wall s, {len(sims)} messages, {int(np.sum(steps > 1))} advanced "
        f"more than one step (max {int(steps.max())})"
    )
    assert 5.0 < factor < 15.0
    assert all(b > a for a, b in zip(sims, sims[1:])), "/clock went backwards or repeated"
    assert all(s % (20 * MS) == 0 for s in sims), "a /clock time off the step grid"
    probe.wait_for(
        lambda: any(float(d["sim_time"]) >= 10.0 for d in diagnostics),
        5.0,
        "sim_clock diagnostics",
    )
    reported = float(
        next(d for d in diagnostics if float(d["sim_time"]) >= 10.0)["achieved_rate_factor"]
    )
    print(f"sim_clock diagnostics: achieved_rate_factor {reported}")
    assert 5.0 < reported < 15.0
    assert diagnostics[-1]["coalesced_steps"] == "0" and diagnostics[-1]["catch_up"] == "false"
    assert_clean_exit(node)


@pytest.mark.serial  # sim_clock paced on wall time (pytest.ini)
@pytest.mark.parametrize("catch_up", [False, True])
def test_sim_clock_after_a_stall_slips_one_step_or_catches_up(start_node, probe, catch_up):
    """The process stopped for 0.5 s of wall time (SIGSTOP; 5 s of sim time at x10, 50 steps):
    by default the next message is one step on and the 50 steps are counted as slipped; with
    catch_up the time jumps to where the schedule is and the steps are counted as coalesced."""
    node = start_node(
        "sim_clock", ["-p", "rate_factor:=10.0", "-p", "step:=0.1", "-p", f"catch_up:={catch_up}"]
    )
    diagnostics = diagnostics_of(probe, "sim_clock")
    received: list[tuple[float, int]] = []
    probe.node.create_subscription(
        Clock,
        topics.CLOCK.name,
        lambda m: received.append((time.monotonic(), time_to_ns(m.clock))),
        qos(topics.CLOCK_QOS),
    )
    probe.wait_for(lambda: len(received) >= 5 and received[-1][1] > 0, 10.0, "/clock advancing")
    node.proc.send_signal(signal.SIGSTOP)
    stopped = time.monotonic()
    try:
        probe.wait_for(
            lambda: time.monotonic() - stopped >= 0.5, 5.0, "0.5 s with sim_clock stopped"
        )
        before = received[-1][1]
    finally:
        node.proc.send_signal(signal.SIGCONT)
    probe.wait_for(lambda: received[-1][1] > before, 5.0, "/clock after the stop")
    after = next(s for _, s in received if s > before)
    jump = (after - before) // (100 * MS)
    if catch_up:  # the jump wherever it lands: a loaded probe may read `before` too early
        stamps = [s for _, s in received]
        jump = max((b - a) // (100 * MS) for a, b in zip(stamps, stamps[1:]))
    probe.wait_for(
        lambda: (
            diagnostics
            and int(diagnostics[-1]["slipped_steps" if not catch_up else "coalesced_steps"]) >= 30
        ),
        5.0,
        "the stall in sim_clock's diagnostics",
    )
    last = diagnostics[-1]
    print(
        f"\ncatch_up {catch_up}: after a 0.5 s stop /clock advanced {jump} step(s); slipped "
        f"{last['slipped_steps']}, coalesced {last['coalesced_steps']}, achieved "
        f"x{last['achieved_rate_factor']}"
    )
    if catch_up:
        assert jump >= 30 and last["slipped_steps"] == "0"
    else:
        assert jump == 1 and last["coalesced_steps"] == "0"
    assert_clean_exit(node)


@pytest.mark.serial  # sim_clock paced on wall time (pytest.ini)
def test_sim_clock_waits_for_subscribers_then_starts(start_node, probe):
    node = start_node(
        "sim_clock",
        [
            "-p",
            "rate_factor:=10.0",
            "-p",
            "step:=0.01",
            "-p",
            "start_time:=5.0",
            "-p",
            "wait_for_subscribers:=2",
        ],
    )
    first: list[tuple[float, int]] = []
    probe.node.create_subscription(
        Clock,
        topics.CLOCK.name,
        lambda m: first.append((time.monotonic(), time_to_ns(m.clock))),
        qos(topics.CLOCK_QOS),
    )
    probe.wait_for(lambda: first, 10.0, "the first /clock message")
    # One subscriber: for a full wall second (10 s of sim time if it were running) the time stays
    # put.
    probe.wait_for(lambda: first[-1][0] - first[0][0] >= 1.0, 10.0, "1 wall second of held /clock")
    assert {s for _, s in first} == {5_000 * MS}
    held = len(first)
    second_subscribed = time.monotonic()
    probe.node.create_subscription(Clock, topics.CLOCK.name, lambda m: None, qos(topics.CLOCK_QOS))
    probe.wait_for(
        lambda: first[-1][1] > 5_000 * MS, 10.0, "/clock to advance after the second subscriber"
    )
    started = next(w for w, s in first if s > 5_000 * MS)
    print(
        f"\nsim_clock held 5.0 s for {held} messages; "
        f"advanced {started - second_subscribed:.3f} s after the second subscription"
    )
    assert started > second_subscribed
    assert_clean_exit(node)


@pytest.mark.serial  # sim_clock paced on wall time (pytest.ini)
def test_sim_clock_waits_for_its_start_service(start_node, probe):
    """With wait_for_start the time stays at start_time, whatever subscribes to /clock, until
    ~/start is called (what los_graph does once every data path is matched)."""
    node = start_node(
        "sim_clock", ["-p", "rate_factor:=10.0", "-p", "step:=0.01", "-p", "wait_for_start:=true"]
    )
    received: list[tuple[float, int]] = []
    probe.node.create_subscription(
        Clock,
        topics.CLOCK.name,
        lambda m: received.append((time.monotonic(), time_to_ns(m.clock))),
        qos(topics.CLOCK_QOS),
    )
    probe.wait_for(
        lambda: received and received[-1][0] - received[0][0] >= 1.0,
        10.0,
        "1 wall second of /clock",
    )
    assert {s for _, s in received} == {0}, "the clock ran before ~/start"
    client = probe.node.create_client(Trigger, "/sim_clock/start")
    probe.wait_for(client.service_is_ready, 10.0, "the ~/start service")
    future = client.call_async(Trigger.Request())
    probe.wait_for(future.done, 10.0, "the ~/start answer")
    assert future.result().success
    probe.wait_for(lambda: received[-1][1] > 0, 10.0, "/clock to advance after ~/start")
    assert_clean_exit(node)


@pytest.mark.serial  # sim_clock paced on wall time (pytest.ini)
def test_sim_clock_holds_at_end_time(start_node, probe):
    node = start_node(
        "sim_clock",
        [
            "-p",
            "rate_factor:=10.0",
            "-p",
            "step:=0.01",
            "-p",
            "start_time:=0.2",
            "-p",
            "end_time:=0.5",
            "-p",
            "wait_for_subscribers:=1",
        ],
    )
    received: list[int] = []
    probe.node.create_subscription(
        Clock,
        topics.CLOCK.name,
        lambda m: received.append(time_to_ns(m.clock)),
        qos(topics.CLOCK_QOS),
    )
    probe.wait_for(lambda: received.count(500 * MS) >= 2, 10.0, "end_time published twice (held)")
    assert min(received) >= 200 * MS and max(received) == 500 * MS
    assert received == sorted(received)
    assert_clean_exit(node)


# --------------------------------------------------------------------------- (b) target_sim
def test_target_sim_reports_its_matched_endpoints_while_the_clock_is_held(
    start_node, probe, tmp_path
):
    """Before the clock advances, every 0.2 s a "<node>: matching" status gives each data
    endpoint's own matched count (what a launcher waits for); it stops once time runs."""
    params_file = tmp_path / "params.yaml"
    params_file.write_text(
        params.parameters_yaml({"target_sim": params.target_parameters(scenario.load("6.4"))})
    )
    start_node("target_sim", ["--params-file", str(params_file), "-p", "use_sim_time:=true"])
    reports = diagnostics_of(probe, "target_sim: matching")
    probe.wait_for(
        lambda: reports and reports[-1].get("pub /target/truth") == "0",
        10.0,
        "a match report with no reader of /target/truth",
    )
    assert set(reports[-1]) == {"pub /target/truth", "stamp"}  # /clock and /diagnostics left out
    truths: list[Odometry] = []
    probe.node.create_subscription(
        Odometry, topics.TARGET_TRUTH.name, truths.append, qos(topics.DATA_QOS)
    )
    probe.wait_for(
        lambda: reports[-1].get("pub /target/truth") == "1", 10.0, "the probe's reader matched"
    )
    clock_pub = probe.node.create_publisher(Clock, topics.CLOCK.name, qos(topics.CLOCK_QOS))
    republish_until(
        probe,
        lambda: clock_pub.publish(clock_message(1_000 * MS)),
        lambda: truths,
        10.0,
        "the first truth once the clock runs",
    )
    stopped_at = len(reports)
    waited_from = time.monotonic()
    probe.wait_for(lambda: time.monotonic() - waited_from >= 1.0, 5.0, "five report periods")
    assert len(reports) <= stopped_at + 1, "match reports went on after the clock started"


@pytest.mark.parametrize("name, origin", [("6.2a", 0.0), ("6.1cw", 0.3)])
def test_target_truth_on_the_sample_grid_equals_the_motion_model(
    start_node, probe, tmp_path, name, origin
):
    scn = scenario.load(name)
    values = params.target_parameters(scn, time_origin=origin)
    params_file = tmp_path / "params.yaml"
    params_file.write_text(params.parameters_yaml({"target_sim": values}))
    node = start_node(
        "target_sim", ["--params-file", str(params_file), "-p", "use_sim_time:=true"]
    )

    truths: list[Odometry] = []
    clock_pub = probe.node.create_publisher(Clock, topics.CLOCK.name, qos(topics.CLOCK_QOS))
    sub = probe.node.create_subscription(
        Odometry, topics.TARGET_TRUTH.name, truths.append, qos(topics.DATA_QOS)
    )
    diagnostics = diagnostics_of(probe, "target_sim")
    probe.wait_for(
        lambda: clock_pub.get_subscription_count() >= 1 and sub.get_publisher_count() >= 1,
        10.0,
        "target_sim to connect",
    )
    first = int(round(origin / 0.1))

    def publish_clock_and_wait(now_ns: int) -> None:
        expected = max(now_ns // TS_NS - first + 1, 0)
        if (
            expected and not truths
        ):  # the first truth: repeat the (idempotent) clock until it comes
            republish_until(
                probe,
                lambda: clock_pub.publish(clock_message(now_ns)),
                lambda: truths,
                10.0,
                "the first truth",
            )
        clock_pub.publish(clock_message(now_ns))
        probe.wait_for(lambda: len(truths) >= expected, 5.0, f"the truths up to {now_ns / 1e9} s")
        assert time_to_ns(truths[-1].header.stamp) <= now_ns if truths else True, (
            "a truth ahead of the clock"
        )

    for now in range(50 * MS, 550 * MS, 50 * MS):  # 0.05 s steps: two timer periods per sample
        publish_clock_and_wait(now)
    publish_clock_and_wait(2_000 * MS)  # a jump of 15 samples: none may be skipped
    publish_clock_and_wait(2_050 * MS)

    stamps = [time_to_ns(m.header.stamp) for m in truths]
    assert stamps == [k * TS_NS for k in range(first, 21)]
    motion = make_motion(scn.target.motion)
    for k, msg in zip(range(first, 21), truths):
        _, state, covariance = state_from_odometry(msg)
        expected = motion.state((k - first) * scn.sample_time).as_state_vector()
        np.testing.assert_array_equal(
            state, expected
        )  # bit for bit: same model, same t as offline
        assert msg.header.frame_id == "map" and msg.child_frame_id == "target"
        assert not covariance.any()
    probe.wait_for(
        lambda: any(d["last_stamp"] != "none" for d in diagnostics), 5.0, "target_sim diagnostics"
    )
    for d in diagnostics:
        assert d["skipped"] == "0" and d["model_errors"] == "0"
        if d["last_stamp"] != "none":
            assert (
                int(round(float(d["last_stamp"]) * 1e9)) <= d["stamp"]
            )  # never ahead of its clock
    print(
        f"\ntarget_sim {name} (origin {origin} s): {len(truths)} truths at k*T_s, equal to the "
        f"motion model"
    )
    assert_clean_exit(node)


# --------------------------------------------------------------------------- (c) range_sensor
ORIGIN_K = 10  # the sensor tests put scenario time 0 at ROS time 1.0 s = grid index 10


def sensor_setup(
    tmp_path, names_rates: dict[str, float], **extra
) -> tuple[scenario.Scenario, str, dict]:
    scn = scenario.load("6.3a")
    node_params = {}
    for i, name in enumerate(names_rates):
        values = params.sensor_parameters(scn, i, time_origin=ORIGIN_K * scn.sample_time)
        values[name]["rate"] = names_rates[name]  # the sensor's own subtree
        values.update(**extra)
        node_params[name] = values
    path = tmp_path / "sensors.yaml"
    path.write_text(params.parameters_yaml(node_params))
    return scn, str(path), node_params


def truth_states(scn: scenario.Scenario, k: int) -> tuple[np.ndarray, np.ndarray]:
    """States at grid index k: the target from the scenario's motion model, the robot on a
    straight line (any states would do)."""
    t = (k - ORIGIN_K) * scn.sample_time
    target = make_motion(scn.target.motion).state(t).as_state_vector()
    robot = np.array([1.5 * t, 1.5, 0.5 * t, 0.5])
    return target, robot


class Feeder:
    """The probe's publishers of /clock, target/truth and robot/truth."""

    def __init__(self, probe, scn: scenario.Scenario):
        self.probe, self.scn = probe, scn
        self.clock = probe.node.create_publisher(Clock, topics.CLOCK.name, qos(topics.CLOCK_QOS))
        self.target = probe.node.create_publisher(
            Odometry, topics.TARGET_TRUTH.name, qos(topics.DATA_QOS)
        )
        self.robot = probe.node.create_publisher(
            Odometry, topics.ROBOT_TRUTH.name, qos(topics.DATA_QOS)
        )

    def connected(self, n: int) -> bool:
        return min(p.get_subscription_count() for p in (self.clock, self.target, self.robot)) >= n

    def truth(
        self, k: int, which: str, stamp_ns: int | None = None, frame: str = "map"
    ) -> Odometry:
        target, robot = truth_states(self.scn, k)
        msg = odometry(
            target if which == "target" else robot,
            None,
            k * TS_NS if stamp_ns is None else stamp_ns,
            which,
        )
        msg.header.frame_id = frame
        return msg

    def pair(self, k: int, robot_first: bool = False) -> None:
        msgs = [(self.target, self.truth(k, "target")), (self.robot, self.truth(k, "robot"))]
        for pub, msg in msgs[::-1] if robot_first else msgs:
            pub.publish(msg)

    def connect(
        self, diagnostics: list[DiagnosticsLog], detections: list[list], timeout: float = 10.0
    ) -> None:
        """The clock at the origin until every sensor's diagnostics come, then the pair of the
        origin until every sensor reports it (copies are rejected as duplicate or late).

        A sensor publishes its diagnostics once per second of ROS time, so with the clock held at
        the origin it publishes them once: the probe's diagnostics readers must have matched every
        sensor before that first clock goes out (CI once lost that single message)."""
        origin = ORIGIN_K * TS_NS
        self.probe.wait_for(
            lambda: all(
                d.subscription.get_publisher_count() >= len(diagnostics) for d in diagnostics
            ),
            timeout,
            "the sensors' diagnostics publishers",
        )
        republish_until(
            self.probe,
            lambda: self.clock.publish(clock_message(origin)),
            lambda: all(any(d["stamp"] >= origin for d in ds) for ds in diagnostics),
            timeout,
            "the sensors' diagnostics at the origin",
        )
        republish_until(
            self.probe,
            lambda: self.pair(ORIGIN_K),
            lambda: all(detections),
            timeout,
            "the sensors' first detections",
        )


def detections_collector(probe, name: str) -> tuple[list[PointCloud2], object]:
    received: list[PointCloud2] = []
    sub = probe.node.create_subscription(
        PointCloud2, f"/{name}/detections", received.append, qos(topics.DATA_QOS)
    )
    return received, sub


def reference_sensor(name: str, p: dict, period: int) -> RangeBearingSensor:
    """The draws of the range_sensor node ``name`` given parameters ``p`` (its subtree p[name])."""
    s = p[name]
    return RangeBearingSensor(
        name, s["position"], s["sigma_range"], s["sigma_bearing"], period, s["seed"]
    )


def test_sensors_report_the_seeded_draws_target_then_robot(start_node, probe, tmp_path):
    scn, params_file, node_params = sensor_setup(tmp_path, {"sensor_1": 10.0, "sensor_2": 5.0})
    nodes = [
        start_node(
            "range_sensor",
            ["-r", f"__node:={name}", "--params-file", params_file, "-p", "use_sim_time:=true"],
        )
        for name in node_params
    ]
    feed = Feeder(probe, scn)
    got = {name: detections_collector(probe, name)[0] for name in node_params}
    diagnostics = [diagnostics_of(probe, name) for name in node_params]
    probe.wait_for(lambda: feed.connected(2), 10.0, "both sensors to connect")
    feed.connect(diagnostics, list(got.values()))
    last = ORIGIN_K + 12
    for k in range(ORIGIN_K + 1, last):
        feed.clock.publish(clock_message(k * TS_NS))
        feed.pair(k, robot_first=k % 2 == 1)  # either topic may come first
        # In lockstep, as in the graph: the clock never runs robot_wait ahead of a pair.
        probe.wait_for(
            lambda n=k - ORIGIN_K: len(got["sensor_1"]) > n,
            5.0,
            f"sensor_1's detection of index {k}",
        )
    probe.wait_for(lambda: len(got["sensor_2"]) >= 6, 5.0, "sensor_2's detections")

    for name, period in (("sensor_1", 1), ("sensor_2", 2)):
        reference = reference_sensor(name, node_params[name], period)
        due = [k for k in range(ORIGIN_K, last) if reference.reports_at(k - ORIGIN_K)]
        received = got[name]
        assert len(received) == len(due) == 12 // period
        for k, msg in zip(due, received):
            stamp, sensor_position, detections = detections_from_cloud(msg)
            assert stamp == k * TS_NS
            np.testing.assert_array_equal(sensor_position, node_params[name][name]["position"])
            assert [d.object_id for d in detections] == [TARGET_ID, ROBOT_ID]
            target, robot = truth_states(scn, k)
            for detection, position in zip(detections, (target[[X, Y]], robot[[X, Y]])):
                np.testing.assert_array_equal(
                    [detection.range, detection.bearing], reference.measure(position)
                )
        print(
            f"\n{name}: {len(received)} detections (every {period} sample), equal to the seeded "
            f"draws"
        )
    for node in nodes:
        assert_clean_exit(node)


def test_sensor_reports_target_alone_and_counts_rejected_truths(start_node, probe, tmp_path):
    scn, params_file, node_params = sensor_setup(tmp_path, {"sensor_1": 10.0}, robot_wait=0.2)
    node = start_node(
        "range_sensor",
        ["-r", "__node:=sensor_1", "--params-file", params_file, "-p", "use_sim_time:=true"],
    )
    feed = Feeder(probe, scn)
    received, _ = detections_collector(probe, "sensor_1")
    diagnostics = diagnostics_of(probe, "sensor_1")
    probe.wait_for(lambda: feed.connected(1), 10.0, "sensor_1 to connect")
    feed.connect([diagnostics], [received])  # index 10 reported

    k = ORIGIN_K
    feed.clock.publish(clock_message((k + 1) * TS_NS))
    feed.target.publish(feed.truth(k + 1, "target"))  # its robot truth does not come in time
    junk = feed.truth(k + 2, "target")
    junk.pose.pose.position.x = float("nan")
    feed.target.publish(junk)  # malformed
    feed.robot.publish(feed.truth(k + 2, "robot", frame="odom"))  # wrong frame
    feed.robot.publish(
        feed.truth(k + 2, "robot", stamp_ns=(k + 2) * TS_NS + 5 * MS)
    )  # off the grid
    feed.target.publish(
        feed.truth(k + 2, "target", stamp_ns=1000 * TS_NS)
    )  # 100 s: far ahead of the clock
    feed.clock.publish(clock_message((k + 2) * TS_NS))
    feed.pair(k + 2)  # complete, but waits behind index 11
    feed.clock.publish(clock_message((k + 3) * TS_NS))
    feed.pair(k + 3)  # the truths are robot_wait past index 11 now: its target alone
    probe.wait_for(
        lambda: len(received) >= 4, 5.0, "the target-only detection and the pairs behind it"
    )
    feed.clock.publish(clock_message(2_000 * MS))  # a whole second: diagnostics
    probe.wait_for(
        lambda: any(d["stamp"] >= 2_000 * MS for d in diagnostics), 5.0, "diagnostics at 2 s"
    )
    before = next(d for d in diagnostics if d["stamp"] >= 2_000 * MS)
    feed.robot.publish(feed.truth(k + 1, "robot"))  # too late now
    feed.pair(20)
    probe.wait_for(lambda: len(received) >= 5, 5.0, "the detection of index 20")
    feed.clock.publish(clock_message(3_000 * MS))
    probe.wait_for(
        lambda: any(d["stamp"] >= 3_000 * MS for d in diagnostics), 5.0, "diagnostics at 3 s"
    )
    after = next(d for d in diagnostics if d["stamp"] >= 3_000 * MS)

    reference = reference_sensor("sensor_1", node_params["sensor_1"], 1)
    clouds = [detections_from_cloud(m) for m in received]
    indices = [k, k + 1, k + 2, k + 3, 20]
    assert [c[0] for c in clouds] == [i * TS_NS for i in indices]
    assert [[d.object_id for d in c[2]] for c in clouds] == [[0, 1], [0], [0, 1], [0, 1], [0, 1]]
    for index, (_, _, detections) in zip(indices, clouds):
        target, robot = truth_states(scn, index)
        expected = [
            reference.measure(target[[X, Y]]),
            reference.measure(robot[[X, Y]]),
        ]  # robot drawn at 11 too
        for detection, draw in zip(detections, expected):
            np.testing.assert_array_equal([detection.range, detection.bearing], draw)
    keys = (
        "published",
        "paired",
        "target_only",
        "rejected_malformed",
        "rejected_wrong_frame",
        "rejected_off_grid",
        "rejected_future",
    )
    counts = {key: before[key] for key in keys}
    print(
        f"\nsensor_1 diagnostics at 2 s: {counts}; rejected_late {before['rejected_late']} -> "
        f"{after['rejected_late']} at 3 s"
    )
    assert counts == {
        "published": "4",
        "paired": "3",
        "target_only": "1",
        "rejected_malformed": "1",
        "rejected_wrong_frame": "1",
        "rejected_off_grid": "1",
        "rejected_future": "1",
    }
    assert int(after["rejected_late"]) - int(before["rejected_late"]) == 1
    assert after["published"] == "5" and after["paired"] == "4"
    assert_clean_exit(node)


# -------------------------------------------------------------------------- (d) invalid parameters
@pytest.mark.parametrize(
    "exe, args, name",
    [
        (
            "range_sensor",
            ["-p", "range_sensor.rate:=3.0", "-p", "sample_time:=0.1"],
            "range_sensor.rate",
        ),
        ("range_sensor", ["-p", "range_sensor.sigma_range:=-1.0"], "range_sensor.sigma_range"),
        ("target_sim", ["-p", "motion_type:=spiral"], "motion_type"),
        ("target_sim", ["-p", "motion_type:=circle", "-p", "radius:=-1.0"], "radius"),
        ("sim_clock", ["-p", "rate_factor:=0.0"], "rate_factor"),
    ],
)
def test_invalid_parameter_exits_2_with_one_line_naming_it(start_node, exe, args, name):
    assert_parameter_error(start_node(exe, args), exe, name)
