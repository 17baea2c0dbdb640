"""The observer node, fed recorded-style detections by a probe, reproduces the offline
simulator's observer exactly (same inputs -> same fused estimates and commands)."""

import numpy as np
import pytest
from geometry_msgs.msg import TwistStamped
from nav_msgs.msg import Odometry
from rclpy.qos import QoSProfile
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import PointCloud2
from support import assert_parameter_error

from los_interfaces_py import params
from los_interfaces_py import scenario as scenarios
from los_interfaces_py.conversions import (
    NS_PER_S,
    Detection,
    angle_between,
    clock_message,
    command_from_twist,
    detections_cloud,
    state_from_odometry,
)
from los_observer.simulation.offline import simulate
from los_target_sim.core.sensor import RangeBearingSensor

STEPS = 12


def offline_detections(scenario):
    """The detections the offline simulator drew at each step (same seeds, same order)."""
    history = simulate(scenario, with_centralised=False).history
    sensors = [
        RangeBearingSensor.from_spec(s, scenario.sensor_period_steps(s)) for s in scenario.sensors
    ]
    per_step = []
    for k in range(STEPS):
        step = {}
        for i, sensor in enumerate(sensors):
            if sensor.reports_at(k):
                zt = sensor.measure(history.target_true[k, [0, 2]])
                zr = sensor.measure(history.robot_true[k, [0, 2]])
                step[i] = [Detection(0, *zt), Detection(1, *zr)]
        per_step.append(step)
    return history, per_step


@pytest.mark.parametrize("predictor", [True, False])
def test_observer_node_matches_the_offline_observer(start_node, probe, tmp_path, predictor):
    scenario = scenarios.load("6.4")
    history, detections = offline_detections(
        scenario.with_overrides(delay=scenarios.DelaySpec(scenario.delay.steps, predictor))
    )
    node_params = params.observer_parameters(scenario, time_origin=0.0)
    node_params["predictor"] = predictor
    params_file = tmp_path / "observer.yaml"
    params_file.write_text(params.parameters_yaml({"observer": node_params}))
    start_node("observer", ["--params-file", str(params_file), "-p", "use_sim_time:=true"])

    qos = QoSProfile(depth=50)
    commands, fused = {}, {}
    probe.node.create_subscription(
        TwistStamped,
        "observer/cmd",
        lambda m: commands.setdefault(*_command_entry(m, scenario.robot.speed)),
        qos,
    )
    probe.node.create_subscription(
        Odometry, "observer/target", lambda m: fused.setdefault(*_odometry_entry(m)), qos
    )
    clock = probe.node.create_publisher(Clock, "/clock", 10)
    clouds = {
        s.name: probe.node.create_publisher(PointCloud2, f"{s.name}/detections", qos)
        for s in scenario.sensors
    }
    probe.wait_for(
        lambda: (
            all(p.get_subscription_count() >= 1 for p in clouds.values())
            and clock.get_subscription_count() >= 1
        ),
        20,
        "the observer's subscriptions",
    )

    ts_ns = int(round(scenario.sample_time * NS_PER_S))
    for k, step in enumerate(detections):
        clock.publish(clock_message(k * ts_ns))
        for i, dets in step.items():
            sensor = scenario.sensors[i]
            clouds[sensor.name].publish(detections_cloud(k * ts_ns, sensor.position, dets))
        probe.wait_for(lambda k=k: k * ts_ns in fused, 10, f"the fused estimate of step {k}")

    n = scenario.delay.steps if predictor else 0
    probe.wait_for(lambda: len(commands) == STEPS, 10, "every command")
    for k in range(STEPS):
        np.testing.assert_allclose(fused[k * ts_ns], history.target.fused[k], rtol=0, atol=1e-9)
        heading, speed = commands[(k + n) * ts_ns]
        assert angle_between(heading, history.commanded_heading[k]) <= 1e-9
        assert speed == pytest.approx(scenario.robot.speed)


def _command_entry(msg, robot_speed):
    stamp, heading, speed = command_from_twist(msg, robot_speed)
    return stamp, (heading, speed)


def _odometry_entry(msg):
    stamp, state, _ = state_from_odometry(msg)
    return stamp, state


def test_observer_rejects_an_invalid_parameter_with_one_line(start_node):
    assert_parameter_error(
        start_node("observer", ["-p", "sensor_2.position:=[1.0]"]),
        "observer",
        "sensor_2.position",
        within=20.0,
    )
