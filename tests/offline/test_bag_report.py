"""``los_bag_report``: the result of a run computed from its bag alone.

The test bags are made without a ROS graph: an offline run of scenario 6.4 is converted, sample
by sample, into the graph's messages (los_interfaces_py.conversions), serialized with rclpy and
written with rosbags, so the report from the bag must equal the offline result.
"""

from __future__ import annotations

import json
import math
import struct
import subprocess
from pathlib import Path

import matplotlib.image
import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from nav_msgs.msg import Odometry
from rclpy.serialization import serialize_message
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore
from support import find_executable, ros_env

from los_interfaces_py import run_info
from los_interfaces_py import scenario as scenarios
from los_interfaces_py.conversions import (
    NS_PER_S,
    ROBOT_ID,
    TARGET_ID,
    Detection,
    clock_message,
    command_twist,
    detections_cloud,
    ns_to_time,
    odometry,
    seconds_to_ns,
)
from los_interfaces_py.measurement import X, Y, range_bearing
from los_observer.evaluation import bag_report
from los_observer.simulation.offline import SimulationResult, simulate
from los_robot_sim.core.kinematics import RobotState
from los_target_sim.core.motion import make_motion

SCENARIO = "6.4"
TOL = 1e-9
RECEIVE_LAG_NS = 1_000_000  # the bag's receive time trails the header stamp (as a recorder would)
GARBAGE = b"\x00\x01\x00\x00 this is not an Odometry"


def make_bag(
    path: Path,
    scenario: scenarios.Scenario,
    result: SimulationResult,
    *,
    with_scenario: bool = True,
    corrupt: bool = False,
) -> Path:
    """Write the offline run ``result`` as the graph would record it: truth (every sample and the
    one after the last step, which the capture check sees), fused and local estimates, commands,
    detections, /clock and a final /diagnostics. ``corrupt`` adds unreadable messages: garbage
    bytes on /observer/target, a NaN Odometry on /observer/sensor_1/target, a TwistStamped on
    /observer/target_predicted (an Odometry topic) and a command with its heading in
    twist.angular.z (the old command contract) on /robot/cmd."""
    h = result.history
    ts = get_typestore(Stores.ROS2_JAZZY)
    n_ns = seconds_to_ns(scenario.delay.steps * scenario.sample_time)
    # The sample after the last step: the target from its motion model, the robot moved by (27).
    t_end = h.t[-1] + scenario.sample_time
    target_end = make_motion(scenario.target.motion).state(t_end).as_state_vector()
    heading = h.applied_heading[-1]
    x, y = h.robot_true[-1, X], h.robot_true[-1, Y]
    if math.isfinite(heading):
        speed = scenario.robot.speed
        robot_end = RobotState(
            x + speed * math.cos(heading) * scenario.sample_time,
            y + speed * math.sin(heading) * scenario.sample_time,
            heading,
            speed,
        ).as_state_vector()
    else:
        robot_end = h.robot_true[-1]

    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        if with_scenario:
            writer.set_custom_data(run_info.SCENARIO_KEY, run_info.scenario_text(SCENARIO))
        writer.set_custom_data(run_info.RUN_KEY, json.dumps({"rate_factor": 2.0}))
        connections = {}

        def write(topic: str, type_name: str, stamp_ns: int, msg_or_bytes, lag: int = 0) -> None:
            if topic not in connections:
                connections[topic] = writer.add_connection(topic, type_name, typestore=ts)
            data = (
                msg_or_bytes
                if isinstance(msg_or_bytes, bytes)
                else serialize_message(msg_or_bytes)
            )
            writer.write(connections[topic], stamp_ns + RECEIVE_LAG_NS + lag, data)

        odom, twist = "nav_msgs/msg/Odometry", "geometry_msgs/msg/TwistStamped"
        for k in range(len(h.t) + 1):
            last = k == len(h.t)
            stamp = seconds_to_ns(t_end if last else h.t[k])
            target, robot = (
                (target_end, robot_end) if last else (h.target_true[k], h.robot_true[k])
            )
            write("/clock", "rosgraph_msgs/msg/Clock", stamp, clock_message(stamp))
            write("/target/truth", odom, stamp, odometry(target, None, stamp, "target"))
            write("/robot/truth", odom, stamp, odometry(robot, None, stamp, "robot"))
            for sensor in scenario.sensors:
                detections = [
                    Detection(object_id, *range_bearing(position, sensor.position))
                    for object_id, position in (
                        (TARGET_ID, target[[X, Y]]),
                        (ROBOT_ID, robot[[X, Y]]),
                    )
                ]
                write(
                    f"/{sensor.name}/detections",
                    "sensor_msgs/msg/PointCloud2",
                    stamp,
                    detections_cloud(stamp, sensor.position, detections),
                )
            if last:
                break
            if np.all(np.isfinite(h.target.fused[k])):
                write(
                    "/observer/target",
                    odom,
                    stamp,
                    odometry(h.target.fused[k], h.target.fused_cov[k], stamp, "target"),
                    lag=2,
                )
            for i, name in enumerate(result.sensor_names):
                if np.all(np.isfinite(h.target.local[k, i])):
                    write(
                        f"/observer/{name}/target",
                        odom,
                        stamp,
                        odometry(h.target.local[k, i], h.target.local_cov[k, i], stamp, "target"),
                        lag=2,
                    )
            if np.all(np.isfinite(h.robot.fused[k])):
                write(
                    "/observer/robot",
                    odom,
                    stamp,
                    odometry(h.robot.fused[k], None, stamp, "robot"),
                    lag=2,
                )
            if math.isfinite(h.commanded_heading[k]):
                command = command_twist(stamp + n_ns, h.commanded_heading[k], scenario.robot.speed)
                write("/observer/cmd", twist, stamp, command, lag=3)
                write(
                    "/robot/cmd", twist, stamp, serialize_message(command) + b"\0\0", lag=4
                )  # DDS padding
            if corrupt and k == 5:
                write("/observer/target", odom, stamp, GARBAGE, lag=5)
                broken = Odometry()
                broken.header.stamp = ns_to_time(stamp)
                broken.pose.pose.position.x = float("nan")
                write("/observer/sensor_1/target", odom, stamp, broken, lag=5)
                write(
                    "/observer/target_predicted",
                    twist,
                    stamp,
                    command_twist(stamp, 0.0, 1.0),
                    lag=5,
                )  # wrong type
                old_contract = command_twist(stamp, 0.5, scenario.robot.speed)
                old_contract.twist.angular.z = 0.5  # the heading in a rate field, as bags had
                write("/robot/cmd", twist, stamp, old_contract, lag=5)
        stamp = seconds_to_ns(t_end)
        diagnostics = DiagnosticArray()
        diagnostics.header.stamp = ns_to_time(stamp)
        diagnostics.status = [
            DiagnosticStatus(
                name="command_link",
                values=[KeyValue(key="applied_delay_mean_ms", value="1000.000")],
            ),
            DiagnosticStatus(name="robot_sim", values=[KeyValue(key="commands_late", value="0")]),
        ]
        write("/diagnostics", "diagnostic_msgs/msg/DiagnosticArray", stamp, diagnostics, lag=10)
    return path


@pytest.fixture(scope="module")
def scenario() -> scenarios.Scenario:
    return scenarios.load(SCENARIO)


@pytest.fixture(scope="module")
def offline(scenario) -> SimulationResult:
    return simulate(scenario, run_seed=0)


@pytest.fixture(scope="module")
def bag(tmp_path_factory, scenario, offline) -> Path:
    return make_bag(tmp_path_factory.mktemp("run") / "bag", scenario, offline)


@pytest.fixture(scope="module")
def report(bag):
    return bag_report.report_from_bag(bag)


def assert_matches_offline(result: dict, offline: SimulationResult) -> None:
    assert result["captured"] is True and offline.captured
    for key in ("capture_time", "miss_distance", "los_deviation_rms", "los_deviation_max"):
        assert result[key] == pytest.approx(getattr(offline, key), abs=TOL, rel=0), key
    assert set(result["target_rmse"]) == {"fused", *offline.sensor_names}
    for key, value in result["target_rmse"].items():
        assert value == pytest.approx(offline.target_rmse[key], abs=TOL, rel=0), key
    assert result["robot_rmse"]["fused"] == pytest.approx(
        offline.robot_rmse["fused"], abs=TOL, rel=0
    )
    assert result["samples_to_capture"] == len(offline.history.t)


def test_report_from_the_bag_equals_the_offline_result(report, offline, scenario):
    result, _ = report
    assert_matches_offline(result, offline)
    h = offline.history
    assert result["scenario"] == SCENARIO and result["scenario_source"] == "bag"
    assert (
        result["delay_steps"] == 2 and result["predictor"] is True and result["rate_factor"] == 2.0
    )
    assert (
        result["samples"] == len(h.t) + 1
    )  # the capture check also sees the sample after the last step
    commands = int(np.sum(np.isfinite(h.commanded_heading)))
    assert commands > 0 and result["commands"] == {
        "/observer/cmd": commands,
        "/robot/cmd": commands,
    }
    assert result["rejected"] == {} and result["rejection_reasons"] == []
    assert result["messages"]["/target/truth"] == len(h.t) + 1
    assert result["messages"]["/sensor_1/detections"] == len(h.t) + 1
    assert result["sim_time_first"] == 0.0
    assert result["sim_time_last"] == pytest.approx(h.t[-1] + scenario.sample_time, abs=TOL)
    assert result["bag_duration"] == pytest.approx(h.t[-1] + scenario.sample_time, abs=0.1)
    assert result["link"] == {"applied_delay_mean_ms": "1000.000"} and result["robot"] == {
        "commands_late": "0"
    }
    json.dumps(result, allow_nan=False)  # strict JSON


def test_table_reads_like_the_launchers(report, offline):
    _, text = report
    lines = text.splitlines()
    assert lines[0].startswith("bag ") and "scenario 6.4" in lines[0] and "rate x2" in lines[0]
    assert f"yes, at t = {offline.capture_time:.2f} s" in text
    assert "n = 2, predictor on" in text
    assert f"fused {offline.target_rmse['fused']:.3f} m" in text
    assert "rejected messages                   none" in text
    assert "link applied_delay_mean_ms" in text


def assert_valid_png(path: Path) -> None:
    data = path.read_bytes()
    assert data.startswith(b"\x89PNG\r\n\x1a\n") and data[12:16] == b"IHDR", path
    width, height = struct.unpack(">II", data[16:24])
    assert width >= 800 and height >= 400 and len(data) > 20_000
    pixels = matplotlib.image.imread(path)
    assert pixels.shape[:2] == (height, width) and float(np.std(pixels)) > 0.01  # not blank


def test_cli_prints_the_table_and_writes_png_and_json_to_the_run_folder(bag, report, tmp_path):
    exe = find_executable("los_bag_report")
    assert exe, "los_bag_report is not on PATH: install the packages (make install)"
    out = subprocess.run(
        [exe, str(bag), "--json", str(tmp_path / "result.json")],
        cwd=tmp_path,
        check=False,
        capture_output=True,
        text=True,
        timeout=120,
        env=ros_env(77),
    )
    assert out.returncode == 0, out.stderr
    assert report[1] in out.stdout
    assert_valid_png(bag.parent / bag_report.REPORT_PNG)  # default --out: the bag's parent folder
    assert json.loads((tmp_path / "result.json").read_text()) == json.loads(json.dumps(report[0]))


def test_bag_without_scenario_needs_one(tmp_path, scenario, offline, capsys):
    bag = make_bag(tmp_path / "bag", scenario, offline, with_scenario=False)
    assert bag_report.main([str(bag), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert (
        len(err) == 1 and err[0].startswith("los_bag_report: error: ") and "--scenario" in err[0]
    )
    assert not (tmp_path / "out").exists()

    assert bag_report.main([str(bag), "--scenario", SCENARIO, "--out", str(tmp_path / "out")]) == 0
    assert "from --scenario 6.4" in capsys.readouterr().out
    assert_valid_png(tmp_path / "out" / bag_report.REPORT_PNG)
    result, _ = bag_report.report_from_bag(bag, scenario)
    assert_matches_offline(result, offline)


@pytest.mark.parametrize("kind", ["plain folder", "missing", "bad metadata", "scenario name"])
def test_not_a_bag_exits_2_with_one_line(tmp_path, kind, capsys):
    path = tmp_path / "folder"
    if kind != "missing":
        path.mkdir()
        (path / "notes.txt").write_text("not a bag\n")
    if kind == "bad metadata":
        (path / "metadata.yaml").write_text("rosbag2_bagfile_information: {version: 9}\n")
    args = [str(path)] + (["--scenario", "9.9"] if kind == "scenario name" else [])
    assert bag_report.main(args) == 2
    captured = capsys.readouterr()
    err = captured.err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("los_bag_report: error: "), captured.err
    assert captured.out == ""
    assert not list(tmp_path.glob("*.png"))


def test_unreadable_messages_are_counted_not_fatal(tmp_path, scenario, offline):
    bag = make_bag(tmp_path / "bag", scenario, offline, corrupt=True)
    result, text = bag_report.report_from_bag(bag)
    assert result["rejected"] == {
        "/observer/target": 1,
        "/observer/sensor_1/target": 1,
        "/observer/target_predicted": 1,
        "/robot/cmd": 1,
    }
    reasons = " | ".join(result["rejection_reasons"])
    assert (
        "not deserializable" in reasons
        and "non-finite" in reasons
        and "expected nav_msgs/msg/Odometry" in reasons
    )
    assert "/robot/cmd: command angular = (0.0, 0.0, 0.5)" in reasons
    commands = int(np.sum(np.isfinite(offline.history.commanded_heading)))
    assert result["commands"] == {"/observer/cmd": commands, "/robot/cmd": commands}  # good ones
    assert "/observer/target 1" in text
    assert_matches_offline(result, offline)  # the good messages still give the same numbers
    assert_valid_png(bag_report.plot_report(bag, tmp_path / "r.png"))


def test_plot_report_also_draws_an_offline_result(tmp_path, scenario, offline):
    assert_valid_png(bag_report.plot_report(offline, tmp_path / "offline.png", scenario))
    with pytest.raises(TypeError):
        bag_report.plot_report(offline, tmp_path / "x.png")


def test_the_capture_star_is_where_the_robot_came_within_the_capture_radius(bag, tmp_path):
    data = bag_report.read_bag(bag)
    series = bag_report.replay(data)
    stamps = sorted(data.target_truth.keys() & data.robot_truth.keys())
    s0 = max(s for s in stamps if s <= series.last_stamp_ns)
    s1 = min(s for s in stamps if s > s0)
    fraction = (series.capture.capture_time * NS_PER_S - s0) / (s1 - s0)
    target = data.target_truth[s0] + fraction * (data.target_truth[s1] - data.target_truth[s0])
    distance = math.hypot(series.capture_point[0] - target[X], series.capture_point[1] - target[Y])
    assert distance == pytest.approx(series.capture.miss_distance, abs=1e-6)
    assert distance <= data.scenario.capture_radius
    assert len(series.t) == len(series.los_deviation) == series.target_fused.shape[0]
    assert_valid_png(bag_report.plot_report(data, tmp_path / "report.png"))
