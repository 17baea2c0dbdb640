"""Replay as a regression test: the sensor topics (and the recorded /clock) of a committed bag,
played into a fresh observer process with use_sim_time, reproduce the observer's recorded
estimates and commands.

Stated tolerance: 1e-9 m on positions, 1e-9 m/s on velocities, 1e-12 rad on commanded
headings and 1e-12 m/s on commanded speeds (read back from the command's velocity vector,
whose last bit follows the heading's), at every recorded stamp; the same number of estimates and
commands. The observer is deterministic given its inputs, so a difference means the filter, the
fusion or the law changed (or a detection reached it later than its fusion timeout). This is how to
check a change to the filter against recorded data: run this test, or do by hand what it does
(README, "Replay a run into a changed observer").
"""

import math
from pathlib import Path

import pytest
from geometry_msgs.msg import TwistStamped
from nav_msgs.msg import Odometry
from rclpy.serialization import deserialize_message

from los_interfaces_py import params as node_params
from los_interfaces_py import run_info, topics
from los_interfaces_py.bag import store
from los_interfaces_py.conversions import angle_between, command_from_twist, state_from_odometry
from los_interfaces_py.ros_params import qos_profile

REPO = Path(__file__).resolve().parents[2]
POSITION_TOL, VELOCITY_TOL, HEADING_TOL, SPEED_TOL = 1e-9, 1e-9, 1e-12, 1e-12


def split(command):
    """(stamp, (heading, speed)) of a command_from_twist result."""
    return command[0], command[1:]


def recorded(bag: Path, topic: str, cls):
    return [deserialize_message(m.data, cls) for m in store.read_messages(bag, [topic])]


@pytest.mark.serial  # the player paces the bag on wall time (pytest.ini)
@pytest.mark.parametrize("scenario_bag, rate", [("paper_6_4", 10.0), ("paper_6_2a", 4.0)])
def test_replayed_detections_reproduce_the_recorded_estimates_and_commands(
    scenario_bag, rate, tmp_path, start_node, probe
):
    bag = REPO / "bags" / scenario_bag
    info = store.info(bag)
    scenario = run_info.scenario_from_custom_data(info.custom_data, str(bag))
    params_file = tmp_path / "observer.yaml"
    params_file.write_text(
        node_params.parameters_yaml(
            {
                node_params.OBSERVER_NODE: node_params.node_parameters(scenario, time_origin=0.0)[
                    node_params.OBSERVER_NODE
                ]
            }
        )
    )

    expected_targets = {
        state_from_odometry(m)[0]: state_from_odometry(m)[1]
        for m in recorded(bag, "/" + topics.FUSED_TARGET.name, Odometry)
    }
    speed = scenario.robot.speed  # the sign of v_R tells the heading from the commanded velocity
    expected_commands = dict(
        split(command_from_twist(m, speed))
        for m in recorded(bag, "/" + topics.COMMAND.name, TwistStamped)
    )
    assert expected_targets and expected_commands

    targets, commands = {}, {}
    qos = qos_profile(topics.DATA_QOS)
    probe.node.create_subscription(
        Odometry,
        "/" + topics.FUSED_TARGET.name,
        lambda m: targets.__setitem__(*state_from_odometry(m)[:2]),
        qos,
    )
    probe.node.create_subscription(
        TwistStamped,
        "/" + topics.COMMAND.name,
        lambda m: commands.__setitem__(*split(command_from_twist(m, speed))),
        qos,
    )
    # The replay runs faster than real time on a shared machine: a detection a few samples late
    # must still be fused with its sample, not fused around or predicted through (the recorded
    # run had no such gap), so the fusion timeout and the coasting wait are long here.
    observer = start_node(
        "observer",
        [
            "--params-file",
            str(params_file),
            "-p",
            "use_sim_time:=true",
            "-p",
            "fusion_timeout:=5.0",
            "-p",
            "coast_after:=30.0",
            "-p",  # replay by intent: the detections come from the bag's player
            "extra_allowed_publishers:=['player']",
        ],
    )
    sensor_topics = ["/" + topics.detections_topic(s.name) for s in scenario.sensors]
    # The probe's subscriptions must match before the player starts publishing estimates' inputs.
    probe.wait_for(
        lambda: all(
            probe.node.count_publishers(t) >= 1
            for t in ("/" + topics.FUSED_TARGET.name, "/" + topics.COMMAND.name)
        ),
        30.0,
        "the observer's publishers",
    )
    player = start_node(
        "player",
        [
            "-p",
            f"bag:={bag}",
            "-p",
            f"rate:={rate}",
            "-p",
            "wait_for_subscribers:=true",
            "-p",
            "topics:=[" + ", ".join(["'/clock'", *(f"'{t}'" for t in sensor_topics)]) + "]",
        ],
    )
    probe.wait_for(
        lambda: len(targets) >= len(expected_targets) and len(commands) >= len(expected_commands),
        info.duration_ns / 1e9 / rate + 60.0,
        "the replayed observer's estimates and commands",
    )
    player.proc.wait(timeout=30)
    assert observer.proc.poll() is None, "the observer died during the replay"

    assert targets.keys() == expected_targets.keys()
    # states are [x, vx, y, vy]
    worst_position = max(
        math.hypot(*(targets[k][[0, 2]] - expected_targets[k][[0, 2]])) for k in expected_targets
    )
    worst_velocity = max(
        math.hypot(*(targets[k][[1, 3]] - expected_targets[k][[1, 3]])) for k in expected_targets
    )
    assert worst_position <= POSITION_TOL and worst_velocity <= VELOCITY_TOL, (
        worst_position,
        worst_velocity,
    )
    assert commands.keys() == expected_commands.keys()
    worst_heading = max(
        angle_between(commands[k][0], expected_commands[k][0]) for k in expected_commands
    )
    worst_speed = max(abs(commands[k][1] - expected_commands[k][1]) for k in expected_commands)
    assert worst_heading <= HEADING_TOL and worst_speed <= SPEED_TOL, (worst_heading, worst_speed)
    print(
        f"{scenario_bag}: {len(targets)} estimates, {len(commands)} commands; worst differences: "
        f"position {worst_position:.3g} m, velocity {worst_velocity:.3g} m/s, heading "
        f"{worst_heading:.3g} rad"
    )
